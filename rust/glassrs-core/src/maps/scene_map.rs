//! The true maps of a simulated scene: the horizontal slice of its objects at one height,
//! rasterised on a grid. A cell is occupied when its square overlaps an object's slice (exact
//! tests: separating axes for yawed boxes, closest point for vertical cylinders); it is a glass
//! cell when it overlaps glass and nothing else, an opaque cell when it overlaps only non-glass
//! objects, and mixed when it overlaps both (a pane's frame, a pillar at a pane's edge).

use crate::error::{Error, Result};
use crate::sim::scene::{MaterialKind, Primitive, Scene};

/// Per cell: 0 free, 1 opaque (non-glass only), 2 glass only, 3 mixed.
pub const FREE: u8 = 0;
pub const OPAQUE: u8 = 1;
pub const GLASS: u8 = 2;
pub const MIXED: u8 = 3;

/// Rasterise the slice of `scene` at height `z` on the grid (`resolution`, lower-left corner
/// `origin`, `width × height` cells, row 0 = lowest y). Returns one class per cell, row-major.
pub fn rasterize(
    scene: &Scene,
    z: f64,
    resolution: f64,
    origin: [f64; 2],
    width: usize,
    height: usize,
) -> Result<Vec<u8>> {
    rasterize_band(scene, [z, z], resolution, origin, width, height)
}

/// [`rasterize`] for every object that meets the heights `band` = [z_lo, z_hi] (a robot's body:
/// what it would run into between the floor and its top), each by the footprint of its slice.
pub fn rasterize_band(
    scene: &Scene,
    band: [f64; 2],
    resolution: f64,
    origin: [f64; 2],
    width: usize,
    height: usize,
) -> Result<Vec<u8>> {
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::input("resolution", "a finite value > 0 m", resolution));
    }
    let n = width
        .checked_mul(height)
        .filter(|&n| n > 0 && n <= 1 << 28)
        .ok_or_else(|| Error::input("width×height", "1 … 2^28 cells", format!("{width}×{height}")))?;
    let [z_lo, z_hi] = band;
    if !(z_lo.is_finite()
        && z_hi.is_finite()
        && z_lo <= z_hi
        && origin[0].is_finite()
        && origin[1].is_finite())
    {
        return Err(Error::input(
            "z band, origin",
            "finite values, z_lo ≤ z_hi",
            format!("{band:?}, {origin:?}"),
        ));
    }
    let mut out = vec![FREE; n];
    for o in &scene.objects {
        let bit = if o.material == MaterialKind::Glass { GLASS } else { OPAQUE };
        // xy bounding box of the slice, and the overlap test of a cell square with it
        let (lo, hi): ([f64; 2], [f64; 2]) = match o.primitive {
            Primitive::Cuboid { center, half, yaw } => {
                if z_lo > center[2] + half[2] || z_hi < center[2] - half[2] {
                    continue;
                }
                let (s, c) = yaw.sin_cos();
                let ex = (c * half[0]).abs() + (s * half[1]).abs();
                let ey = (s * half[0]).abs() + (c * half[1]).abs();
                ([center[0] - ex, center[1] - ey], [center[0] + ex, center[1] + ey])
            }
            Primitive::Cylinder { center, z0, z1, radius } => {
                if z_hi < z0.min(z1) || z_lo > z0.max(z1) {
                    continue;
                }
                ([center[0] - radius, center[1] - radius], [center[0] + radius, center[1] + radius])
            }
        };
        let j0 = ((lo[0] - origin[0]) / resolution).floor().max(0.0) as usize;
        let i0 = ((lo[1] - origin[1]) / resolution).floor().max(0.0) as usize;
        let j1 = (((hi[0] - origin[0]) / resolution).floor() + 1.0).clamp(0.0, width as f64) as usize;
        let i1 = (((hi[1] - origin[1]) / resolution).floor() + 1.0).clamp(0.0, height as f64) as usize;
        for i in i0..i1 {
            for j in j0..j1 {
                let cx0 = origin[0] + j as f64 * resolution;
                let cy0 = origin[1] + i as f64 * resolution;
                let sq = ([cx0, cy0], [cx0 + resolution, cy0 + resolution]);
                let hit = match o.primitive {
                    Primitive::Cuboid { center, half, yaw } => {
                        box_overlaps(sq, [center[0], center[1]], [half[0], half[1]], yaw)
                    }
                    Primitive::Cylinder { center, radius, .. } => {
                        let px = center[0].clamp(sq.0[0], sq.1[0]);
                        let py = center[1].clamp(sq.0[1], sq.1[1]);
                        (px - center[0]).hypot(py - center[1]) < radius
                    }
                };
                if hit {
                    out[i * width + j] |= bit;
                }
            }
        }
    }
    Ok(out)
}

/// Does the axis-aligned square `sq` overlap (with positive area) the rectangle of centre `c`,
/// half extents `h` and yaw `yaw`? Separating axes: x, y and the rectangle's two axes.
fn box_overlaps(sq: ([f64; 2], [f64; 2]), c: [f64; 2], h: [f64; 2], yaw: f64) -> bool {
    let (s, co) = yaw.sin_cos();
    let u = [co, s];
    let v = [-s, co];
    let corners = [
        [c[0] + u[0] * h[0] + v[0] * h[1], c[1] + u[1] * h[0] + v[1] * h[1]],
        [c[0] + u[0] * h[0] - v[0] * h[1], c[1] + u[1] * h[0] - v[1] * h[1]],
        [c[0] - u[0] * h[0] + v[0] * h[1], c[1] - u[1] * h[0] + v[1] * h[1]],
        [c[0] - u[0] * h[0] - v[0] * h[1], c[1] - u[1] * h[0] - v[1] * h[1]],
    ];
    for k in 0..2 {
        let mn = corners.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let mx = corners.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        if mx <= sq.0[k] || mn >= sq.1[k] {
            return false;
        }
    }
    let sqc = [[sq.0[0], sq.0[1]], [sq.1[0], sq.0[1]], [sq.0[0], sq.1[1]], [sq.1[0], sq.1[1]]];
    for (axis, hh) in [(u, h[0]), (v, h[1])] {
        let cc = c[0] * axis[0] + c[1] * axis[1];
        let mn = sqc.iter().map(|p| p[0] * axis[0] + p[1] * axis[1]).fold(f64::INFINITY, f64::min);
        let mx = sqc.iter().map(|p| p[0] * axis[0] + p[1] * axis[1]).fold(f64::NEG_INFINITY, f64::max);
        if mx <= cc - hh || mn >= cc + hh {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenes;

    #[test]
    fn the_corridor_slice() {
        let s = scenes::builtin("glass_corridor").unwrap();
        let (res, origin) = (0.05, [-2.5, -2.0]);
        let (w, h) = (620, 160);
        let m = rasterize(&s, 0.9, res, origin, w, h).unwrap();
        let at = |x: f64, y: f64| m[((y - origin[1]) / res) as usize * w + ((x - origin[0]) / res) as usize];
        // the glass line y = 1.5 between pillars (the 6 mm sheet straddles the cell rows at y = 1.5)
        assert_eq!(at(3.0, 1.49), GLASS);
        assert_eq!(at(3.0, 1.51), GLASS);
        assert_eq!(at(3.0, 1.2), FREE);
        // the opaque wall on the right (y = −1.5, 0.1 m thick)
        assert_eq!(at(0.0, -1.52), OPAQUE);
        // the metal pillar of radius 5 cm at (4, 1.5) alone, then the pane starting at x = 4.05
        // inside its 4 cm metal frame bar: mixed
        assert_eq!(at(4.0, 1.49), OPAQUE);
        assert_eq!(at(4.07, 1.49), MIXED);
        assert_eq!(at(0.0, 0.0), FREE);
        assert!(rasterize(&s, 0.9, 0.0, origin, w, h).is_err());
        // a band is the union of its slices (the corridor's objects are upright: at any height
        // between two slices an object meets one of them or lies inside the band of both)
        let band = rasterize_band(&s, [0.2, 1.6], res, origin, w, h).unwrap();
        let mut union = vec![FREE; w * h];
        for k in 0..=140 {
            let z = 0.2 + 0.01 * k as f64;
            for (u, v) in union.iter_mut().zip(rasterize(&s, z, res, origin, w, h).unwrap()) {
                *u |= v;
            }
        }
        assert_eq!(band, union);
        assert!(band.iter().zip(&m).all(|(b, s)| b | s == *b)); // it holds the slice at 0.9 m
        assert!(rasterize_band(&s, [1.0, 0.5], res, origin, w, h).is_err());
    }

    #[test]
    fn a_yawed_box_against_cell_centres() {
        let mut s = Scene::new("t");
        s.add(crate::sim::scene::ObjectSpec::Box {
            center: [
                crate::sim::scene::Finite(1.0),
                crate::sim::scene::Finite(1.0),
                crate::sim::scene::Finite(0.5),
            ],
            size: [
                crate::sim::scene::Positive(1.0),
                crate::sim::scene::Positive(0.4),
                crate::sim::scene::Positive(1.0),
            ],
            yaw_deg: crate::sim::scene::Finite(30.0),
            material: MaterialKind::Opaque,
            reflectivity: crate::sim::scene::Fraction(0.5),
        })
        .unwrap();
        let m = rasterize(&s, 0.5, 0.01, [0.0, 0.0], 200, 200).unwrap();
        // area of the occupied cells ≈ the box's 0.4 m² plus a band of half the perimeter·cell
        let area = m.iter().filter(|&&v| v == OPAQUE).count() as f64 * 1e-4;
        assert!(area > 0.4 && area < 0.4 + 2.8 * 0.01 * 1.3, "{area}");
    }
}
