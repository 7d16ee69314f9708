//! Shared checks of the fuzz targets: what every output of a parser must satisfy, whatever the
//! input; and the driver of the two packet targets ([`fuzz_packets`]).

use glassrs_core::frame::Frame;
use glassrs_core::io::sensors::{decode_scan, Calibration, PacketDecoder, Sensor};
use glassrs_core::Error;

/// A decoded frame keeps every invariant of [`Frame::validate`], and its points are either no
/// return (NaN range) or a finite point at a finite, non-negative range.
pub fn check_frame(f: &Frame) {
    if let Err(e) = f.validate() {
        panic!("decoded frame breaks an invariant: {e}");
    }
    for i in 0..f.range.len() {
        let r = f.range[i];
        if r.is_nan() {
            continue;
        }
        assert!(r.is_finite() && r >= 0.0, "range {r} at {i}");
        assert!(f.x[i].is_finite() && f.y[i].is_finite() && f.z[i].is_finite(), "point {i} not finite");
        assert!(f.intensity[i].is_finite(), "intensity {i} not finite");
    }
    assert!(f.time_offset.iter().all(|t| t.is_finite()), "time offsets not finite");
    assert!(f.timestamp.is_finite(), "timestamp {} not finite", f.timestamp);
}

/// A core error carries a message (an empty one tells the user nothing).
pub fn check_error(e: &Error) {
    assert!(!e.to_string().trim().is_empty(), "empty error message: {e:?}");
}

/// A calibration read from 128 bytes (32 little-endian f32: 16 elevations, 16 azimuth offsets):
/// arbitrary, often invalid; `Calibration::new` must say so.
pub fn calibration_from(b: &[u8]) -> Option<Result<Calibration, Error>> {
    if b.len() < 128 {
        return None;
    }
    let v: Vec<f32> =
        b[..128].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    Some(Calibration::new(v[..16].to_vec(), Some(v[16..].to_vec())))
}

/// A capture time from 8 bytes (any f64, NaN and ±Inf included).
pub fn time_from(b: &[u8]) -> f64 {
    let mut a = [0u8; 8];
    let n = b.len().min(8);
    a[..n].copy_from_slice(&b[..n]);
    f64::from_le_bytes(a)
}

/// The packet targets (`vlp16`, `rs16`): one flags byte, then (flag bit 0) 128 bytes of
/// calibration, then records of `[8-byte capture time][payload]`: payloads are the sensor's packet
/// size, except that flag bit 1 cuts each to a length given by its first byte (wrong sizes are
/// errors, never panics). Flag bit 2 decodes the packets as one scan (`decode_scan`) instead of a
/// stream.
pub fn fuzz_packets(sensor: Sensor, data: &[u8]) {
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
    let len = sensor.payload_len();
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
        match decode_scan(sensor, calibration, &packets, &stamps) {
            Ok(f) => check_frame(&f),
            Err(e) => check_error(&e),
        }
        return;
    }
    let mut dec = PacketDecoder::new(sensor, calibration).expect("a validated calibration");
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
}
