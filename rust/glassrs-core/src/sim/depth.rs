//! Active-stereo depth camera (RealSense D435-like) with glass: holes (0) or wrong, through-glass
//! depth on glass, millimetre noise elsewhere.
//!
//! Outside glass the depth noise is the stereo law σ_z = z²·σ_d / (f·b) (σ_d the RMS subpixel
//! disparity error, b the baseline): 1–2 mm at 1 m for f = 615–921 px, b = 50 mm, σ_d = 0.08 px.
//! On glass the projected pattern and the scene texture are seen through (or mirrored by) the
//! sheet: a pixel is a hole with probability p = `glass_hole_base` + `glass_hole_per_deg`·θ
//! (+ `glass_hole_per_extra_sheet` per further sheet), clamped to [0, 1], in spatially correlated
//! blobs (a Gaussian random field with correlation length `hole_blob_px`, thresholded so that
//! each pixel is a hole with exactly p); otherwise it reports the depth of the surface behind the
//! glass with the larger disparity noise `glass_subpixel`. With the defaults the hole share on
//! transparent objects spans ≈ 30 % (normal incidence) to ≈ 75 % (grazing), the 29–77 % measured
//! on the D435 frames of ClearGrasp; the through-glass error then follows from the geometry (a
//! bottle on a table: centimetres; a glass wall: metres).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::raycast::Tracer;
use super::rng::BeamRng;
use super::scene::{MaterialKind, Scene};
use crate::error::{Error, Result};
use crate::frame::Pose;

/// Intrinsics and noise of the depth camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthCamera {
    pub width: usize,
    pub height: usize,
    /// Focal lengths and principal point, pixels.
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Stereo baseline, m (D435: 50 mm).
    pub baseline_m: f64,
    /// RMS subpixel disparity error on ordinary surfaces, px (Intel's typical 0.08).
    pub subpixel: f64,
    /// RMS disparity error of a through-glass match, px.
    pub glass_subpixel: f64,
    /// Depth range, m (outside: 0 = no depth).
    pub min_depth_m: f64,
    pub max_depth_m: f64,
    /// Depth unit, m (D435: 1 mm).
    pub depth_unit_m: f64,
    /// Hole probability on glass at normal incidence, its growth per degree of incidence and per
    /// further sheet.
    pub glass_hole_base: f64,
    pub glass_hole_per_deg: f64,
    pub glass_hole_per_extra_sheet: f64,
    /// Correlation length of hole blobs, px.
    pub hole_blob_px: f64,
}

impl Default for DepthCamera {
    /// 640 × 480, fx = fy = 615 px, principal point at the centre.
    fn default() -> Self {
        DepthCamera {
            width: 640,
            height: 480,
            fx: 615.0,
            fy: 615.0,
            cx: 319.5,
            cy: 239.5,
            baseline_m: 0.05,
            subpixel: 0.08,
            glass_subpixel: 0.3,
            min_depth_m: 0.1,
            max_depth_m: 10.0,
            depth_unit_m: 0.001,
            glass_hole_base: 0.29,
            glass_hole_per_deg: 0.0055,
            glass_hole_per_extra_sheet: 0.15,
            hole_blob_px: 6.0,
        }
    }
}

impl DepthCamera {
    /// The 1280 × 720 intrinsics of the ClearGrasp D435 captures (fx = fy = 921, cx 642, cy 359).
    pub fn d435_1280() -> DepthCamera {
        DepthCamera {
            width: 1280,
            height: 720,
            fx: 921.0,
            fy: 921.0,
            cx: 642.0,
            cy: 359.0,
            ..DepthCamera::default()
        }
    }

    /// Check every value; errors name the field.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 || self.width * self.height > 50_000_000 {
            return Err(Error::input(
                "width × height",
                "1 to 5·10⁷ pixels",
                format!("{} × {}", self.width, self.height),
            ));
        }
        for (n, v) in [
            ("fx", self.fx),
            ("fy", self.fy),
            ("baseline_m", self.baseline_m),
            ("max_depth_m", self.max_depth_m),
            ("hole_blob_px", self.hole_blob_px),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(n, "a finite number > 0", v));
            }
        }
        for (n, v) in [
            ("cx", self.cx),
            ("cy", self.cy),
            ("subpixel", self.subpixel),
            ("glass_subpixel", self.glass_subpixel),
            ("min_depth_m", self.min_depth_m),
            ("depth_unit_m", self.depth_unit_m),
            ("glass_hole_base", self.glass_hole_base),
            ("glass_hole_per_deg", self.glass_hole_per_deg),
            ("glass_hole_per_extra_sheet", self.glass_hole_per_extra_sheet),
        ] {
            if !v.is_finite() || (n != "cx" && n != "cy" && v < 0.0) {
                return Err(Error::input(n, "a finite number ≥ 0", v));
            }
        }
        Ok(())
    }

    /// Stereo depth noise σ (m) at depth `z` for a disparity error `sub` (px).
    pub fn depth_sigma(&self, z: f64, sub: f64) -> f64 {
        z * z * sub / (self.fx * self.baseline_m)
    }
}

/// A simulated depth image with its truth; all arrays row-major `height × width`.
#[derive(Debug, Clone, Default)]
pub struct DepthOutput {
    pub width: usize,
    pub height: usize,
    /// Measured depth (z along the optical axis), m; 0 = hole / no depth.
    pub depth_m: Vec<f32>,
    /// True depth of the first surface (glass included), m; 0 = nothing within range.
    pub true_depth_m: Vec<f32>,
    /// True depth of the first non-glass surface, m; 0 = none.
    pub background_depth_m: Vec<f32>,
    /// 1 where the pixel's ray meets glass first.
    pub glass_mask: Vec<u8>,
}

fn erf(x: f64) -> f64 {
    // Abramowitz–Stegun 7.1.26 (|error| < 1.5e-7)
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        -y
    }
}

/// Standard normal value of lattice node (i, j): its own stream.
fn lattice(seed: u64, frame: u64, i: i64, j: i64) -> f64 {
    let key = ((i as u64) << 32) ^ (j as u64 & 0xFFFF_FFFF) ^ 0xA5A5_0000_0000_0000;
    BeamRng::new(seed ^ 0x5EED_DEB7, frame, key).normal()
}

/// A Gaussian random field with unit variance at every pixel (bilinear interpolation of a
/// lattice of independent normals, renormalised by the weights' norm).
fn field(seed: u64, frame: u64, u: f64, v: f64, cell: f64) -> f64 {
    let (x, y) = (u / cell, v / cell);
    let (i, j) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - i as f64, y - j as f64);
    let w = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    let z = w[0] * lattice(seed, frame, i, j)
        + w[1] * lattice(seed, frame, i + 1, j)
        + w[2] * lattice(seed, frame, i, j + 1)
        + w[3] * lattice(seed, frame, i + 1, j + 1);
    z / (w.iter().map(|a| a * a).sum::<f64>()).sqrt()
}

/// Render one depth image from `pose` (camera body → world, ROS axes: x forward = optical axis,
/// y left, z up).
pub fn simulate_depth(
    scene: &Scene,
    cam: &DepthCamera,
    pose: &Pose,
    seed: u64,
    frame: u64,
) -> Result<DepthOutput> {
    cam.validate()?;
    let ok = pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite());
    if !ok {
        return Err(Error::input("pose", "a finite rigid transform", format!("{pose}")));
    }
    let tracer = Tracer::new(scene);
    let origin = [pose.translation.x, pose.translation.y, pose.translation.z];
    let (w, h) = (cam.width, cam.height);
    let rm = pose.rotation.to_rotation_matrix();
    // the world direction (unit) of pixel (u, v) and its depth per unit of ray length: the
    // optical ray (a, b, 1) in body axes is (1, −a, −b)
    let ray = |u: f64, v: f64| {
        let a = (u - cam.cx) / cam.fx;
        let b = (v - cam.cy) / cam.fy;
        let n = (1.0 + a * a + b * b).sqrt();
        let dw = rm * nalgebra::Vector3::new(1.0 / n, -a / n, -b / n);
        ([dw.x, dw.y, dw.z], 1.0 / n)
    };
    // nearest first, so each cast stops at the first object beyond its best hit
    let spans = tracer.spans(origin);
    let dmin = tracer.min_distances(origin);
    let mut depth = vec![0f32; w * h];
    let mut true_depth = vec![0f32; w * h];
    let mut background_depth = vec![0f32; w * h];
    let mut glass_mask = vec![0u8; w * h];
    // bands of rows in parallel; within a band, blocks of columns share one candidate list (the
    // objects whose azimuth span meets the block's rays)
    depth
        .par_chunks_mut(w * BAND_ROWS)
        .zip(true_depth.par_chunks_mut(w * BAND_ROWS))
        .zip(background_depth.par_chunks_mut(w * BAND_ROWS))
        .zip(glass_mask.par_chunks_mut(w * BAND_ROWS))
        .enumerate()
        .for_each(|(band, (((o_depth, o_true), o_back), o_mask))| {
            let v0 = band * BAND_ROWS;
            let v1 = v0 + o_depth.len() / w - 1;
            let mut ids = Vec::with_capacity(spans.len());
            let mut cands = super::raycast::Candidates::default();
            for u0 in (0..w).step_by(BLOCK_COLS) {
                let u1 = (u0 + BLOCK_COLS - 1).min(w - 1);
                let corners =
                    [(u0, v0), (u1, v0), (u0, v1), (u1, v1)].map(|(u, v)| ray(u as f64, v as f64).0);
                block_candidates(&spans, &corners, &mut ids);
                tracer.fill_candidates(&mut ids, Some(&dmin), &mut cands);
                for v in v0..=v1 {
                    for u in u0..=u1 {
                        let k = (v - v0) * w + u;
                        let (d, zf) = ray(u as f64, v as f64);
                        let px =
                            pixel(&tracer, &cands, cam, origin, d, zf, seed, frame, (v * w + u) as u64, u, v);
                        o_depth[k] = px.0;
                        o_true[k] = px.1;
                        o_back[k] = px.2;
                        o_mask[k] = px.3;
                    }
                }
            }
        });
    Ok(DepthOutput {
        width: w,
        height: h,
        depth_m: depth,
        true_depth_m: true_depth,
        background_depth_m: background_depth,
        glass_mask,
    })
}

/// Rows of one parallel task, and columns of one candidate list.
const BAND_ROWS: usize = 8;
const BLOCK_COLS: usize = 8;

/// The objects that a ray inside the pinhole cone of the four `corners` (unit world directions
/// of a rectangle of pixels) can meet, into `out`: those whose xy azimuth span meets the
/// corners' azimuth interval. Along a great-circle arc that keeps clear of the vertical the
/// azimuth is monotone, so the cone's azimuths lie between its corners'; when the vertical may
/// lie inside the cone (a corner within the cone's own angular diameter of it), every object.
fn block_candidates(spans: &[super::raycast::Span], corners: &[[f64; 3]; 4], out: &mut Vec<u32>) {
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let mut cos_diam = 1.0f64;
    for i in 0..4 {
        for j in i + 1..4 {
            cos_diam = cos_diam.min(dot(&corners[i], &corners[j]));
        }
    }
    // |sin| of the angle to the vertical is the horizontal length; near the vertical: all
    let sin_diam = (1.0 - cos_diam * cos_diam).max(0.0).sqrt();
    let clear = corners.iter().all(|c| c[0].hypot(c[1]) > sin_diam + 0.05) && cos_diam > 0.0;
    if !clear {
        out.clear();
        out.extend(0..spans.len() as u32);
        return;
    }
    super::lidar::sector_candidates(spans, corners, 1e-3, out);
}

/// One pixel along world direction `d` (`zf`: depth per unit of ray length): (measured depth,
/// true depth of the first surface, depth of the first non-glass surface, glass mask).
#[allow(clippy::too_many_arguments)]
#[inline]
fn pixel(
    tracer: &Tracer,
    cands: &super::raycast::Candidates,
    cam: &DepthCamera,
    origin: [f64; 3],
    d: [f64; 3],
    zf: f64,
    seed: u64,
    frame: u64,
    index: u64,
    u: usize,
    v: usize,
) -> (f32, f32, f32, u8) {
    let mut out = (0f32, 0f32, 0f32, 0u8);
    let mut t = 0.0;
    let mut p = origin;
    let mut skip = None;
    let mut first: Option<(f64, bool, f64)> = None; // (depth, glass, cosine of the incidence)
    let mut sheets = 0;
    let mut background = None;
    for _ in 0..12 {
        let Some(hit) = tracer.nearest_in(p, d, cam.max_depth_m / zf + 1.0 - t, cands, skip, t) else {
            break;
        };
        t += hit.t;
        let ob = &tracer.objects[hit.object];
        let cos_t = -(d[0] * hit.normal[0] + d[1] * hit.normal[1] + d[2] * hit.normal[2]);
        let glass = ob.material == MaterialKind::Glass;
        if first.is_none() {
            first = Some((t * zf, glass, cos_t));
        }
        if glass {
            sheets += 1;
            p = [p[0] + d[0] * hit.t, p[1] + d[1] * hit.t, p[2] + d[2] * hit.t];
            skip = Some(hit.object);
        } else {
            background = Some(t * zf);
            break;
        }
    }
    let in_range = |z: f64| z >= cam.min_depth_m && z <= cam.max_depth_m;
    let quant = |z: f64| {
        if cam.depth_unit_m > 0.0 {
            (z / cam.depth_unit_m).round() * cam.depth_unit_m
        } else {
            z
        }
    };
    let mut rng = BeamRng::new(seed, frame, index);
    if let Some(bz) = background {
        if in_range(bz) {
            out.2 = bz as f32;
        }
    }
    let Some((z0, glass, cos_t)) = first else { return out };
    if in_range(z0) {
        out.1 = z0 as f32;
    }
    let meas = if glass {
        out.3 = 1;
        let theta = cos_t.clamp(0.0, 1.0).acos().to_degrees();
        let p_hole = (cam.glass_hole_base
            + cam.glass_hole_per_deg * theta
            + cam.glass_hole_per_extra_sheet * (sheets as f64 - 1.0).max(0.0))
        .clamp(0.0, 1.0);
        let g = field(seed, frame, u as f64, v as f64, cam.hole_blob_px);
        let hole = 0.5 * (1.0 + erf(g / std::f64::consts::SQRT_2)) < p_hole;
        match background {
            Some(bz) if !hole => bz + cam.depth_sigma(bz, cam.glass_subpixel) * rng.normal(),
            _ => 0.0,
        }
    } else {
        z0 + cam.depth_sigma(z0, cam.subpixel) * rng.normal()
    };
    if meas > 0.0 && in_range(meas) {
        out.0 = quant(meas) as f32;
    }
    out
}
#[cfg(test)]
mod tests {
    use super::super::scene::{Finite, Fraction, ObjectSpec, Positive};
    use super::*;

    /// The image traced against every object of the scene, pixel by pixel (the reference of the
    /// per-block candidate lists).
    fn brute_force(scene: &Scene, cam: &DepthCamera, pose: &Pose, seed: u64) -> DepthOutput {
        let tracer = Tracer::new(scene);
        let origin = [pose.translation.x, pose.translation.y, pose.translation.z];
        let mut o = DepthOutput { width: cam.width, height: cam.height, ..Default::default() };
        for v in 0..cam.height {
            for u in 0..cam.width {
                let a = (u as f64 - cam.cx) / cam.fx;
                let b = (v as f64 - cam.cy) / cam.fy;
                let n = (1.0 + a * a + b * b).sqrt();
                let dw = pose.rotation * nalgebra::Vector3::new(1.0 / n, -a / n, -b / n);
                let idx = (v * cam.width + u) as u64;
                let px = pixel(
                    &tracer,
                    tracer.all(),
                    cam,
                    origin,
                    [dw.x, dw.y, dw.z],
                    1.0 / n,
                    seed,
                    0,
                    idx,
                    u,
                    v,
                );
                o.depth_m.push(px.0);
                o.true_depth_m.push(px.1);
                o.background_depth_m.push(px.2);
                o.glass_mask.push(px.3);
            }
        }
        o
    }

    #[test]
    fn candidate_culling_sees_what_every_object_gives() {
        // a glass meeting room in an open office (many objects), level, pitched, and looking
        // nearly straight down and up (the vertical inside the image: every object a candidate)
        let fam = super::super::families::family("glass_room", 7).unwrap();
        let cam = DepthCamera {
            width: 96,
            height: 72,
            fx: 80.0,
            fy: 80.0,
            cx: 47.5,
            cy: 35.5,
            ..Default::default()
        };
        let [x, y] = fam.waypoints[0];
        let mut glass = 0;
        for (yaw, pitch) in [(0.3f64, 0.0f64), (2.0, 0.35), (-2.5, -0.3), (1.0, 1.45), (4.0, -1.5)] {
            let rot = nalgebra::UnitQuaternion::from_euler_angles(0.0, pitch, yaw);
            let pose = Pose::from_parts(nalgebra::Translation3::new(x, y, 0.8), rot);
            let fast = simulate_depth(&fam.scene, &cam, &pose, 3, 0).unwrap();
            let slow = brute_force(&fam.scene, &cam, &pose, 3);
            let diff = |a: &[f32], b: &[f32]| a.iter().zip(b).filter(|(p, q)| (*p - *q).abs() > 1e-4).count();
            assert_eq!(fast.glass_mask, slow.glass_mask, "yaw {yaw} pitch {pitch}");
            assert_eq!(diff(&fast.true_depth_m, &slow.true_depth_m), 0, "yaw {yaw} pitch {pitch}");
            assert_eq!(
                diff(&fast.background_depth_m, &slow.background_depth_m),
                0,
                "yaw {yaw} pitch {pitch}"
            );
            assert_eq!(diff(&fast.depth_m, &slow.depth_m), 0, "yaw {yaw} pitch {pitch}");
            glass += fast.glass_mask.iter().filter(|&&m| m == 1).count();
        }
        assert!(glass > 100, "{glass} glass pixels");
    }

    #[test]
    fn noise_outside_glass_and_holes_on_glass() {
        let mut s = Scene::new("d");
        s.add(ObjectSpec::Box {
            center: [Finite(1.55), Finite(0.0), Finite(0.0)],
            size: [Positive(0.1), Positive(10.0), Positive(10.0)],
            yaw_deg: Finite(0.0),
            material: MaterialKind::Opaque,
            reflectivity: Fraction(0.5),
        })
        .unwrap();
        // a glass sheet in front of the left half of the image at 1 m
        s.add(ObjectSpec::Pane {
            from: [Finite(1.0), Finite(3.0)],
            to: [Finite(1.0), Finite(0.0)],
            height: Positive(4.0),
            base: Finite(-2.0),
            thickness: Positive(0.006),
            glazing: 1,
            gap: Positive(0.016),
            frame: None,
            frame_depth: Positive(0.06),
            frame_reflectivity: Fraction(0.3),
        })
        .unwrap();
        let cam = DepthCamera { depth_unit_m: 0.0, ..DepthCamera::default() };
        let o = simulate_depth(&s, &cam, &Pose::identity(), 5, 0).unwrap();
        let (mut n_out, mut e2, mut n_glass, mut holes, mut through) = (0usize, 0.0, 0usize, 0usize, 0usize);
        for i in 0..o.depth_m.len() {
            if o.glass_mask[i] == 1 {
                n_glass += 1;
                assert!((o.true_depth_m[i] - 0.997).abs() < 1e-4); // front face of the 6 mm sheet
                if o.depth_m[i] == 0.0 {
                    holes += 1;
                } else {
                    through += 1;
                    assert!(
                        ((o.depth_m[i] - 1.5).abs() as f64) < 6.0 * cam.depth_sigma(1.5, cam.glass_subpixel)
                    );
                }
            } else if o.depth_m[i] > 0.0 {
                n_out += 1;
                e2 += ((o.depth_m[i] - o.true_depth_m[i]) as f64).powi(2);
                assert!((o.true_depth_m[i] - 1.5).abs() < 1e-4);
            }
        }
        let sd = (e2 / n_out as f64).sqrt();
        let want = 1.5f64 * 1.5 * 0.08 / (615.0 * 0.05);
        assert!((sd / want - 1.0).abs() < 0.05, "{sd} vs {want}");
        // hole share: mean of p over the glass pixels (θ from the pixel ray angle)
        let mut p_sum = 0.0;
        for v in 0..cam.height {
            for u in 0..cam.width {
                if o.glass_mask[v * cam.width + u] == 1 {
                    let a = (u as f64 - cam.cx) / cam.fx;
                    let b = (v as f64 - cam.cy) / cam.fy;
                    let th = (1.0 / (1.0 + a * a + b * b).sqrt()).acos().to_degrees();
                    p_sum += 0.29 + 0.0055 * th;
                }
            }
        }
        let want_holes = p_sum / n_glass as f64;
        let got = holes as f64 / n_glass as f64;
        assert!(n_glass > 100_000 && through > 0);
        assert!((got - want_holes).abs() < 0.05, "holes {got} vs {want_holes}");
    }
}
