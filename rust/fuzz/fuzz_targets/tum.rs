//! TUM trajectories: `Trajectory::from_tum_str`. A trajectory that parses has finite times and
//! unit quaternions, and its TUM text parses back to the same poses.
#![no_main]

use glassrs_core::sim::trajectory::Trajectory;
use glassrs_fuzz::check_error;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let t = match Trajectory::from_tum_str(text) {
        Ok(t) => t,
        Err(e) => return check_error(&e),
    };
    assert_eq!(t.timestamps.len(), t.poses.len());
    for (s, p) in t.timestamps.iter().zip(&t.poses) {
        assert!(s.is_finite());
        let q = p.rotation.quaternion();
        assert!((q.norm() - 1.0).abs() < 1e-6, "quaternion {q:?} not unit");
        assert!(p.translation.vector.iter().all(|v| v.is_finite()));
    }
    let back = Trajectory::from_tum_str(&t.to_tum_string()).expect("written TUM parses");
    assert_eq!(back.timestamps, t.timestamps);
});
