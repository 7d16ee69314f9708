//! RS-16 MSOP / DIFOP packets: `PacketDecoder` (stream) and `decode_scan` (one scan).
//!
//! Input: one flags byte, then (flag bit 0) 128 bytes of calibration, then records of
//! `[8-byte capture time][payload]`: payloads are the sensor's packet size, except that flag bit 1
//! cuts each to a length given by its first byte (wrong sizes are errors, never panics). Flag bit
//! 2 decodes the packets as one scan (`decode_scan`) instead of a stream.
#![no_main]

use glassrs_core::io::sensors::{decode_scan, PacketDecoder, Sensor};
use glassrs_fuzz::{calibration_from, check_error, check_frame, time_from};
use libfuzzer_sys::fuzz_target;

const SENSOR: Sensor = Sensor::Rs16;

fuzz_target!(|data: &[u8]| {
    let Some((&flags, mut rest)) = data.split_first() else { return };
    let mut calibration = None;
    if flags & 1 != 0 {
        match calibration_from(rest) {
            Some(Ok(c)) => calibration = Some(c),
            Some(Err(e)) => return check_error(&e),
            None => return,
        }
        rest = &rest[128..];
    }
    let len = SENSOR.payload_len();
    let mut packets: Vec<&[u8]> = Vec::new();
    let mut stamps = Vec::new();
    while rest.len() > 8 {
        let t = time_from(&rest[..8]);
        rest = &rest[8..];
        let mut n = len.min(rest.len());
        if flags & 2 != 0 {
            n = n.min(rest[0] as usize * 8);
        }
        packets.push(&rest[..n]);
        stamps.push(t);
        rest = &rest[n..];
    }
    if flags & 4 != 0 {
        match decode_scan(SENSOR, calibration, &packets, &stamps) {
            Ok(f) => check_frame(&f),
            Err(e) => check_error(&e),
        }
        return;
    }
    let mut dec = PacketDecoder::new(SENSOR, calibration).expect("a validated calibration");
    for (p, t) in packets.iter().zip(&stamps) {
        match dec.push(p, *t) {
            Ok(frames) => frames.iter().for_each(check_frame),
            Err(e) => check_error(&e),
        }
    }
    if let Some(f) = dec.finish() {
        check_frame(&f);
    }
    let s = dec.stats();
    // every payload is counted once: decoded, wrong size, bad, or (RS-16) DIFOP
    assert_eq!(s.packets + s.wrong_size + s.bad_packets + s.difop, packets.len() as u64, "{s:?}");
});
