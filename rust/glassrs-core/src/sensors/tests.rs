//! Decoder tests against published values (VeloView, gadomski/velodyne) and analytic cases.

use std::path::PathBuf;

use super::pcap::CaptureFrames;
use super::*;
use crate::frame::return_type as rt;
use crate::frame::Frame;

/// The shared data set, or None (test skipped with a printed reason).
fn data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: shared data {} is absent", p.display());
        None
    }
}

#[test]
fn veloview_frames_and_points() {
    let Some(p) = data("veloview_vlp16/vlp-16-test-90deg-1-50-frames.pcap") else { return };
    let frames: Vec<Frame> = CaptureFrames::open(&p, None, None, None).unwrap().map(|f| f.unwrap()).collect();
    let counts: Vec<usize> = frames.iter().map(|f| f.valid_points()).collect();
    eprintln!("{} frames, counts {:?}", frames.len(), &counts);
    assert_eq!(frames.len(), 52);
    assert_eq!(counts[0], 5736);
    assert_eq!(counts[2], 13898);
    assert_eq!(counts[16], 13860);
    assert_eq!(counts[51], 274);
    assert!(frames[0].partial && frames[51].partial && !frames[16].partial);
    // VeloView prints the manual frame: x_vv = -y_ros, y_vv = x_ros
    let f = &frames[16];
    let ring = Sensor::Vlp16.default_calibration().rings();
    let pts: Vec<(usize, usize)> = (0..f.columns)
        .flat_map(|c| (0..16).map(move |k| (c, k)))
        .filter(|&(c, k)| f.range[f.index(0, ring[k], c)].is_finite())
        .collect();
    assert_eq!(pts.len(), 13860);
    let check = |(c, k): (usize, usize), xv: f32, yv: f32, zv: f32, inten: f32| {
        let i = f.index(0, ring[k], c);
        assert!((-f.y[i] - xv).abs() < 5e-6 * xv.abs().max(1.0), "x {} vs {xv}", -f.y[i]);
        assert!((f.x[i] - yv).abs() < 1e-5 * yv.abs().max(1.0), "y {} vs {yv}", f.x[i]);
        assert!((f.z[i] - zv).abs() < 1e-5 * zv.abs().max(1.0), "z {} vs {zv}", f.z[i]);
        assert_eq!(f.intensity[i], inten);
        assert_eq!(f.return_type[i], rt::STRONGEST);
    };
    assert_eq!(pts[0].1, 0);
    check(pts[0], 0.0801272, 6.04037, -1.61865, 4.0);
    // Point 13,859 (laser 15, last firing of the frame): VeloView prints it on the firing's base
    // azimuth, glassrs interpolates laser 15 (0.3125 of the block step later): range, z and
    // intensity agree to the printed precision, the azimuth to within one block step.
    let (c, k) = pts[13859];
    let i = f.index(0, ring[k], c);
    assert_eq!((k, c, f.intensity[i]), (15, f.columns - 1, 29.0));
    assert!((f.z[i] - 1.31687).abs() < 1e-5);
    let r_vv = (0.0308793f32.powi(2) + 4.91453f32.powi(2) + 1.31687f32.powi(2)).sqrt();
    assert!((f.range[i] - r_vv).abs() < 1e-5);
    let az_vv = (-(-0.0308793f32).atan2(4.91453)).to_degrees(); // ROS azimuth of VeloView's point
    assert!((az_vv - f.azimuth_deg[c]).abs() < 1e-3, "VeloView's point sits on the firing azimuth");
}
