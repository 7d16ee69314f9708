//! Exact expected-range ray casting on an occupancy grid, for many beams from many poses.
//!
//! The range of a beam is the distance from its origin to the point where it enters the first
//! occupied cell (0 when it starts in one), or `max_range` when it meets none before that distance
//! or leaves the grid. It is the same number a cell-by-cell Amanatides–Woo traversal gives; the
//! traversal here skips free space in exact steps: every cell holds its Chebyshev clearance `k`
//! (the square of half-width `k − 1` cells around it holds no occupied cell), so a beam that is in
//! that cell crosses only free cells until it leaves the square, and the next cell it enters is
//! found from the crossing with the square's side. With `k = 1` this is one Amanatides–Woo step.
//! No approximation is involved: the result is the float64 entry distance of the first occupied
//! cell, as a brute-force segment test over every occupied cell gives it.

use rayon::prelude::*;

use crate::error::{Error, Result};

/// A grid prepared for ray casting: its geometry and the clearance of every cell.
#[derive(Debug)]
pub struct RayCaster {
    /// Columns (x) and rows (y); row 0 is the lowest y.
    pub width: usize,
    pub height: usize,
    /// Cell size, m.
    pub resolution: f64,
    /// World pose of the lower-left corner of cell (0, 0): x, y (m) and yaw (rad).
    pub origin: [f64; 3],
    clearance: Vec<u16>,
    /// The (sin, cos) of the last call's beam angles, keyed by their bit patterns: a scanner casts
    /// the same angles again and again.
    dirs: std::sync::Mutex<Option<CachedDirections>>,
}

impl Clone for RayCaster {
    fn clone(&self) -> Self {
        RayCaster {
            width: self.width,
            height: self.height,
            resolution: self.resolution,
            origin: self.origin,
            clearance: self.clearance.clone(),
            dirs: std::sync::Mutex::new(None),
        }
    }
}

impl RayCaster {
    /// Prepare `occupied` (row-major, row 0 = lowest y, `width × height`) for casting.
    pub fn new(
        occupied: &[bool],
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 3],
    ) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::input("resolution", "a finite value > 0 m", resolution));
        }
        if !origin.iter().all(|v| v.is_finite()) {
            return Err(Error::input("origin", "finite x, y, yaw", format!("{origin:?}")));
        }
        let n = width
            .checked_mul(height)
            .filter(|&n| n > 0 && n <= 1 << 30)
            .ok_or_else(|| Error::input("width×height", "1 … 2^30 cells", format!("{width}×{height}")))?;
        if occupied.len() != n {
            return Err(Error::input("occupied", format!("{n} cells ({width}×{height})"), occupied.len()));
        }
        Ok(RayCaster {
            width,
            height,
            resolution,
            origin,
            clearance: chebyshev_clearance(occupied, width, height),
            dirs: std::sync::Mutex::new(None),
        })
    }

    /// Chebyshev clearance of cell (row, column) in cells: 0 for an occupied cell, k when the nearest
    /// occupied cell is k rows or columns away (capped at 65535).
    pub fn clearance(&self, row: usize, col: usize) -> u16 {
        self.clearance[row * self.width + col]
    }

    /// World (x, y) → grid coordinates in cells (column, row as reals).
    #[inline]
    fn to_grid(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.origin[2].sin_cos();
        let (dx, dy) = (x - self.origin[0], y - self.origin[1]);
        ((c * dx + s * dy) / self.resolution, (-s * dx + c * dy) / self.resolution)
    }

    /// Range of one beam from world (x, y) along world heading `theta` (rad), m.
    pub fn cast(&self, x: f64, y: f64, theta: f64, max_range: f64) -> f64 {
        let (gx, gy) = self.to_grid(x, y);
        let a = theta - self.origin[2];
        let (s, c) = a.sin_cos();
        let t = self.cast_grid(gx, gy, c, s, max_range / self.resolution);
        (t * self.resolution).min(max_range)
    }

    /// The traversal in grid units: origin (gx, gy) in cells, unit direction (dx, dy), `max_t` in
    /// cells. Returns the entry parameter of the first occupied cell, or `max_t`.
    fn cast_grid(&self, gx: f64, gy: f64, dx: f64, dy: f64, max_t: f64) -> f64 {
        match self.start(gx, gy, dx, dy, max_t) {
            Err(t) => t,
            Ok(mut r) => loop {
                if let Some(t) = self.step(&mut r) {
                    return t;
                }
            },
        }
    }

    /// A ray's state at its first cell inside the grid, or its result when it never gets there.
    #[inline]
    fn start(&self, gx: f64, gy: f64, dx: f64, dy: f64, max_t: f64) -> std::result::Result<Ray, f64> {
        if !(gx.is_finite() && gy.is_finite() && max_t > 0.0) {
            return Err(if max_t > 0.0 { max_t } else { 0.0 });
        }
        let (w, h) = (self.width as f64, self.height as f64);
        // enter the grid's box if the origin lies outside it (slab test)
        let mut t = 0.0f64;
        if !(gx >= 0.0 && gy >= 0.0 && gx < w && gy < h) {
            let (mut t0, mut t1) = (0.0f64, max_t);
            for (o, d, hi) in [(gx, dx, w), (gy, dy, h)] {
                if d == 0.0 {
                    if !(o >= 0.0 && o < hi) {
                        return Err(max_t);
                    }
                } else {
                    let (a, b) = ((0.0 - o) / d, (hi - o) / d);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
            }
            if t0 >= t1 {
                return Err(max_t);
            }
            t = t0;
        }
        // a zero component becomes a tiny one of either sign: its crossings then lie beyond any
        // range, and the steps need no branch per axis
        let dx = if dx == 0.0 { 1e-300 } else { dx };
        let dy = if dy == 0.0 { 1e-300 } else { dy };
        let sx: i64 = if dx > 0.0 { 1 } else { -1 };
        let sy: i64 = if dy > 0.0 { 1 } else { -1 };
        let (wi, hi) = (self.width as i64, self.height as i64);
        let clamp_cell = |v: f64, lim: i64| ifloor(v).clamp(0, lim - 1);
        let (cx, cy) = if t == 0.0 {
            (ifloor(gx), ifloor(gy))
        } else {
            // on the box's side: the cell the ray enters
            let (px, py) = (gx + t * dx, gy + t * dy);
            let cx = if px.abs() < 1e-9 * w.max(1.0) && dx > 0.0 {
                0
            } else if (px - w).abs() < 1e-9 * w.max(1.0) && dx < 0.0 {
                wi - 1
            } else {
                clamp_cell(px, wi)
            };
            let cy = if py.abs() < 1e-9 * h.max(1.0) && dy > 0.0 {
                0
            } else if (py - h).abs() < 1e-9 * h.max(1.0) && dy < 0.0 {
                hi - 1
            } else {
                clamp_cell(py, hi)
            };
            (cx, cy)
        };
        Ok(Ray {
            gx,
            gy,
            dx,
            dy,
            idx: 1.0 / dx,
            idy: 1.0 / dy,
            sx,
            sy,
            // the side of the free square a ray leaves through: cx + k (moving +x) or cx − k + 1
            hx: (1 - sx) / 2,
            hy: (1 - sy) / 2,
            cx,
            cy,
            t,
            max_t,
        })
    }

    /// One step: the result when the ray is in an occupied cell (its entry parameter), past
    /// `max_t` or out of the grid (`max_t`); else it leaves its cell's free square through the side
    /// it crosses first and enters the next cell.
    #[inline(always)]
    fn step(&self, r: &mut Ray) -> Option<f64> {
        let (cx, cy) = (r.cx, r.cy);
        if r.t >= r.max_t || (cx as u64) >= self.width as u64 || (cy as u64) >= self.height as u64 {
            return Some(r.max_t);
        }
        let k = self.clearance[cy as usize * self.width + cx as usize] as i64;
        if k == 0 {
            return Some(r.t);
        }
        // the free square: columns cx−k+1 … cx+k−1, rows cy−k+1 … cy+k−1; both exits are
        // computed and one selected
        let tx = ((cx + r.sx * k + r.hx) as f64 - r.gx) * r.idx;
        let ty = ((cy + r.sy * k + r.hy) as f64 - r.gy) * r.idy;
        let xstep = tx <= ty;
        let tn = if xstep { tx } else { ty };
        let t = if tn > r.t { tn } else { r.t };
        let ny = ifloor(r.gy + t * r.dy).clamp(cy - k + 1, cy + k - 1);
        let nx = ifloor(r.gx + t * r.dx).clamp(cx - k + 1, cx + k - 1);
        r.cx = if xstep { cx + r.sx * k } else { nx };
        r.cy = if xstep { ny } else { cy + r.sy * k };
        r.t = t;
        None
    }

    /// The ranges (cells) of many beams from one grid point, [`LANES`] beams in flight at a time:
    /// a step's chain of dependent operations (load, convert, multiply, floor, index) is long, and
    /// independent beams side by side keep the CPU busy while each waits.
    fn cast_interleaved(&self, gx: f64, gy: f64, dirs: &[(f64, f64)], max_t: f64, out: &mut [f64]) {
        const LANES: usize = 8;
        let n = dirs.len();
        let idle = Ray {
            gx,
            gy,
            dx: 1.0,
            dy: 1.0,
            idx: 1.0,
            idy: 1.0,
            sx: 1,
            sy: 1,
            hx: 0,
            hy: 0,
            cx: 0,
            cy: 0,
            t: 0.0,
            max_t,
        };
        let mut rays = [idle; LANES];
        let mut beam = [usize::MAX; LANES];
        let mut next = 0usize;
        // the next beam that needs steps, its result written at once when it needs none
        let fetch = |next: &mut usize, out: &mut [f64]| -> Option<(usize, Ray)> {
            while *next < n {
                let k = *next;
                *next += 1;
                let (dx, dy) = dirs[k];
                match self.start(gx, gy, dx, dy, max_t) {
                    Err(t) => out[k] = t,
                    Ok(r) => return Some((k, r)),
                }
            }
            None
        };
        let mut live = 0usize;
        for l in 0..LANES {
            if let Some((k, r)) = fetch(&mut next, out) {
                rays[l] = r;
                beam[l] = k;
                live += 1;
            }
        }
        while live > 0 {
            for l in 0..LANES {
                if beam[l] == usize::MAX {
                    continue;
                }
                if let Some(t) = self.step(&mut rays[l]) {
                    out[beam[l]] = t;
                    match fetch(&mut next, out) {
                        Some((k, r)) => {
                            rays[l] = r;
                            beam[l] = k;
                        }
                        None => {
                            beam[l] = usize::MAX;
                            live -= 1;
                        }
                    }
                }
            }
        }
    }

    /// Ranges of `angles` (rad, relative to each pose's yaw) from every pose (world x, y, yaw),
    /// row-major (P, B), float32, m; `max_range` where nothing is hit. Poses run in parallel (and
    /// the beams of a single pose in parallel chunks).
    pub fn cast_many(&self, poses: &[[f64; 3]], angles: &[f64], max_range: f64) -> Result<Vec<f32>> {
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(Error::input("max_range", "a finite value > 0 m", max_range));
        }
        if let Some(p) = poses.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(Error::input("poses", "finite x, y, yaw", format!("{p:?}")));
        }
        if let Some(a) = angles.iter().find(|a| !a.is_finite()) {
            return Err(Error::input("angles", "finite values (rad)", a));
        }
        let b = angles.len();
        let mut out = vec![0f32; poses.len() * b];
        if b == 0 {
            return Ok(out);
        }
        let max_t = max_range / self.resolution;
        // the beams' directions once (rotated by each pose's yaw below: no sin/cos per beam)
        let dirs = self.directions(angles);
        let cast_row = |p: &[f64; 3], dst: &mut [f32], a0: usize| {
            let (gx, gy) = self.to_grid(p[0], p[1]);
            let (ps, pc) = (p[2] - self.origin[2]).sin_cos();
            let d: Vec<(f64, f64)> =
                dirs[a0..a0 + dst.len()].iter().map(|&(s, c)| (pc * c - ps * s, ps * c + pc * s)).collect();
            let mut t = vec![0f64; dst.len()];
            self.cast_interleaved(gx, gy, &d, max_t, &mut t);
            for (o, t) in dst.iter_mut().zip(t) {
                *o = ((t * self.resolution).min(max_range)) as f32;
            }
        };
        if rayon::current_num_threads() == 1 || poses.len() * b < 2048 {
            for (p, row) in poses.iter().zip(out.chunks_mut(b)) {
                cast_row(p, row, 0);
            }
        } else if poses.len() >= rayon::current_num_threads() * 2 {
            out.par_chunks_mut(b).zip(poses.par_iter()).for_each(|(dst, p)| cast_row(p, dst, 0));
        } else {
            // one pose's beams in as many chunks as there are threads
            let chunk = b.div_ceil(rayon::current_num_threads()).max(256);
            for (p, row) in poses.iter().zip(out.chunks_mut(b)) {
                row.par_chunks_mut(chunk).enumerate().for_each(|(ci, dst)| cast_row(p, dst, ci * chunk));
            }
        }
        Ok(out)
    }

    /// (sin, cos) of each angle, from the cache when the angles are those of the last call.
    fn directions(&self, angles: &[f64]) -> std::sync::Arc<Vec<(f64, f64)>> {
        let mut guard = match self.dirs.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        if let Some((bits, d)) = guard.as_ref() {
            if bits.len() == angles.len() && bits.iter().zip(angles).all(|(b, a)| *b == a.to_bits()) {
                return d.clone();
            }
        }
        let d = std::sync::Arc::new(angles.iter().map(|a| a.sin_cos()).collect::<Vec<_>>());
        *guard = Some((angles.iter().map(|a| a.to_bits()).collect(), d.clone()));
        d
    }

    /// The first occupied cell (row, column) the beam enters, and the range to it (m); None when
    /// it meets none within `max_range`.
    pub fn cast_cell(&self, x: f64, y: f64, theta: f64, max_range: f64) -> Option<(usize, usize, f64)> {
        let (gx, gy) = self.to_grid(x, y);
        let (s, c) = (theta - self.origin[2]).sin_cos();
        let max_t = max_range / self.resolution;
        let t = self.cast_grid(gx, gy, c, s, max_t);
        if t >= max_t {
            return None;
        }
        // the cell entered at t: step a hair inside it along the ray
        let eps = 1e-9;
        let (px, py) = (gx + (t + eps) * c, gy + (t + eps) * s);
        let (j, i) = (px.floor(), py.floor());
        let (j, i) =
            (j.clamp(0.0, (self.width - 1) as f64) as usize, i.clamp(0.0, (self.height - 1) as f64) as usize);
        if self.clearance[i * self.width + j] == 0 {
            return Some((i, j, t * self.resolution));
        }
        // a ray through a cell corner: the occupied neighbour among the cells touching the point
        let (px, py) = (gx + t * c, gy + t * s);
        for (di, dj) in [(0i64, 0i64), (-1, 0), (0, -1), (-1, -1), (1, 0), (0, 1), (1, 1), (-1, 1), (1, -1)] {
            let (ii, jj) = (py.floor() as i64 + di, px.floor() as i64 + dj);
            if ii >= 0 && jj >= 0 && (ii as usize) < self.height && (jj as usize) < self.width {
                let (ii, jj) = (ii as usize, jj as usize);
                if self.clearance[ii * self.width + jj] == 0 {
                    return Some((ii, jj, t * self.resolution));
                }
            }
        }
        None
    }
}

/// Beam angles (as bit patterns) and their (sin, cos).
type CachedDirections = (Vec<u64>, std::sync::Arc<Vec<(f64, f64)>>);

/// A ray in flight (grid units).
#[derive(Debug, Clone, Copy)]
struct Ray {
    gx: f64,
    gy: f64,
    dx: f64,
    dy: f64,
    idx: f64,
    idy: f64,
    sx: i64,
    sy: i64,
    hx: i64,
    hy: i64,
    cx: i64,
    cy: i64,
    t: f64,
    max_t: f64,
}

/// ⌊v⌋ as an integer without a libm call (x86-64's baseline has no rounding instruction): the
/// truncation, one less for negative non-integers. Values beyond ±2^62 saturate.
#[inline(always)]
fn ifloor(v: f64) -> i64 {
    let i = v as i64;
    i - ((i as f64) > v) as i64
}

/// Chebyshev distance (in cells) of every cell to the nearest occupied cell: two passes of the
/// 8-neighbour chamfer with unit weights, which is exact for the chessboard metric. Cells beyond
/// the grid count as free.
fn chebyshev_clearance(occ: &[bool], w: usize, h: usize) -> Vec<u16> {
    const INF: u32 = u16::MAX as u32;
    let mut d: Vec<u32> = occ.iter().map(|&o| if o { 0 } else { INF }).collect();
    for i in 0..h {
        for j in 0..w {
            let mut v = d[i * w + j];
            if v == 0 {
                continue;
            }
            if j > 0 {
                v = v.min(d[i * w + j - 1] + 1);
            }
            if i > 0 {
                let up = (i - 1) * w;
                v = v.min(d[up + j] + 1);
                if j > 0 {
                    v = v.min(d[up + j - 1] + 1);
                }
                if j + 1 < w {
                    v = v.min(d[up + j + 1] + 1);
                }
            }
            d[i * w + j] = v.min(INF);
        }
    }
    for i in (0..h).rev() {
        for j in (0..w).rev() {
            let mut v = d[i * w + j];
            if v == 0 {
                continue;
            }
            if j + 1 < w {
                v = v.min(d[i * w + j + 1] + 1);
            }
            if i + 1 < h {
                let dn = (i + 1) * w;
                v = v.min(d[dn + j] + 1);
                if j > 0 {
                    v = v.min(d[dn + j - 1] + 1);
                }
                if j + 1 < w {
                    v = v.min(d[dn + j + 1] + 1);
                }
            }
            d[i * w + j] = v.min(INF);
        }
    }
    d.into_iter().map(|v| v as u16).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the smallest entry parameter over every occupied cell's box (slab test).
    #[allow(clippy::too_many_arguments)]
    fn brute(occ: &[bool], w: usize, h: usize, gx: f64, gy: f64, dx: f64, dy: f64, max_t: f64) -> f64 {
        let mut best = max_t;
        for i in 0..h {
            for j in 0..w {
                if !occ[i * w + j] {
                    continue;
                }
                let (mut t0, mut t1) = (0.0f64, max_t);
                let mut ok = true;
                for (o, d, lo) in [(gx, dx, j as f64), (gy, dy, i as f64)] {
                    if d == 0.0 {
                        if !(o >= lo && o < lo + 1.0) {
                            ok = false;
                        }
                    } else {
                        let (a, b) = ((lo - o) / d, (lo + 1.0 - o) / d);
                        t0 = t0.max(a.min(b));
                        t1 = t1.min(a.max(b));
                    }
                }
                if ok && t0 < t1 {
                    best = best.min(t0);
                }
            }
        }
        best
    }

    #[test]
    fn clearance_is_the_chessboard_distance() {
        let (w, h) = (9, 7);
        let mut occ = vec![false; w * h];
        occ[3 * w + 4] = true;
        occ[0] = true;
        let rc = RayCaster::new(&occ, w, h, 1.0, [0.0; 3]).unwrap();
        for i in 0..h {
            for j in 0..w {
                let a = (i as i64 - 3).abs().max((j as i64 - 4).abs());
                let b = (i as i64).max(j as i64);
                assert_eq!(rc.clearance(i, j) as i64, a.min(b));
            }
        }
    }

    #[test]
    fn casts_match_brute_force_on_random_grids() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..20 {
            let (w, h) = (40 + trial, 30 + 2 * trial);
            let dens = 0.01 + 0.01 * trial as f64;
            let occ: Vec<bool> = (0..w * h).map(|_| rnd() < dens).collect();
            let rc = RayCaster::new(&occ, w, h, 0.05, [0.0; 3]).unwrap();
            for _ in 0..200 {
                let (gx, gy) = (rnd() * (w as f64 + 10.0) - 5.0, rnd() * (h as f64 + 10.0) - 5.0);
                let a = rnd() * std::f64::consts::TAU;
                let (dx, dy) = (a.cos(), a.sin());
                let got = rc.cast_grid(gx, gy, dx, dy, 80.0);
                let want = brute(&occ, w, h, gx, gy, dx, dy, 80.0);
                assert!((got - want).abs() < 1e-9, "trial {trial}: {got} vs {want} from ({gx}, {gy}) at {a}");
            }
            // many beams from many poses (the interleaved path), in metres
            let poses: Vec<[f64; 3]> =
                (0..5).map(|_| [rnd() * w as f64 * 0.05, rnd() * h as f64 * 0.05, rnd() * 6.0]).collect();
            let angles: Vec<f64> = (0..700).map(|k| -2.0 + k as f64 * 0.0057).collect();
            let got = rc.cast_many(&poses, &angles, 4.0).unwrap();
            for (pi, p) in poses.iter().enumerate() {
                for (ai, a) in angles.iter().enumerate() {
                    let th = p[2] + a;
                    let want = brute(&occ, w, h, p[0] / 0.05, p[1] / 0.05, th.cos(), th.sin(), 80.0) * 0.05;
                    let g = got[pi * angles.len() + ai] as f64;
                    assert!((g - want.min(4.0)).abs() < 1e-5, "{g} vs {want}");
                }
            }
        }
    }

    #[test]
    fn axis_rays_and_bad_input() {
        let (w, h) = (10, 10);
        let mut occ = vec![false; w * h];
        occ[5 * w + 8] = true;
        let rc = RayCaster::new(&occ, w, h, 0.1, [0.0, 0.0, 0.0]).unwrap();
        // from the centre of cell (5, 2) along +x: enters column 8 at x = 0.8 m
        let r = rc.cast(0.25, 0.55, 0.0, 5.0);
        assert!((r - 0.55).abs() < 1e-12, "{r}");
        assert_eq!(rc.cast(0.25, 0.55, std::f64::consts::PI, 5.0), 5.0);
        assert_eq!(rc.cast(0.85, 0.55, 1.0, 5.0), 0.0);
        assert!(RayCaster::new(&occ, w, h - 1, 0.1, [0.0; 3]).is_err());
        assert!(rc.cast_many(&[[0.0, 0.0, f64::NAN]], &[0.0], 1.0).is_err());
        assert!(rc.cast_many(&[[0.0, 0.0, 0.0]], &[0.0], -1.0).is_err());
        // a rotated origin: the same grid turned by 90° about the world origin
        let rot = RayCaster::new(&occ, w, h, 0.1, [0.0, 0.0, std::f64::consts::FRAC_PI_2]).unwrap();
        let r = rot.cast(-0.55, 0.25, std::f64::consts::FRAC_PI_2, 5.0);
        assert!((r - 0.55).abs() < 1e-9, "{r}");
        assert_eq!(rc.cast_cell(0.25, 0.55, 0.0, 5.0).map(|c| (c.0, c.1)), Some((5, 8)));
    }
}
