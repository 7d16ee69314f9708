//! The depth camera model and the reduction of a depth image to a planar scan.
//!
//! The camera is a pinhole (fx, fy, cx, cy in pixels) mounted at `pose`: camera body → target frame
//! (the robot base, or the world), ROS body axes with x along the optical axis, y left, z up (the
//! simulator's convention). A pixel (u, v) of depth z (along the optical axis) is the body point
//! (z, −(u − cx)·z/fx, −(v − cy)·z/fy).
//!
//! [`depth_to_scan`] reduces an image to a planar scan as `depthimage_to_laserscan` does, with the
//! band given as heights in the target frame instead of image rows: every valid pixel whose point
//! lies in [z_min, z_max] is projected to the x–y plane; its bearing from the camera's position
//! picks a scan bin; each bin keeps the nearest horizontal range. Bins with no point are NaN (no
//! reading: a hole is unknown, never free).

use rayon::prelude::*;

use super::repair::DepthPixel;
use crate::error::{Error, Result};
use crate::frame::Pose;

/// Pinhole intrinsics and the mount of a depth camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    pub width: usize,
    pub height: usize,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Camera body → target frame (x = optical axis).
    pub pose: Pose,
}

impl CameraModel {
    /// Check the intrinsics; errors name the field.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::input(
                "width × height",
                "≥ 1 × 1",
                format!("{} × {}", self.width, self.height),
            ));
        }
        for (n, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(n, "a finite focal length > 0 px", v));
            }
        }
        for (n, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(Error::input(n, "a finite principal point", v));
            }
        }
        Ok(())
    }
}

/// Settings of [`depth_to_scan`]: bearings (radians, counter-clockwise in the target frame) and
/// the height band and range limits, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanParams {
    pub angle_min: f64,
    pub angle_max: f64,
    pub angle_increment: f64,
    pub z_min: f64,
    pub z_max: f64,
    pub range_min: f64,
    pub range_max: f64,
    /// Metres per depth unit (0.001 for uint16 millimetres, 1 for float metres).
    pub depth_scale: f64,
}

/// A planar scan: `ranges[k]` at bearing `angle_min + k·angle_increment` from (origin_x, origin_y);
/// NaN = no reading.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarScan {
    pub origin_x: f64,
    pub origin_y: f64,
    pub angle_min: f64,
    pub angle_increment: f64,
    pub ranges: Vec<f32>,
}

impl ScanParams {
    /// Bearings spanning the horizontal field of view of `cam` (from its intrinsics and yaw), one
    /// bin per image column at the centre, in the band [z_min, z_max].
    pub fn for_camera(
        cam: &CameraModel,
        z_min: f64,
        z_max: f64,
        range_max: f64,
        depth_scale: f64,
    ) -> ScanParams {
        let yaw = {
            let x = cam.pose.rotation * nalgebra::Vector3::x();
            x.y.atan2(x.x)
        };
        let half_l = ((cam.cx + 0.5) / cam.fx).atan();
        let half_r = ((cam.width as f64 - 0.5 - cam.cx) / cam.fx).atan();
        ScanParams {
            angle_min: yaw - half_r,
            angle_max: yaw + half_l,
            angle_increment: 1.0 / cam.fx,
            z_min,
            z_max,
            range_min: 0.0,
            range_max,
            depth_scale,
        }
    }

    fn validate(&self) -> Result<usize> {
        if !(self.angle_increment.is_finite() && self.angle_increment > 0.0) {
            return Err(Error::input("angle_increment", "a finite value > 0 rad", self.angle_increment));
        }
        if !(self.angle_min.is_finite() && self.angle_max.is_finite() && self.angle_max >= self.angle_min) {
            return Err(Error::input(
                "angle_min, angle_max",
                "finite, angle_max ≥ angle_min",
                format!("{}, {}", self.angle_min, self.angle_max),
            ));
        }
        if self.angle_max - self.angle_min > 2.0 * std::f64::consts::PI + 1e-9 {
            return Err(Error::input("angle_max − angle_min", "≤ 2π", self.angle_max - self.angle_min));
        }
        let bins = ((self.angle_max - self.angle_min) / self.angle_increment).floor() as usize + 1;
        if bins > 1 << 22 {
            return Err(Error::input("bins", "≤ 2^22", bins));
        }
        if self.z_min.is_nan() || self.z_max.is_nan() || self.z_min > self.z_max {
            return Err(Error::input(
                "z_min, z_max",
                "z_min ≤ z_max",
                format!("{}, {}", self.z_min, self.z_max),
            ));
        }
        if !(self.range_min >= 0.0 && self.range_max > self.range_min) {
            return Err(Error::input(
                "range_min, range_max",
                "0 ≤ range_min < range_max",
                format!("{}, {}", self.range_min, self.range_max),
            ));
        }
        if !(self.depth_scale.is_finite() && self.depth_scale > 0.0) {
            return Err(Error::input("depth_scale", "a finite value > 0 m per unit", self.depth_scale));
        }
        Ok(bins)
    }
}

/// Reduce a depth image (row-major, `cam.height × cam.width`) to a planar scan.
pub fn depth_to_scan<T: DepthPixel>(depth: &[T], cam: &CameraModel, p: &ScanParams) -> Result<PlanarScan> {
    cam.validate()?;
    let bins = p.validate()?;
    if depth.len() != cam.width * cam.height {
        return Err(Error::input(
            "depth",
            format!("{} × {} pixels (the camera's)", cam.height, cam.width),
            depth.len(),
        ));
    }
    let r = cam.pose.rotation.to_rotation_matrix();
    let m = r.matrix();
    let t = cam.pose.translation.vector;
    let (w, fx, fy, cx, cy) = (cam.width, cam.fx, cam.fy, cam.cx, cam.cy);
    let two_pi = 2.0 * std::f64::consts::PI;
    let ranges = depth
        .par_chunks(w)
        .enumerate()
        .fold(
            || vec![f32::INFINITY; bins],
            |mut acc, (v, row)| {
                let b = -(v as f64 - cy) / fy;
                for (u, &d) in row.iter().enumerate() {
                    let z = d.to_depth() as f64 * p.depth_scale;
                    if z <= 0.0 {
                        continue;
                    }
                    let a = -(u as f64 - cx) / fx;
                    // body point (z, a·z, b·z) → target frame
                    let (bx, by, bz) = (z, a * z, b * z);
                    let px = m[(0, 0)] * bx + m[(0, 1)] * by + m[(0, 2)] * bz;
                    let py = m[(1, 0)] * bx + m[(1, 1)] * by + m[(1, 2)] * bz;
                    let pz = m[(2, 0)] * bx + m[(2, 1)] * by + m[(2, 2)] * bz + t.z;
                    if pz < p.z_min || pz > p.z_max {
                        continue;
                    }
                    let rr = (px * px + py * py).sqrt();
                    if rr < p.range_min || rr > p.range_max {
                        continue;
                    }
                    let mut ang = py.atan2(px) - p.angle_min;
                    ang -= two_pi * (ang / two_pi).floor();
                    let k = (ang / p.angle_increment).round() as usize;
                    if k < bins && (rr as f32) < acc[k] {
                        acc[k] = rr as f32;
                    }
                }
                acc
            },
        )
        .reduce(
            || vec![f32::INFINITY; bins],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x = x.min(y);
                }
                a
            },
        )
        .into_iter()
        .map(|v| if v.is_finite() { v } else { f32::NAN })
        .collect();
    Ok(PlanarScan {
        origin_x: t.x,
        origin_y: t.y,
        angle_min: p.angle_min,
        angle_increment: p.angle_increment,
        ranges,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_ahead_gives_its_distance_per_bearing() {
        // camera at (1, 2, 0.5) looking along +x at a wall x = 4 (3 m ahead): each column's depth
        // is 3 m, the horizontal range at bearing φ is 3 / cos φ
        let cam = CameraModel {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 60.0,
            cx: 31.5,
            cy: 23.5,
            pose: Pose::translation(1.0, 2.0, 0.5),
        };
        let depth = vec![3000u16; 64 * 48];
        let p = ScanParams::for_camera(&cam, 0.4, 0.6, 10.0, 0.001);
        let s = depth_to_scan(&depth, &cam, &p).unwrap();
        assert_eq!((s.origin_x, s.origin_y), (1.0, 2.0));
        let mut seen = 0;
        for (k, &r) in s.ranges.iter().enumerate() {
            if r.is_finite() {
                let phi = s.angle_min + k as f64 * s.angle_increment;
                assert!((r as f64 - 3.0 / phi.cos()).abs() < 0.02, "{k}: {r} vs {}", 3.0 / phi.cos());
                seen += 1;
            }
        }
        assert!(seen > 50, "{seen}");
        // outside the band: nothing
        let p2 = ScanParams { z_min: 2.0, z_max: 3.0, ..p };
        assert!(depth_to_scan(&depth, &cam, &p2).unwrap().ranges.iter().all(|r| r.is_nan()));
        // holes are no reading
        let holes = vec![0u16; 64 * 48];
        assert!(depth_to_scan(&holes, &cam, &p).unwrap().ranges.iter().all(|r| r.is_nan()));
    }
}
