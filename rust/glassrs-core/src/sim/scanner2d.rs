//! 2-D laser scanner (Hokuyo UTM-30LX-like): one ring, 1081 beams over 270°, 30 m, 16-bit
//! intensity. Its frames are ordinary one-ring [`crate::Frame`]s with the same truth as the
//! LiDAR's; simulate them with [`crate::sim::simulate`] and [`LidarModel::utm30lx`].

use super::lidar::{LidarModel, ReturnMode};
use super::physics::SensorModel;

impl LidarModel {
    /// Hokuyo UTM-30LX: 1081 steps of 0.25° from −135° to +135° (counter-clockwise, ROS
    /// LaserScan order), 40 Hz (25 ms per 1440-step rotation), 0.1–30 m, 1 mm range unit,
    /// 16-bit intensity. Datasheet precision σ < 10 mm up to 10 m (< 30 mm to 30 m).
    pub fn utm30lx() -> LidarModel {
        let sensor = SensorModel {
            range_noise_m: 0.006,
            jitter_m: 0.004,
            min_range_m: 0.1,
            max_range_m: 30.0,
            range_resolution_m: 0.001,
            // 16-bit intensity; the reported value keeps part of the 1/r² fall-off
            // (Jiang et al., Fig. 4: intensity drops with distance for white walls)
            intensity_white: 6000.0,
            intensity_range_exponent: 0.5,
            intensity_max: 65535.0,
            ..SensorModel::default()
        };
        LidarModel {
            name: "UTM-30LX".into(),
            elevation_deg: vec![0.0],
            fire_slot: vec![0],
            laser_dt_s: 1e-9,
            firing_period_s: 0.025 / 1440.0,
            rotation_hz: 40.0,
            clockwise: false,
            sensor,
            return_mode: ReturnMode::Strongest,
            field_of_view: Some((-135.0, 1081)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{scenes, simulate, GlassPhysics};
    use super::*;
    use crate::frame::Pose;
    use crate::labels::Label;

    #[test]
    fn hokuyo_scan_geometry_and_glass() {
        let m = LidarModel::utm30lx();
        assert_eq!(m.columns(), 1081);
        assert!((m.azimuth_step_deg() - 0.25).abs() < 1e-12);
        let s = scenes::builtin("glass_corridor").unwrap();
        let p = Pose::translation(9.0, 0.0, 0.3);
        let (f, t) = simulate(&s, &m, &GlassPhysics::default(), &[p], &[0.0], 1).unwrap();
        let f = &f[0];
        assert_eq!((f.rings, f.columns), (1, 1081));
        assert!((f.azimuth_deg[0] - 225.0).abs() < 1e-4 && (f.azimuth_deg[1080] - 135.0).abs() < 1e-3);
        // looking left (+y, azimuth 90°) at 1.5 m the beam meets the glass at normal incidence
        let c90 = ((90.0 + 135.0) / 0.25) as usize;
        assert_eq!(t.labels[c90], Label::Glass as u8);
        assert!(f.intensity[c90] > 6000.0);
        assert!((t.glass_range_m[c90] - 1.497).abs() < 1e-3); // the sheet's front face
        assert!(t.labels.contains(&(Label::BehindGlass as u8)));
    }
}
