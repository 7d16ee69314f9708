//! Sensor packet formats: VLP-16 and RS-16 decoding and encoding, pcap/pcapng, frame assembly.
