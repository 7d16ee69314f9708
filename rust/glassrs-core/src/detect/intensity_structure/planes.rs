//! Frameless and curved glass across frames (Ye et al. 2023, Sec. III-C-2): every frameless glass
//! plane is kept in the world frame (through the frame's pose); for a new plane the nearest stored
//! plane origins on its left (−x′) and right (+x′) are found through a spatial index (a hash grid
//! over the world's x–y, the role of the paper's quadtree); each is joined to the new origin by a
//! quadratic Bézier curve (Eq. 6) whose control point is where the two planes' traces meet in the
//! top view. The curves are kept in a tree: its nodes are the curve ends (plane origins), each new
//! node a child of its left neighbour (else of its right one). Beams of later frames that cross a
//! curve, or the region of a stored plane (framed planes are stored too, unlinked), inside its
//! height band are moved onto it.

use std::collections::HashMap;

use nalgebra::{Isometry3, Vector3};

use super::candidates::point;
use super::config::Config;
use super::reconstruct::Outputs;
use crate::frame::Frame;
use crate::geometry::bezier::QuadBezier2;
use crate::geometry::plane::PlaneFrame;
use crate::labels::Label;

/// A stored glass plane (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StoredPlane {
    /// The plane frame (origin p_o, X′, Y′, Z′) in the world.
    pub frame: PlaneFrame,
    /// World height band of the pane seen in that frame, m.
    pub z_min: f64,
    pub z_max: f64,
    /// Extent of its region along X′, m (the pane seen in that frame).
    pub x_min: f64,
    pub x_max: f64,
    /// Index of the detector's frame it came from.
    pub frame_index: u64,
    /// Parent node in the curve tree.
    pub parent: Option<usize>,
}

/// A curve between two stored planes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curve {
    /// Plane indices of its ends: `from` = p_l (t = 0), `to` = p_o (t = 1).
    pub from: usize,
    pub to: usize,
    /// Top-view curve, world x–y, m.
    pub bezier: QuadBezier2,
    /// Height band where beams are moved onto it, m.
    pub z_min: f64,
    pub z_max: f64,
}

/// The planes and curves kept across frames.
#[derive(Debug, Clone, Default)]
pub struct PlaneStore {
    pub planes: Vec<StoredPlane>,
    pub curves: Vec<Curve>,
    /// Curves per plane (the tree's branches at each node).
    adjacency: Vec<Vec<usize>>,
    cell: f64,
    index: HashMap<(i64, i64), Vec<usize>>,
}

impl PlaneStore {
    fn key(&self, p: &Vector3<f64>) -> (i64, i64) {
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64)
    }

    /// Forget everything.
    pub fn clear(&mut self) {
        *self = PlaneStore::default();
    }

    /// Stored planes whose origins lie within `radius` of `p` (top view).
    fn near(&self, p: &Vector3<f64>, radius: f64) -> Vec<usize> {
        let mut out = Vec::new();
        if self.cell <= 0.0 {
            return out;
        }
        let (kx, ky) = self.key(p);
        let k = (radius / self.cell).ceil() as i64;
        for dx in -k..=k {
            for dy in -k..=k {
                if let Some(v) = self.index.get(&(kx + dx, ky + dy)) {
                    for &i in v {
                        let o = self.planes[i].frame.origin;
                        if (o.x - p.x).hypot(o.y - p.y) <= radius {
                            out.push(i);
                        }
                    }
                }
            }
        }
        out
    }

    /// Add a plane (world frame); returns the number of curves made (0–2), or `None` when a stored
    /// origin already lies within `merge_distance_m` (the same glass seen again) or the store is
    /// full.
    pub fn add(&mut self, plane: StoredPlane, link: bool, cfg: &Config) -> Option<usize> {
        if self.cell <= 0.0 {
            self.cell = cfg.link_distance_m.max(1e-3);
        }
        if self.planes.len() >= cfg.max_planes {
            return None;
        }
        let o = plane.frame.origin;
        let near = self.near(&o, cfg.link_distance_m);
        if near.iter().any(|&i| {
            let q = self.planes[i].frame.origin;
            (q - o).norm() <= cfg.merge_distance_m
        }) {
            return None;
        }
        let x = plane.frame.x;
        // nearest on each side of the normal: left is −x′
        type Nearest = Option<(usize, f64)>;
        let (mut left, mut right): (Nearest, Nearest) = (None, None);
        for &i in &near {
            let q = self.planes[i].frame.origin;
            let v = q - o;
            let d = v.x.hypot(v.y);
            let side = v.x * x.x + v.y * x.y;
            let slot = if side < 0.0 { &mut left } else { &mut right };
            if slot.is_none_or(|(_, bd)| d < bd) {
                *slot = Some((i, d));
            }
        }
        let id = self.planes.len();
        let mut p = plane;
        p.parent = left.or(right).map(|(i, _)| i);
        self.planes.push(p);
        self.adjacency.push(Vec::new());
        let key = self.key(&o);
        self.index.entry(key).or_default().push(id);
        let mut made = 0;
        if !link {
            return Some(0);
        }
        for (i, _) in [left, right].into_iter().flatten() {
            let q = self.planes[i];
            let z_min = q.z_min.max(p.z_min);
            let z_max = q.z_max.min(p.z_max);
            if z_max <= z_min {
                continue;
            }
            let bezier = QuadBezier2::joining(
                [q.frame.origin.x, q.frame.origin.y],
                [q.frame.x.x, q.frame.x.y],
                [o.x, o.y],
                [x.x, x.y],
            );
            let c = self.curves.len();
            self.curves.push(Curve { from: i, to: id, bezier, z_min, z_max });
            self.adjacency[i].push(c);
            self.adjacency[id].push(c);
            made += 1;
        }
        Some(made)
    }

    /// Curves meeting plane `i`.
    pub fn curves_of(&self, i: usize) -> &[usize] {
        &self.adjacency[i]
    }

    /// Move the beams of `frame` (pose sensor → world) that cross a stored curve inside its band
    /// onto it; returns the beams reconstructed.
    pub fn reconstruct(
        &self,
        frame: &Frame,
        pose: &Isometry3<f64>,
        cfg: &Config,
        out: &mut Outputs<'_>,
    ) -> usize {
        let o = pose.translation.vector;
        let inv = pose.inverse();
        let mut moved = 0;
        let cols = frame.columns;
        // every curve, and every stored plane's own region as a straight segment
        let segments = self.planes.iter().filter(|p| p.x_max > p.x_min).map(|p| {
            let a = p.frame.origin + p.frame.x * p.x_min;
            let b = p.frame.origin + p.frame.x * p.x_max;
            Curve {
                from: 0,
                to: 0,
                bezier: QuadBezier2 {
                    a: [a.x, a.y],
                    m: [0.5 * (a.x + b.x), 0.5 * (a.y + b.y)],
                    b: [b.x, b.y],
                },
                z_min: p.z_min,
                z_max: p.z_max,
            }
        });
        let all: Vec<Curve> = self.curves.iter().copied().chain(segments).collect();
        for c in &all {
            // near enough?
            let ends = [c.bezier.a, c.bezier.m, c.bezier.b];
            if ends.iter().all(|e| (e[0] - o.x).hypot(e[1] - o.y) > cfg.curve_range_m) {
                continue;
            }
            // the curve's azimuth interval in the sensor frame (sampled), as a centre and half-width
            let mut az = Vec::with_capacity(9);
            for k in 0..=8 {
                let p = c.bezier.eval(k as f64 / 8.0);
                for z in [c.z_min, c.z_max] {
                    let s = inv.transform_point(&nalgebra::Point3::new(p[0], p[1], z));
                    az.push(s.y.atan2(s.x).to_degrees());
                }
            }
            let centre = {
                let (sx, sy) = az
                    .iter()
                    .fold((0.0, 0.0), |(a, b), v| (a + v.to_radians().cos(), b + v.to_radians().sin()));
                sy.atan2(sx).to_degrees()
            };
            let half = az.iter().map(|a| wrap_deg(a - centre).abs()).fold(0.0, f64::max) + 0.5;
            if half > 90.0 {
                continue; // the sensor stands on the curve's chord: no single-sided bearing interval
            }
            for col in 0..cols {
                if wrap_deg(frame.azimuth_deg[col] as f64 - centre).abs() > half {
                    continue;
                }
                // the rings of a column share their horizontal direction unless the pose tilts:
                // the crossing's horizontal distance along it is found once and reused
                let mut crossing: Option<([f64; 2], Option<f64>)> = None;
                for ring in 0..frame.rings {
                    let i = ring * cols + col;
                    if out.labels[i] == Label::Glass as u8 || out.labels[i] == Label::BehindGlass as u8 {
                        continue;
                    }
                    let Some(p) = point(frame, i) else { continue };
                    let r = frame.range[i] as f64;
                    let dw = pose.rotation * (p / r);
                    let hl = (dw.x * dw.x + dw.y * dw.y).sqrt();
                    if hl == 0.0 {
                        continue;
                    }
                    let d = [dw.x / hl, dw.y / hl];
                    let h = match crossing {
                        Some((e, h))
                            if (e[0] * d[1] - e[1] * d[0]).abs() <= 1e-12
                                && e[0] * d[0] + e[1] * d[1] > 0.0 =>
                        {
                            h
                        }
                        _ => {
                            let h = c.bezier.intersect_ray([o.x, o.y], d).map(|(h, _)| h);
                            crossing = Some((d, h));
                            h
                        }
                    };
                    // the crossing's distance along the beam
                    let Some(u) = h.map(|h| h / hl) else { continue };
                    let z = o.z + u * dw.z;
                    if z < c.z_min || z > c.z_max || u > cfg.curve_range_m {
                        continue;
                    }
                    if r > u + cfg.plane_tolerance_m {
                        out.labels[i] = Label::BehindGlass as u8;
                        out.reconstructed[i] = true;
                        out.range[i] = u as f32;
                        let q = p / r * u;
                        out.x[i] = q.x as f32;
                        out.y[i] = q.y as f32;
                        out.z[i] = q.z as f32;
                        out.prob[i] = 0.7;
                        moved += 1;
                    } else if r >= u - cfg.plane_tolerance_m
                        && (frame.intensity[i] as f64) < cfg.boundary_min_intensity
                    {
                        out.labels[i] = Label::Glass as u8;
                        out.prob[i] = 0.7;
                    }
                }
            }
        }
        moved
    }
}

/// An angle difference in degrees wrapped to [−180, 180] (inputs within ±540°, as the difference
/// of two azimuths; without the library call of a remainder).
#[inline]
fn wrap_deg(d: f64) -> f64 {
    if d > 180.0 {
        if d - 360.0 > 180.0 {
            d - 720.0
        } else {
            d - 360.0
        }
    } else if d < -180.0 {
        if d + 360.0 < -180.0 {
            d + 720.0
        } else {
            d + 360.0
        }
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_at(x: f64, y: f64, yaw: f64, z0: f64, z1: f64) -> StoredPlane {
        // a plane facing the origin side: normal (cos yaw, sin yaw, 0)
        let f = PlaneFrame::new(Vector3::new(x, y, 0.9), Vector3::new(yaw.cos(), yaw.sin(), 0.0)).unwrap();
        StoredPlane { frame: f, z_min: z0, z_max: z1, x_min: -0.1, x_max: 0.1, frame_index: 0, parent: None }
    }

    #[test]
    fn planes_of_an_arc_are_joined_by_curves_on_the_arc() {
        // tangent planes of a circle of radius 1.5 about the origin at −20°, 0°, +20°
        let cfg = Config::default();
        let mut s = PlaneStore::default();
        let r = 1.5f64;
        for deg in [-20.0f64, 20.0, 0.0] {
            let a = deg.to_radians();
            let made = s.add(plane_at(r * a.cos(), r * a.sin(), a, 0.5, 1.3), true, &cfg).unwrap();
            if deg == 0.0 {
                assert_eq!(made, 2, "the middle plane joins both");
            }
        }
        assert_eq!(s.curves.len(), 2);
        for c in &s.curves {
            for k in 0..=20 {
                let p = c.bezier.eval(k as f64 / 20.0);
                assert!((p[0].hypot(p[1]) - r).abs() < 0.004, "{p:?}");
            }
        }
        // the same place again is not stored
        assert_eq!(s.add(plane_at(r, 0.0, 0.0, 0.5, 1.3), true, &cfg), None);
        // far away: stored, no curve
        assert_eq!(s.add(plane_at(9.0, 9.0, 0.0, 0.5, 1.3), true, &cfg), Some(0));
        assert_eq!(s.curves_of(2).len(), 2);
        // left is −x′ = +y for a plane facing +x: the +20° plane (index 1) is the parent
        assert_eq!(s.planes[2].parent, Some(1));
    }
}
