//! RS-16 MSOP / DIFOP packets: `PacketDecoder` (stream) and `decode_scan` (one scan); the input layout is
//! [`glassrs_fuzz::fuzz_packets`]'s.
#![no_main]

use glassrs_core::io::sensors::Sensor;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| glassrs_fuzz::fuzz_packets(Sensor::Rs16, data));
