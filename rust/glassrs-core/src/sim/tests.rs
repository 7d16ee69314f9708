//! Analytic and statistical checks of the simulator against independent truth.

use super::*;
use crate::frame::Pose;
use crate::labels::Label;

fn level_pose(x: f64, y: f64, z: f64) -> Pose {
    Pose::translation(x, y, z)
}

#[test]
fn smoke_office() {
    let s = scenes::builtin("office_glass_wall").unwrap();
    let m = LidarModel::vlp16();
    let (f, t) = simulate(&s, &m, &GlassPhysics::default(), &[level_pose(0.0, 0.0, 0.9)], &[0.0], 1).unwrap();
    let mut counts = [0usize; 5];
    for &l in &t.labels {
        counts[l as usize] += 1;
    }
    eprintln!("{:?} cols {} valid {}", counts, f[0].columns, f[0].valid_points());
    assert!(counts[Label::BehindGlass as usize] > 100);
}
