//! VLP-16 data packets: `PacketDecoder` (stream) and `decode_scan` (one scan); the input layout is
//! [`glassrs_fuzz::fuzz_packets`]'s.
#![no_main]

use glassrs_core::io::sensors::Sensor;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| glassrs_fuzz::fuzz_packets(Sensor::Vlp16, data));
