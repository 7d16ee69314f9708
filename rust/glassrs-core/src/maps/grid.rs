//! Occupancy grids and grid ray casting.
//!
//! A 2-D log-odds occupancy grid in the world's x–y plane. Cell (row `i`, column `j`) covers
//! x ∈ [origin_x + j·res, origin_x + (j+1)·res), y ∈ [origin_y + i·res, …): row 0 is the bottom
//! (lowest y), as in a ROS OccupancyGrid. Each integrated point that lies in the z band is a ray
//! from the sensor's position to the point: every cell the ray crosses before the end cell gets
//! `l_free` (< 0), the end cell `l_occ` (> 0); log-odds are clamped to [l_min, l_max].
//! Ray casting is the exact grid traversal of Amanatides & Woo (a DDA that visits every cell the
//! segment crosses). Saved maps follow the ROS map_server format: a trinary binary PGM (254 free,
//! 0 occupied, 205 unknown, first image row = top of the map) and a YAML file.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::frame::Pose;

/// A log-odds occupancy grid.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Cell size, m.
    pub resolution: f64,
    /// World x of the lower-left corner of cell (0, 0), m.
    pub origin_x: f64,
    /// World y of the lower-left corner of cell (0, 0), m.
    pub origin_y: f64,
    /// Columns (x).
    pub width: usize,
    /// Rows (y).
    pub height: usize,
    /// Log-odds per cell, row-major, row 0 = lowest y.
    pub log_odds: Vec<f32>,
    /// Increment of the end cell of a ray.
    pub l_occ: f32,
    /// Increment of every cell a ray crosses before its end (negative).
    pub l_free: f32,
    /// Clamp bounds.
    pub l_min: f32,
    pub l_max: f32,
}

impl OccupancyGrid {
    /// An all-unknown grid (log-odds 0). Default increments: l_occ = 0.85, l_free = −0.4 (probability
    /// 0.7 and 0.4), clamp ±5.
    pub fn new(resolution: f64, origin_x: f64, origin_y: f64, width: usize, height: usize) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::input("resolution", "a finite value > 0 m", resolution));
        }
        if !(origin_x.is_finite() && origin_y.is_finite()) {
            return Err(Error::input("origin", "finite coordinates", format!("({origin_x}, {origin_y})")));
        }
        let n = width
            .checked_mul(height)
            .filter(|&n| n > 0 && n <= 1 << 30)
            .ok_or_else(|| Error::input("width×height", "1 … 2^30 cells", format!("{width}×{height}")))?;
        Ok(OccupancyGrid {
            resolution,
            origin_x,
            origin_y,
            width,
            height,
            log_odds: vec![0.0; n],
            l_occ: 0.85,
            l_free: -0.4,
            l_min: -5.0,
            l_max: 5.0,
        })
    }

    /// Cell (row, column) of a world point, if inside.
    pub fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let j = ((x - self.origin_x) / self.resolution).floor();
        let i = ((y - self.origin_y) / self.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.height && (j as usize) < self.width)
            .then_some((i as usize, j as usize))
    }

    /// Cells crossed by the segment (x0, y0) → (x1, y1) in order, the end cell last (only cells
    /// inside the grid are reported).
    pub fn traverse(&self, x0: f64, y0: f64, x1: f64, y1: f64, visit: impl FnMut(usize, usize, bool)) {
        traverse_cells(self.geometry(), x0, y0, x1, y1, visit)
    }

    fn geometry(&self) -> Geometry {
        Geometry {
            res: self.resolution,
            ox: self.origin_x,
            oy: self.origin_y,
            w: self.width as i64,
            h: self.height as i64,
        }
    }

    /// One ray: every cell before the end cell gets `l_free`, the end cell `l_occ` when `mark`.
    fn ray(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, mark: bool) {
        let g = self.geometry();
        let (lf, lo, lmin, lmax, w) = (self.l_free, self.l_occ, self.l_min, self.l_max, self.width);
        let lo_end = if mark { lo } else { lf };
        if self.ray_inside(x0, y0, x1, y1, lo_end) {
            return;
        }
        let cells = &mut self.log_odds;
        traverse_cells(g, x0, y0, x1, y1, |i, j, end| {
            let v = &mut cells[i * w + j];
            *v = (*v + if end { lo_end } else { lf }).clamp(lmin, lmax);
        });
    }

    /// [`OccupancyGrid::ray`] when both ends lie in the grid (so does every cell between: the
    /// grid is convex): the walk of [`traverse_cells`], step for step, on the cells' linear index
    /// and without bounds to test. Returns false, changing nothing, when an end lies outside.
    fn ray_inside(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, l_end: f32) -> bool {
        let g = self.geometry();
        let (gx0, gy0) = ((x0 - g.ox) / g.res, (y0 - g.oy) / g.res);
        let (gx1, gy1) = ((x1 - g.ox) / g.res, (y1 - g.oy) / g.res);
        let inside = |x: f64, y: f64| x >= 0.0 && y >= 0.0 && x < g.w as f64 && y < g.h as f64;
        if !(inside(gx0, gy0) && inside(gx1, gy1)) {
            return false;
        }
        let (mut cx, mut cy) = (gx0.floor() as i64, gy0.floor() as i64);
        let (ex, ey) = (gx1.floor() as i64, gy1.floor() as i64);
        if !(cx < g.w && cy < g.h && ex < g.w && ey < g.h) {
            return false; // (a coordinate a hair below the edge that floor() rounds onto it)
        }
        let Dda { sx, sy, tdx, tdy, mut tmx, mut tmy } = Dda::new(gx0, gy0, gx1, gy1);
        let steps = (ex - cx).unsigned_abs() + (ey - cy).unsigned_abs();
        let (lf, lmin, lmax) = (self.l_free, self.l_min, self.l_max);
        let row = sy * g.w;
        let mut k = cy * g.w + cx;
        let cells = &mut self.log_odds;
        for _ in 0..steps {
            let v = &mut cells[k as usize];
            *v = (*v + lf).clamp(lmin, lmax);
            // the same choice of step as traverse_cells'
            let up = cy != ey && (cx == ex || tmy <= tmx);
            if up {
                tmy += tdy;
                cy += sy;
                k += row;
            } else {
                tmx += tdx;
                cx += sx;
                k += sx;
            }
        }
        let v = &mut cells[k as usize];
        *v = (*v + l_end).clamp(lmin, lmax);
        true
    }

    /// Integrate one 2-D scan (ROS LaserScan layout: beam k at `angle_min + k·angle_increment`
    /// relative to the pose's yaw) seen from `pose` = (x, y, yaw) in the map frame. A NaN range or
    /// one below `range_min` is no information (nothing changes); a range ≥ `max_range` (or
    /// infinite) clears the cells up to `max_range` and marks none; any other range clears the
    /// cells before its end and marks the end cell. Returns the number of rays cast.
    pub fn integrate_scan(
        &mut self,
        ranges: &[f32],
        angle_min: f64,
        angle_increment: f64,
        pose: [f64; 3],
        range_min: f64,
        max_range: f64,
    ) -> Result<usize> {
        if !(angle_min.is_finite() && angle_increment.is_finite()) {
            return Err(Error::input(
                "angle_min, angle_increment",
                "finite (rad)",
                format!("{angle_min}, {angle_increment}"),
            ));
        }
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(Error::input("pose", "finite x, y, yaw", format!("{pose:?}")));
        }
        if max_range.is_nan() || max_range <= 0.0 || range_min.is_nan() {
            return Err(Error::input("max_range", "> 0 m (and range_min a number)", max_range));
        }
        let mut rays = 0;
        for (k, &r) in ranges.iter().enumerate() {
            let r = r as f64;
            if r.is_nan() || r < range_min {
                continue;
            }
            let (mark, d) = if r >= max_range { (false, max_range) } else { (true, r) };
            if !d.is_finite() {
                continue;
            }
            let a = pose[2] + angle_min + k as f64 * angle_increment;
            let (s, c) = a.sin_cos();
            self.ray(pose[0], pose[1], pose[0] + d * c, pose[1] + d * s, mark);
            rays += 1;
        }
        Ok(rays)
    }

    /// Integrate a 16-line frame reduced to a planar scan: per column (points `ring·columns +
    /// column` of the `x`, `y`, `z` slices, sensor frame), of the points whose world z lies in
    /// [z_min, z_max] and whose range is ≤ `max_range`, the one nearest to the sensor in the world's
    /// x–y plane casts the column's one ray (the other rings' rays along that column would cross
    /// the same cells and end in its shadow). Columns without such a point change nothing.
    /// Returns the number of rays cast.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_planar(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        columns: usize,
        pose: &Pose,
        z_min: f64,
        z_max: f64,
        max_range: f64,
    ) -> Result<usize> {
        if x.len() != y.len() || x.len() != z.len() || columns == 0 || !x.len().is_multiple_of(columns) {
            return Err(Error::input(
                "x, y, z",
                format!("slices of one length, a multiple of columns = {columns}"),
                format!("{}, {}, {}", x.len(), y.len(), z.len()),
            ));
        }
        if z_min.is_nan() || z_max.is_nan() || z_min > z_max {
            return Err(Error::input("z band", "z_min ≤ z_max", format!("[{z_min}, {z_max}]")));
        }
        let rings = x.len() / columns;
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        let o = pose.translation.vector;
        let max2 = max_range * max_range;
        let mut rays = 0;
        for c in 0..columns {
            let mut best = (f64::INFINITY, 0.0, 0.0);
            for ring in 0..rings {
                let k = ring * columns + c;
                let (px, py, pz) = (x[k] as f64, y[k] as f64, z[k] as f64);
                if !(px.is_finite() && py.is_finite() && pz.is_finite()) || px * px + py * py + pz * pz > max2
                {
                    continue;
                }
                let wz = m[(2, 0)] * px + m[(2, 1)] * py + m[(2, 2)] * pz + o.z;
                if wz < z_min || wz > z_max {
                    continue;
                }
                let wx = m[(0, 0)] * px + m[(0, 1)] * py + m[(0, 2)] * pz;
                let wy = m[(1, 0)] * px + m[(1, 1)] * py + m[(1, 2)] * pz;
                let d2 = wx * wx + wy * wy;
                if d2 < best.0 {
                    best = (d2, wx, wy);
                }
            }
            if best.0.is_finite() {
                self.ray(o.x, o.y, o.x + best.1, o.y + best.2, true);
                rays += 1;
            }
        }
        Ok(rays)
    }

    /// OccupancyGrid values (row 0 = lowest y): −1 where no ray has touched the cell (log-odds
    /// exactly 0), else round(100·p).
    pub fn occupancy_values(&self) -> Vec<i8> {
        self.log_odds
            .iter()
            .map(|&l| if l == 0.0 { -1 } else { (100.0 * (1.0 - 1.0 / (1.0 + l.exp()))).round() as i8 })
            .collect()
    }

    /// Integrate points given in the sensor frame (`x`, `y`, `z` slices; non-finite = skipped)
    /// seen from `pose` (sensor → world): each point whose world z lies in [z_min, z_max] clears
    /// the cells along its ray and marks its end cell. Returns the number of rays cast.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate(
        &mut self,
        x: &[f32],
        y: &[f32],
        z: &[f32],
        pose: &Pose,
        z_min: f64,
        z_max: f64,
        max_range: f64,
    ) -> Result<usize> {
        if x.len() != y.len() || x.len() != z.len() {
            return Err(Error::input(
                "x, y, z",
                "slices of one length",
                format!("{}, {}, {}", x.len(), y.len(), z.len()),
            ));
        }
        if z_min.is_nan() || z_max.is_nan() || z_min > z_max {
            return Err(Error::input("z band", "z_min ≤ z_max", format!("[{z_min}, {z_max}]")));
        }
        let o = pose.translation.vector;
        let mut rays = 0;
        for k in 0..x.len() {
            let p = nalgebra::Point3::new(x[k] as f64, y[k] as f64, z[k] as f64);
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                continue;
            }
            if (p.coords).norm() > max_range {
                continue;
            }
            let q = pose * p;
            if q.z < z_min || q.z > z_max {
                continue;
            }
            rays += 1;
            self.ray(o.x, o.y, q.x, q.y, true);
        }
        Ok(rays)
    }

    /// Occupancy probability per cell (1 − 1/(1 + e^l)), row 0 = lowest y.
    pub fn probability(&self) -> Vec<f32> {
        self.log_odds.iter().map(|&l| 1.0 - 1.0 / (1.0 + l.exp())).collect()
    }

    /// Trinary map_server image, first row = top of the map: 0 occupied (p > occupied_thresh),
    /// 254 free (p < free_thresh), 205 unknown.
    pub fn trinary_image(&self, occupied_thresh: f64, free_thresh: f64) -> Vec<u8> {
        let p = self.probability();
        let mut img = vec![205u8; p.len()];
        for i in 0..self.height {
            let src = &p[i * self.width..(i + 1) * self.width];
            let row = self.height - 1 - i;
            for (j, &v) in src.iter().enumerate() {
                let v = v as f64;
                img[row * self.width + j] = if v > occupied_thresh {
                    0
                } else if v < free_thresh {
                    254
                } else {
                    205
                };
            }
        }
        img
    }

    /// Save `<stem>.pgm` and `<stem>.yaml` (map_server format; `image` relative to the YAML).
    pub fn save_map_server(&self, stem: &Path, occupied_thresh: f64, free_thresh: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&free_thresh)
            || !(0.0..=1.0).contains(&occupied_thresh)
            || free_thresh > occupied_thresh
        {
            return Err(Error::input(
                "free_thresh, occupied_thresh",
                "0 ≤ free ≤ occupied ≤ 1",
                format!("{free_thresh}, {occupied_thresh}"),
            ));
        }
        let pgm = stem.with_extension("pgm");
        let yaml = stem.with_extension("yaml");
        let name = pgm
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(|| Error::input("path", "a file name in UTF-8", stem.display()))?;
        let mut bytes = format!("P5\n{} {}\n255\n", self.width, self.height).into_bytes();
        bytes.extend(self.trinary_image(occupied_thresh, free_thresh));
        std::fs::write(&pgm, bytes).map_err(|e| Error::io(format!("writing {}", pgm.display()), e))?;
        let mut f =
            std::fs::File::create(&yaml).map_err(|e| Error::io(format!("writing {}", yaml.display()), e))?;
        write!(
            f,
            "image: {name}\nmode: trinary\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: {occupied_thresh}\nfree_thresh: {free_thresh}\n",
            self.resolution, self.origin_x, self.origin_y
        )
        .map_err(|e| Error::io(format!("writing {}", yaml.display()), e))?;
        Ok(())
    }
}

/// The grid's geometry, copied out so that a traversal can update the cells it visits.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    res: f64,
    ox: f64,
    oy: f64,
    w: i64,
    h: i64,
}

/// The stepping constants of an Amanatides–Woo walk from (gx0, gy0) to (gx1, gy1), in cells: the
/// step signs, the parameter length of one cell along x and y, and the parameter of the first
/// crossing of a column and of a row line (∞ along an axis the segment does not move on).
struct Dda {
    sx: i64,
    sy: i64,
    tdx: f64,
    tdy: f64,
    tmx: f64,
    tmy: f64,
}

impl Dda {
    #[inline]
    fn new(gx0: f64, gy0: f64, gx1: f64, gy1: f64) -> Dda {
        let (dx, dy) = (gx1 - gx0, gy1 - gy0);
        let first = |g0: f64, d: f64, td: f64| {
            if d > 0.0 {
                (g0.floor() + 1.0 - g0) * td
            } else if d < 0.0 {
                (g0 - g0.floor()) * td
            } else {
                f64::INFINITY
            }
        };
        let tdx = if dx != 0.0 { (1.0 / dx).abs() } else { f64::INFINITY };
        let tdy = if dy != 0.0 { (1.0 / dy).abs() } else { f64::INFINITY };
        Dda {
            sx: if dx > 0.0 { 1 } else { -1 },
            sy: if dy > 0.0 { 1 } else { -1 },
            tdx,
            tdy,
            tmx: first(gx0, dx, tdx),
            tmy: first(gy0, dy, tdy),
        }
    }
}

/// Amanatides–Woo traversal of the segment (x0, y0) → (x1, y1): every cell it crosses, in order,
/// the end cell last with `true` (only cells inside the grid are visited).
#[inline]
fn traverse_cells(
    g: Geometry,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    mut visit: impl FnMut(usize, usize, bool),
) {
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return;
    }
    let (mut gx0, mut gy0) = ((x0 - g.ox) / g.res, (y0 - g.oy) / g.res);
    let (gx1, gy1) = ((x1 - g.ox) / g.res, (y1 - g.oy) / g.res);
    if !(gx0.is_finite() && gy0.is_finite() && gx1.is_finite() && gy1.is_finite()) {
        return; // (beyond any cell index)
    }
    // Cells outside the grid are not visited: a start outside the grid grown by one cell moves
    // along the segment to where it enters that border (Liang–Barsky clipping), and the walk
    // stops once it has left the grid (a line crosses a rectangle once), so a segment from or to
    // far away (1e9 m) costs what its part over the grid costs.
    let (wf, hf) = (g.w as f64 + 1.0, g.h as f64 + 1.0);
    if !(gx0 >= -1.0 && gy0 >= -1.0 && gx0 <= wf && gy0 <= hf) {
        let (dx, dy) = (gx1 - gx0, gy1 - gy0);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [(-dx, gx0 + 1.0), (dx, wf - gx0), (-dy, gy0 + 1.0), (dy, hf - gy0)] {
            if p == 0.0 {
                if q < 0.0 {
                    return;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        if t0 > t1 {
            return;
        }
        (gx0, gy0) = (gx0 + t0 * dx, gy0 + t0 * dy);
    }
    let (mut cx, mut cy) = (gx0.floor() as i64, gy0.floor() as i64);
    let (ex, ey) = (gx1.floor() as i64, gy1.floor() as i64);
    let Dda { sx, sy, tdx, tdy, mut tmx, mut tmy } = Dda::new(gx0, gy0, gx1, gy1);
    let steps = (ex - cx).unsigned_abs() + (ey - cy).unsigned_abs();
    // (from the clipped start the walk enters within a few steps or never: beyond this it has
    // missed the grid, whatever float rounding did to a start computed from huge coordinates)
    let enter_by = 2 * (g.w + g.h).unsigned_abs() + 8;
    let mut entered = false;
    for k in 0..steps {
        if cx >= 0 && cy >= 0 && cx < g.w && cy < g.h {
            visit(cy as usize, cx as usize, false);
            entered = true;
        } else if entered || k > enter_by {
            return;
        }
        // (a walk that has reached the end's column or row only steps along the other axis, so
        // that float rounding cannot carry it past the end cell)
        if cy != ey && (cx == ex || tmy <= tmx) {
            tmy += tdy;
            cy += sy;
        } else {
            tmx += tdx;
            cx += sx;
        }
    }
    if cx >= 0 && cy >= 0 && cx < g.w && cy < g.h {
        visit(cy as usize, cx as usize, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Amanatides & Woo written plainly: from the start cell, step to the next column or row
    /// boundary the segment reaches first (the row on a tie), never past the end's column or row;
    /// report the cells inside the grid.
    fn amanatides_woo(g: &OccupancyGrid, x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(usize, usize, bool)> {
        let (gx0, gy0) = ((x0 - g.origin_x) / g.resolution, (y0 - g.origin_y) / g.resolution);
        let (gx1, gy1) = ((x1 - g.origin_x) / g.resolution, (y1 - g.origin_y) / g.resolution);
        let (mut cx, mut cy) = (gx0.floor() as i64, gy0.floor() as i64);
        let (ex, ey) = (gx1.floor() as i64, gy1.floor() as i64);
        let (dx, dy) = (gx1 - gx0, gy1 - gy0);
        let (sx, sy) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
        let (tdx, tdy) = ((1.0 / dx).abs(), (1.0 / dy).abs());
        let first = |p: f64, d: f64| if d > 0.0 { p.floor() + 1.0 - p } else { p - p.floor() };
        let mut tmx = if dx != 0.0 { first(gx0, dx) * tdx } else { f64::INFINITY };
        let mut tmy = if dy != 0.0 { first(gy0, dy) * tdy } else { f64::INFINITY };
        let mut out = vec![];
        let inside = |cx: i64, cy: i64| cx >= 0 && cy >= 0 && cx < g.width as i64 && cy < g.height as i64;
        while (cx, cy) != (ex, ey) {
            if inside(cx, cy) {
                out.push((cy as usize, cx as usize, false));
            }
            if cy != ey && (cx == ex || tmy <= tmx) {
                tmy += tdy;
                cy += sy;
            } else {
                tmx += tdx;
                cx += sx;
            }
        }
        if inside(cx, cy) {
            out.push((cy as usize, cx as usize, true));
        }
        out
    }

    /// Every cell whose open square the segment meets (over a positive length), and the start and
    /// end cells: a slab test per cell of the grid.
    fn brute_force(g: &OccupancyGrid, x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(usize, usize)> {
        let mut out = vec![];
        for i in 0..g.height {
            for j in 0..g.width {
                let lo = [g.origin_x + j as f64 * g.resolution, g.origin_y + i as f64 * g.resolution];
                let (mut t0, mut t1) = (0.0f64, 1.0f64);
                for (p, d, lo) in [(x0, x1 - x0, lo[0]), (y0, y1 - y0, lo[1])] {
                    let (a, b) = ((lo - p) / d, (lo + g.resolution - p) / d);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                }
                if t0 < t1 || g.cell(x0, y0) == Some((i, j)) || g.cell(x1, y1) == Some((i, j)) {
                    out.push((i, j));
                }
            }
        }
        out
    }

    fn xorshift(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn cells_of(g: &OccupancyGrid, x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(usize, usize, bool)> {
        let mut cells = vec![];
        g.traverse(x0, y0, x1, y1, |i, j, e| cells.push((i, j, e)));
        cells
    }

    #[test]
    fn traversal_is_the_set_of_crossed_cells_in_the_order_of_amanatides_woo() {
        let g = OccupancyGrid::new(0.05, -2.0, -1.0, 90, 70).unwrap();
        let mut rnd = xorshift(7);
        for n in 0..3000 {
            // ends inside, around and outside the grid (4.5 m × 3.5 m)
            let p: Vec<f64> =
                (0..4).map(|k| if k % 2 == 0 { -3.0 + 6.5 * rnd() } else { -2.0 + 5.5 * rnd() }).collect();
            let cells = cells_of(&g, p[0], p[1], p[2], p[3]);
            assert_eq!(cells, amanatides_woo(&g, p[0], p[1], p[2], p[3]), "{p:?}");
            if n % 10 == 0 {
                let mut set: Vec<(usize, usize)> = cells.iter().map(|c| (c.0, c.1)).collect();
                set.sort();
                assert_eq!(set, brute_force(&g, p[0], p[1], p[2], p[3]), "{p:?}");
            }
        }
    }

    #[test]
    fn traversal_from_a_cell_corner_steps_in_y_first_on_a_tie() {
        // a sensor on a cell corner (as at the origin of a grid centred on it), beams over the
        // full turn, exactly diagonal ones and ones along the grid lines
        let g = OccupancyGrid::new(0.05, -2.0, -2.0, 80, 80).unwrap();
        let mut ends: Vec<(f64, f64)> = (0..1808)
            .map(|k| (k as f64 * std::f64::consts::TAU / 1808.0).sin_cos())
            .map(|(s, c)| (2.7 * c, 2.7 * s))
            .collect();
        for (dx, dy) in [
            (1.0, 1.0),
            (-1.0, 1.0),
            (-1.0, -1.0),
            (1.0, -1.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (1.0, 0.5),
            (-0.5, -1.0),
        ] {
            ends.push((1.3 * dx, 1.3 * dy));
        }
        // equal, but where a beam passes another corner within rounding (1e-9 cells: the beams
        // one ulp off the diagonals), which the two ways of computing may then break differently
        let mut near_ties = 0;
        for (x, y) in ends {
            let (got, want) = (cells_of(&g, 0.0, 0.0, x, y), amanatides_woo(&g, 0.0, 0.0, x, y));
            if got != want {
                let (dx, dy) = (x / g.resolution, y / g.resolution);
                let off = |i: usize, j: usize| {
                    let (cx, cy) = (j as f64 - 40.0, i as f64 - 40.0);
                    (dx * cy - dy * cx).abs() / dx.hypot(dy) + if (cx, cy) == (0.0, 0.0) { 1.0 } else { 0.0 }
                };
                let nearest = want
                    .iter()
                    .flat_map(|&(i, j, _)| [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)])
                    .map(|(i, j)| off(i, j))
                    .fold(f64::INFINITY, f64::min);
                assert!(nearest < 1e-9, "→ ({x}, {y}): {got:?} {want:?}");
                near_ties += 1;
            }
        }
        assert!(near_ties <= 4, "{near_ties}");
        // the diagonal from a corner: the cell above the corner, then the next along
        let cells = cells_of(&g, 0.0, 0.0, 0.125, 0.125);
        let want = [(40, 40), (41, 40), (41, 41), (42, 41), (42, 42)];
        assert_eq!(cells.iter().map(|c| (c.0, c.1)).collect::<Vec<_>>(), want);
        // along the grid's top edge: outside every cell; along its bottom edge: row 0
        assert!(cells_of(&g, -2.5, 2.0, 2.5, 2.0).is_empty());
        assert_eq!(cells_of(&g, -2.5, -2.0, 2.5, -2.0), (0..80).map(|j| (0, j, false)).collect::<Vec<_>>());
    }

    #[test]
    fn traversal_visits_a_connected_path_ending_at_the_end_cell() {
        let g = OccupancyGrid::new(0.1, -5.0, -5.0, 100, 100).unwrap();
        let mut cells = vec![];
        g.traverse(0.05, 0.05, 1.23, -0.77, |i, j, e| cells.push((i, j, e)));
        assert_eq!(cells.first().unwrap(), &(50, 50, false));
        let last = *cells.last().unwrap();
        assert_eq!(
            (last.0, last.1, last.2),
            (g.cell(1.23, -0.77).unwrap().0, g.cell(1.23, -0.77).unwrap().1, true)
        );
        for w in cells.windows(2) {
            let di = (w[0].0 as i64 - w[1].0 as i64).abs();
            let dj = (w[0].1 as i64 - w[1].1 as i64).abs();
            assert_eq!(di + dj, 1, "4-connected steps");
        }
    }

    #[test]
    fn traversal_from_and_to_far_away_visits_the_row_it_crosses_quickly() {
        // issue 21 (hypothesis): a segment of 2e9 m walked every one of its 4e9 cells outside a
        // 20×20 grid (seconds per call; 1e12 m hung)
        let g = OccupancyGrid::new(0.5, -5.0, -5.0, 20, 20).unwrap();
        let t = std::time::Instant::now();
        for (x0, x1) in [(-1e9, 1e9), (-1e12, 1e15), (-3.0, 1e300)] {
            let mut cells = vec![];
            g.traverse(x0, 0.1, x1, 0.1, |i, j, e| cells.push((i, j, e)));
            // the row of y = 0.1, every column from the grid's start (or from x0) to its end
            let j0 = g.cell(x0.max(-5.0), 0.1).unwrap().1;
            let want: Vec<(usize, usize, bool)> = (j0..20).map(|j| (10, j, false)).collect();
            assert_eq!(cells, want, "{x0} → {x1}");
        }
        let mut back = vec![];
        g.traverse(1e9, 0.1, 0.3, 0.1, |i, j, e| back.push((i, j, e)));
        let want: Vec<(usize, usize, bool)> = (10..20).rev().map(|j| (10, j, j == 10)).collect();
        assert_eq!(back, want);
        let mut none = 0;
        g.traverse(-1e9, 100.0, 1e9, 100.0, |_, _, _| none += 1);
        g.traverse(-1e9, -1e9, 1e9, -1e9 + 1.0, |_, _, _| none += 1);
        assert_eq!(none, 0);
        assert!(t.elapsed().as_secs_f64() < 0.5, "{:?}", t.elapsed());
    }

    #[test]
    fn a_ray_updates_the_traversed_cells() {
        let mut s = 99u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..300 {
            let mut a = OccupancyGrid::new(0.05, -2.0, -1.0, 90, 70).unwrap();
            let mut b = a.clone();
            // ends inside the grid (the fast walk) and up to 1 m outside it (the clipped walk)
            let p: Vec<f64> =
                (0..4).map(|k| if k % 2 == 0 { -3.0 + 6.5 * rnd() } else { -2.0 + 5.5 * rnd() }).collect();
            a.ray(p[0], p[1], p[2], p[3], true);
            let mut cells = vec![];
            b.traverse(p[0], p[1], p[2], p[3], |i, j, e| cells.push((i, j, e)));
            for (i, j, e) in cells {
                let v = &mut b.log_odds[i * b.width + j];
                *v += if e { b.l_occ } else { b.l_free };
            }
            assert_eq!(a.log_odds, b.log_odds);
        }
    }

    #[test]
    fn a_wall_is_occupied_and_the_way_to_it_free() {
        let mut g = OccupancyGrid::new(0.05, -1.0, -3.0, 200, 120).unwrap();
        let ys: Vec<f32> = (0..200).map(|k| -2.0 + 4.0 * k as f32 / 200.0).collect();
        let xs = vec![3.0f32; ys.len()];
        let zs = vec![0.0f32; ys.len()];
        g.integrate(&xs, &ys, &zs, &Pose::identity(), -0.5, 0.5, 100.0).unwrap();
        let p = g.probability();
        let (i, j) = g.cell(3.0, 0.0).unwrap();
        assert!(p[i * g.width + j] > 0.65);
        let (i, j) = g.cell(1.5, 0.0).unwrap();
        assert!(p[i * g.width + j] < 0.25);
        let img = g.trinary_image(0.65, 0.25);
        let (i, j) = g.cell(3.0, 0.0).unwrap();
        assert_eq!(img[(g.height - 1 - i) * g.width + j], 0);
        assert!(OccupancyGrid::new(0.0, 0.0, 0.0, 1, 1).is_err());
    }
}
