//! Trajectories: sensor poses over time, read and written as TUM files
//! (`t tx ty tz qx qy qz qw`, one pose per line, `#` comments).

use std::fmt::Write as _;

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};

use super::scene::Scene;
use crate::error::{Error, Result};
use crate::frame::Pose;

/// Timestamped sensor → world poses.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub timestamps: Vec<f64>,
    pub poses: Vec<Pose>,
}

/// A pose from a TUM-style record `tx ty tz qx qy qz qw` (the quaternion is normalised; a zero
/// or non-finite one is an error naming `what`).
pub fn pose_from_tum(v: &[f64; 7], what: &str) -> Result<Pose> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(Error::input(what, "7 finite numbers tx ty tz qx qy qz qw", format!("{v:?}")));
    }
    let q = Quaternion::new(v[6], v[3], v[4], v[5]);
    if q.norm() < 1e-9 {
        return Err(Error::input(what, "a non-zero quaternion qx qy qz qw", format!("{:?}", &v[3..])));
    }
    Ok(Pose::from_parts(Translation3::new(v[0], v[1], v[2]), UnitQuaternion::from_quaternion(q)))
}

/// `tx ty tz qx qy qz qw` of a pose.
pub fn pose_to_tum(p: &Pose) -> [f64; 7] {
    let q = p.rotation.quaternion();
    [p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w]
}

impl Trajectory {
    /// Parse a TUM trajectory; errors are [`Error::Format`] naming the line.
    pub fn from_tum_str(text: &str) -> Result<Trajectory> {
        let mut t = Trajectory::default();
        for (i, line) in text.lines().enumerate() {
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let vals: std::result::Result<Vec<f64>, _> =
                l.split_whitespace().map(str::parse::<f64>).collect();
            let vals = vals.map_err(|e| Error::format(format!("TUM line {}: {e} in {l:?}", i + 1)))?;
            if vals.len() != 8 {
                return Err(Error::format(format!(
                    "TUM line {}: expected 8 numbers `t tx ty tz qx qy qz qw`, got {}",
                    i + 1,
                    vals.len()
                )));
            }
            let arr = [vals[1], vals[2], vals[3], vals[4], vals[5], vals[6], vals[7]];
            let pose = pose_from_tum(&arr, &format!("TUM line {}", i + 1))
                .map_err(|e| Error::format(e.to_string()))?;
            if !vals[0].is_finite() {
                return Err(Error::format(format!("TUM line {}: timestamp is not finite", i + 1)));
            }
            t.timestamps.push(vals[0]);
            t.poses.push(pose);
        }
        Ok(t)
    }

    /// The trajectory as TUM text (full f64 precision).
    pub fn to_tum_string(&self) -> String {
        let mut s = String::from("# timestamp tx ty tz qx qy qz qw\n");
        for (t, p) in self.timestamps.iter().zip(&self.poses) {
            let v = pose_to_tum(p);
            let _ = writeln!(s, "{t} {} {} {} {} {} {} {}", v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
        }
        s
    }

    /// Read a TUM file.
    pub fn read_tum(path: &std::path::Path) -> Result<Trajectory> {
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        Trajectory::from_tum_str(&text)
    }

    /// Write a TUM file.
    pub fn write_tum(&self, path: &std::path::Path) -> Result<()> {
        std::fs::write(path, self.to_tum_string())
            .map_err(|e| Error::io(format!("writing {}", path.display()), e))
    }

    /// `frames` poses of a scene at `rate_hz`: along the scene's path at its speed (stopping at
    /// its end), or the sensor mount held still.
    pub fn for_scene(scene: &Scene, frames: usize, rate_hz: f64, t0: f64) -> Result<Trajectory> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(Error::input("rate_hz", "a finite number > 0", rate_hz));
        }
        let m = &scene.sensor;
        let start = Vector3::new(m.position[0].0, m.position[1].0, m.position[2].0);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), m.yaw_deg.0.to_radians());
        let mut t = Trajectory::default();
        for i in 0..frames {
            let ts = t0 + i as f64 / rate_hz;
            let pos = match &scene.path {
                Some(p) => {
                    let end = Vector3::new(p.to[0].0, p.to[1].0, p.to[2].0);
                    let len = (end - start).norm();
                    let s = if len > 0.0 { (p.speed_mps.0 * (ts - t0) / len).min(1.0) } else { 0.0 };
                    start + (end - start) * s
                }
                None => start,
            };
            t.timestamps.push(ts);
            t.poses.push(Pose::from_parts(Translation3::from(pos), rot));
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tum_round_trip_and_errors() {
        let text = "# c\n0.5 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n1.0 0 0 0 0 0 0 1\n";
        let t = Trajectory::from_tum_str(text).unwrap();
        assert_eq!(t.poses.len(), 2);
        let p = t.poses[0] * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((p - nalgebra::Point3::new(1.0, 3.0, 3.0)).norm() < 1e-12); // 90° yaw
        let back = Trajectory::from_tum_str(&t.to_tum_string()).unwrap();
        assert_eq!(back, t);
        let e = Trajectory::from_tum_str("0 1 2 3\n").unwrap_err();
        assert!(matches!(e, Error::Format(_)) && e.to_string().contains("line 1"));
        let e = Trajectory::from_tum_str("\n0 1 2 3 0 0 0 x\n").unwrap_err();
        assert!(e.to_string().contains("line 2"));
        assert!(Trajectory::from_tum_str("0 1 2 3 0 0 0 0\n").is_err());
    }
}
