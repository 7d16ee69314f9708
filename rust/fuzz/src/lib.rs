//! Shared checks of the fuzz targets: what every output of a parser must satisfy, whatever the
//! input.

use glassrs_core::frame::Frame;
use glassrs_core::io::sensors::Calibration;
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
