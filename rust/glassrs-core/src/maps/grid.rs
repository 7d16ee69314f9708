//! Occupancy grids and grid ray casting.
//!
//! A 2-D log-odds occupancy grid in the world's x–y plane. Cell (row `i`, column `j`) covers
//! x ∈ [origin_x + j·res, origin_x + (j+1)·res), y ∈ [origin_y + i·res, …): row 0 is the bottom
//! (lowest y), as in a ROS OccupancyGrid. Each integrated point that lies in the z band is a ray
//! from the sensor's position to the point. One call (one scan, one frame) updates each cell at
//! most once, occupied taking precedence over free, as OctoMap does (Hornung et al. 2013): the end
//! cells of the call's rays get `l_occ` (> 0) once, every other cell a ray crosses `l_free` (< 0)
//! once, however many rays cross it; log-odds are clamped to [l_min, l_max].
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
    /// Increment of an end cell of a call's rays (once per call).
    pub l_occ: f32,
    /// Increment of every other cell a call's rays cross (once per call; negative).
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

    /// One scan's rays from (x0, y0) to `ends` (x, y, marked; an unmarked end — a max-range beam —
    /// is crossed like the cells before it), updated as OctoMap does (Hornung et al. 2013): each
    /// cell once per call, occupied taking precedence over free. The walks only mark cells in a byte array over
    /// the rays' bounding box (1 crossed, 2 end); one pass then adds `l_occ` to the end cells and
    /// `l_free` to the other crossed ones.
    fn update(&mut self, x0: f64, y0: f64, ends: &[(f64, f64, bool)]) {
        update_cells(self, x0, y0, ends)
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
        let mut ends = Vec::with_capacity(ranges.len());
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
            ends.push((pose[0] + d * c, pose[1] + d * s, mark));
        }
        self.update(pose[0], pose[1], &ends);
        Ok(ends.len())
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
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        let o = pose.translation.vector;
        let rot = [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
        ];
        // the nearest point per column (squared x–y distance, x–y offset), ring by ring
        let band = [o.z, z_min, z_max, max_range * max_range];
        let mut was = [vec![f64::INFINITY; columns], vec![0.0; columns], vec![0.0; columns]];
        let mut best = was.clone();
        for ring in 0..x.len() / columns {
            let span = ring * columns..(ring + 1) * columns;
            let pts = [&x[span.clone()], &y[span.clone()], &z[span]];
            let [bd, bx, by] = &mut best;
            nearest(pts, rot, band, [&was[0], &was[1], &was[2]], [bd, bx, by]);
            std::mem::swap(&mut was, &mut best);
        }
        let ends: Vec<(f64, f64, bool)> = (0..columns)
            .filter(|&c| was[0][c].is_finite())
            .map(|c| (o.x + was[1][c], o.y + was[2][c], true))
            .collect();
        self.update(o.x, o.y, &ends);
        Ok(ends.len())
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
        let mut ends = vec![];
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
            ends.push((q.x, q.y, true));
        }
        self.update(o.x, o.y, &ends);
        Ok(ends.len())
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

built_for_the_cpu! {
    /// [`nearest_body`].
    fn nearest(pts: [&[f32]; 3], rot: [f64; 9], band: [f64; 4], was: [&[f64]; 3], best: [&mut [f64]; 3]) -> () => nearest_body
}

/// One ring's points `pts` (x, y, z per column, sensor frame) against the nearest so far per
/// column (`was`: squared x–y distance, world x and y offsets from the sensor), written to
/// `best`: a point whose range² is ≤ `band[3]` and whose world z (`rot` row-major, + `band[0]`)
/// lies in [`band[1]`, `band[2]`] replaces one farther away. Branch-free over the columns (the
/// loop vectorises), from one buffer to another: a select written back in place becomes a
/// masked store, slow on some CPUs.
#[inline(always)]
fn nearest_body(pts: [&[f32]; 3], rot: [f64; 9], band: [f64; 4], was: [&[f64]; 3], best: [&mut [f64]; 3]) {
    let [bd, bx, by] = best;
    let n = [bd.len(), bx.len(), by.len(), was[0].len(), was[1].len(), was[2].len()]
        .into_iter()
        .chain([pts[0].len(), pts[1].len(), pts[2].len()])
        .min()
        .unwrap_or(0);
    let (bd, bx, by) = (&mut bd[..n], &mut bx[..n], &mut by[..n]);
    let (wd, wx0, wy0) = (&was[0][..n], &was[1][..n], &was[2][..n]);
    let (xs, ys, zs) = (&pts[0][..n], &pts[1][..n], &pts[2][..n]);
    let [oz, z_min, z_max, max2] = band;
    let m = rot;
    for c in 0..n {
        let (px, py, pz) = (xs[c] as f64, ys[c] as f64, zs[c] as f64);
        let (od, ox, oy) = (wd[c], wx0[c], wy0[c]);
        // (finite: the squares of f32 values cannot overflow)
        let n2 = px * px + py * py + pz * pz;
        let wz = m[6] * px + m[7] * py + m[8] * pz + oz;
        let wx = m[0] * px + m[1] * py + m[2] * pz;
        let wy = m[3] * px + m[4] * py + m[5] * pz;
        let d2 = wx * wx + wy * wy;
        let out = (n2 > max2) | (wz < z_min) | (wz > z_max);
        let ok = (n2 < f64::INFINITY) & !out & (d2 < od);
        bd[c] = if ok { d2 } else { od };
        bx[c] = if ok { wx } else { ox };
        by[c] = if ok { wy } else { oy };
    }
}

built_for_the_cpu! {
    /// [`OccupancyGrid::update`].
    fn update_cells(grid: &mut OccupancyGrid, x0: f64, y0: f64, ends: &[(f64, f64, bool)]) -> () => update_body
}

#[inline(always)]
fn update_body(grid: &mut OccupancyGrid, x0: f64, y0: f64, ends: &[(f64, f64, bool)]) {
    const FREE: u8 = 1;
    const OCC: u8 = 2;
    let g = grid.geometry();
    let (gx0, gy0) = ((x0 - g.ox) / g.res, (y0 - g.oy) / g.res);
    if !(gx0.is_finite() && gy0.is_finite()) {
        return; // (no ray is walked)
    }
    let (wm, hm) = ((g.w - 1) as f64, (g.h - 1) as f64);
    // The cells of the box: a walk from a start within the grid grown by one cell is not
    // clipped and moves monotonically from the start's cell towards the end's, so its cells
    // lie in the box of the two (a one-cell margin spare); from farther away, the whole grid.
    let (mut lo, mut hi) = ([0.0, 0.0], [wm, hm]);
    if gx0 >= -1.0 && gy0 >= -1.0 && gx0 <= wm + 2.0 && gy0 <= hm + 2.0 {
        (lo, hi) = ([gx0.floor() - 1.0, gy0.floor() - 1.0], [gx0.floor() + 1.0, gy0.floor() + 1.0]);
        for &(x, y, _) in ends {
            let (gx, gy) = ((x - g.ox) / g.res, (y - g.oy) / g.res);
            if gx.is_finite() && gy.is_finite() {
                lo = [lo[0].min(gx.floor() - 1.0), lo[1].min(gy.floor() - 1.0)];
                hi = [hi[0].max(gx.floor() + 1.0), hi[1].max(gy.floor() + 1.0)];
            }
        }
    }
    let (bx0, by0) = (lo[0].clamp(0.0, wm) as usize, lo[1].clamp(0.0, hm) as usize);
    let (bx1, by1) = (hi[0].clamp(0.0, wm) as usize, hi[1].clamp(0.0, hm) as usize);
    let (bw, bh) = (bx1 + 1 - bx0, by1 + 1 - by0);
    // (one spare byte at the end, for idle lanes)
    let mut marks = vec![0u8; bw * bh + 1];
    let mut occupied = Vec::with_capacity(ends.len());
    let mut touched = false;
    let mut walks = Vec::with_capacity(ends.len());
    let inside = |cx: i64, cy: i64| cx >= 0 && cy >= 0 && cx < g.w && cy < g.h;
    for &(x, y, mark) in ends {
        match walk_start(g, x0, y0, x, y) {
            // (start and end in the grid: every cell of the walk is, and in the box)
            Some(w) if inside(w.cx, w.cy) && inside(w.ex, w.ey) => walks.push((w, mark)),
            Some(_) => traverse_cells(g, x0, y0, x, y, |i, j, end| {
                let (di, dj) = (i.wrapping_sub(by0), j.wrapping_sub(bx0));
                debug_assert!(di < bh && dj < bw, "cell ({i}, {j}) outside the box");
                if di < bh && dj < bw {
                    let k = di * bw + dj;
                    if end && mark {
                        occupied.push(k);
                    } else {
                        marks[k] = FREE;
                    }
                    touched = true;
                }
            }),
            None => {}
        }
    }
    mark_walks_body(&walks, &mut marks, bw, bx0, by0, FREE, &mut occupied);
    if !touched && walks.is_empty() {
        return;
    }
    for k in occupied {
        marks[k] = OCC;
    }
    let (lf, lo, lmin, lmax, w) = (grid.l_free, grid.l_occ, grid.l_min, grid.l_max, grid.width);
    for (di, m) in marks[..bw * bh].chunks_exact(bw).enumerate() {
        let row = &mut grid.log_odds[(by0 + di) * w + bx0..][..bw];
        for (v, &m) in row.iter_mut().zip(m) {
            let u = (*v + if m == OCC { lo } else { lf }).clamp(lmin, lmax);
            *v = if m != 0 { u } else { *v };
        }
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

/// The state of an Amanatides–Woo walk at its first cell.
#[derive(Debug, Clone, Copy)]
struct Walk {
    /// The current cell (column, row) and the end cell.
    cx: i64,
    cy: i64,
    ex: i64,
    ey: i64,
    /// Step per axis (±1).
    sx: i64,
    sy: i64,
    /// The segment's parameter per cell along each axis, and where it meets the next column and
    /// row boundary.
    tdx: f64,
    tdy: f64,
    tmx: f64,
    tmy: f64,
    /// Steps to the end cell.
    steps: u64,
}

/// The walk of the segment (x0, y0) → (x1, y1) from its first cell: from the start's, or, for a
/// start outside the grid grown by one cell, from where the segment enters that border (`None`
/// where it does not, or for non-finite coordinates).
#[inline(always)]
fn walk_start(g: Geometry, x0: f64, y0: f64, x1: f64, y1: f64) -> Option<Walk> {
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return None;
    }
    let (mut gx0, mut gy0) = ((x0 - g.ox) / g.res, (y0 - g.oy) / g.res);
    let (gx1, gy1) = ((x1 - g.ox) / g.res, (y1 - g.oy) / g.res);
    if !(gx0.is_finite() && gy0.is_finite() && gx1.is_finite() && gy1.is_finite()) {
        return None; // (beyond any cell index)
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
                    return None;
                }
            } else if p < 0.0 {
                t0 = t0.max(q / p);
            } else {
                t1 = t1.min(q / p);
            }
        }
        if t0 > t1 {
            return None;
        }
        (gx0, gy0) = (gx0 + t0 * dx, gy0 + t0 * dy);
    }
    let (cx, cy) = (gx0.floor() as i64, gy0.floor() as i64);
    let (ex, ey) = (gx1.floor() as i64, gy1.floor() as i64);
    let (dx, dy) = (gx1 - gx0, gy1 - gy0);
    let tdx = if dx != 0.0 { (1.0 / dx).abs() } else { f64::INFINITY };
    let tdy = if dy != 0.0 { (1.0 / dy).abs() } else { f64::INFINITY };
    let tmx = if dx > 0.0 {
        (gx0.floor() + 1.0 - gx0) * tdx
    } else if dx < 0.0 {
        (gx0 - gx0.floor()) * tdx
    } else {
        f64::INFINITY
    };
    let tmy = if dy > 0.0 {
        (gy0.floor() + 1.0 - gy0) * tdy
    } else if dy < 0.0 {
        (gy0 - gy0.floor()) * tdy
    } else {
        f64::INFINITY
    };
    Some(Walk {
        cx,
        cy,
        ex,
        ey,
        sx: if dx > 0.0 { 1 } else { -1 },
        sy: if dy > 0.0 { 1 } else { -1 },
        tdx,
        tdy,
        tmx,
        tmy,
        steps: (ex - cx).unsigned_abs() + (ey - cy).unsigned_abs(),
    })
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
    let Some(Walk { mut cx, mut cy, ex, ey, sx, sy, tdx, tdy, mut tmx, mut tmy, steps }) =
        walk_start(g, x0, y0, x1, y1)
    else {
        return;
    };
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

/// Rays walked side by side (one lane each) by [`mark_walks_body`].
const LANES: usize = 8;

/// The lane state of [`mark_walks_body`], one array per quantity.
struct Lanes {
    /// Cell index in the marks, and its change per x and per y step.
    at: [i64; LANES],
    dx: [i64; LANES],
    dy: [i64; LANES],
    /// Steps left along x and along y.
    nx: [i64; LANES],
    ny: [i64; LANES],
    tmx: [f64; LANES],
    tmy: [f64; LANES],
    tdx: [f64; LANES],
    tdy: [f64; LANES],
}

/// Mark the cells of walks that start and end inside the grid in `marks`, a `bw`-wide box
/// whose cell (0, 0) is grid cell (`by0`, `bx0`) with one spare byte at its end: `free` on
/// every cell before the end cell; the end cells' indices in `ends` (marked walks) or `free`
/// (the others). [`LANES`] walks at a time, in step and without branches (the axis of a step is not
/// predictable): the same cells in the same order per walk as [`traverse_cells`], whose
/// condition `cy ≠ ey ∧ (cx = ex ∨ tmy ≤ tmx)` is `ny ≠ 0 ∧ (nx = 0 ∨ tmy ≤ tmx)` with the steps
/// left per axis, and whose float additions are the same (the other axis adds +0).
#[inline(always)]
fn mark_walks_body(
    walks: &[(Walk, bool)],
    marks: &mut [u8],
    bw: usize,
    bx0: usize,
    by0: usize,
    free: u8,
    ends: &mut Vec<usize>,
) {
    let spare = (marks.len() - 1) as i64;
    // an idle lane: on the spare byte, never at its end
    let mut l = Lanes {
        at: [spare; LANES],
        dx: [0; LANES],
        dy: [0; LANES],
        nx: [i64::MAX; LANES],
        ny: [0; LANES],
        tmx: [0.0; LANES],
        tmy: [0.0; LANES],
        tdx: [0.0; LANES],
        tdy: [0.0; LANES],
    };
    let mut marked = [false; LANES];
    let mut next = walks.iter();
    let mut busy = 0usize;
    /// Put the next walk with steps in lane `k` (ending those without on the spot), or idle it.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn load<'a>(
        l: &mut Lanes,
        k: usize,
        marked: &mut [bool; LANES],
        next: &mut impl Iterator<Item = &'a (Walk, bool)>,
        marks: &mut [u8],
        ends: &mut Vec<usize>,
        (bw, bx0, by0, free): (usize, usize, usize, u8),
    ) -> bool {
        let spare = (marks.len() - 1) as i64;
        for &(w, mark) in next {
            let at = (w.cy - by0 as i64) * bw as i64 + (w.cx - bx0 as i64);
            if w.steps == 0 {
                if mark {
                    ends.push(at as usize);
                } else if let Some(m) = marks.get_mut(at as usize) {
                    *m = free;
                }
                continue;
            }
            l.at[k] = at;
            (l.dx[k], l.dy[k]) = (w.sx, w.sy * bw as i64);
            (l.nx[k], l.ny[k]) = ((w.ex - w.cx).abs(), (w.ey - w.cy).abs());
            (l.tmx[k], l.tmy[k], l.tdx[k], l.tdy[k]) = (w.tmx, w.tmy, w.tdx, w.tdy);
            marked[k] = mark;
            return true;
        }
        (l.at[k], l.dx[k], l.dy[k], l.nx[k], l.ny[k]) = (spare, 0, 0, i64::MAX, 0);
        false
    }
    let bx = (bw, bx0, by0, free);
    for k in 0..LANES {
        busy += load(&mut l, k, &mut marked, &mut next, marks, ends, bx) as usize;
    }
    while busy > 0 {
        // steps until a lane reaches its end cell
        let run = (0..LANES).map(|k| l.nx[k].saturating_add(l.ny[k])).min().unwrap_or(0);
        for _ in 0..run {
            for k in 0..LANES {
                if let Some(m) = marks.get_mut(l.at[k] as usize) {
                    *m = free;
                }
            }
            for k in 0..LANES {
                let y = (l.ny[k] != 0) & ((l.nx[k] == 0) | (l.tmy[k] <= l.tmx[k]));
                let m = -(y as i64);
                l.tmy[k] += f64::from_bits(l.tdy[k].to_bits() & m as u64);
                l.tmx[k] += f64::from_bits(l.tdx[k].to_bits() & !m as u64);
                l.at[k] += (l.dy[k] & m) | (l.dx[k] & !m);
                l.ny[k] += m;
                l.nx[k] += !m;
            }
        }
        for k in 0..LANES {
            if l.nx[k] == 0 && l.ny[k] == 0 {
                if marked[k] {
                    ends.push(l.at[k] as usize);
                } else if let Some(m) = marks.get_mut(l.at[k] as usize) {
                    *m = free;
                }
                busy -= 1;
                busy += load(&mut l, k, &mut marked, &mut next, marks, ends, bx) as usize;
            }
        }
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
    fn a_scan_updates_each_cell_once_occupied_before_free() {
        // the rule written plainly: the cells each beam's segment meets (slab test), the end cells
        // of the beams that end on a return, one l_occ per end cell and one l_free per other cell
        let mut rnd = xorshift(99);
        let mut g = OccupancyGrid::new(0.05, -2.0, -1.0, 90, 70).unwrap();
        for scan in 0..24 {
            // the sensor inside the grid, near a border, or outside it; ranges to inside and
            // beyond the grid, none, below range_min, and at max range
            let pose = match scan % 4 {
                3 => [-2.6 + 0.3 * rnd(), -1.0 + 3.5 * rnd(), 6.3 * rnd()],
                _ => [-2.0 + 4.5 * rnd(), -1.0 + 3.5 * rnd(), 6.3 * rnd()],
            };
            let (max_range, range_min) = (3.0, 0.1);
            let beams = 60 + scan * 10;
            let (a0, da) = (-3.1 + 0.5 * rnd(), 6.0 / beams as f64);
            let ranges: Vec<f32> = (0..beams)
                .map(|k| match k % 13 {
                    0 => f32::NAN,
                    1 => 0.05,
                    2 => 5.0,
                    _ => (0.02 + 3.2 * rnd()) as f32,
                })
                .collect();
            let mut want = g.log_odds.clone();
            let (mut free, mut occ) = (vec![false; want.len()], vec![false; want.len()]);
            for (k, &r) in ranges.iter().enumerate() {
                let r = r as f64;
                if r.is_nan() || r < range_min {
                    continue;
                }
                let (hit, d) = (r < max_range, r.min(max_range));
                let a = pose[2] + a0 + k as f64 * da;
                let (x1, y1) = (pose[0] + d * a.cos(), pose[1] + d * a.sin());
                for (i, j) in brute_force(&g, pose[0], pose[1], x1, y1) {
                    free[i * g.width + j] = true;
                }
                if let (true, Some((i, j))) = (hit, g.cell(x1, y1)) {
                    occ[i * g.width + j] = true;
                }
            }
            for (k, v) in want.iter_mut().enumerate() {
                if occ[k] {
                    *v = (*v + g.l_occ).clamp(g.l_min, g.l_max);
                } else if free[k] {
                    *v = (*v + g.l_free).clamp(g.l_min, g.l_max);
                }
            }
            g.integrate_scan(&ranges, a0, da, pose, range_min, max_range).unwrap();
            assert_eq!(g.log_odds, want, "scan {scan}");
        }
        // many scans: clamped
        assert!(g.log_odds.iter().all(|&v| (g.l_min..=g.l_max).contains(&v)));
        assert!(g.log_odds.contains(&g.l_min));
    }

    #[test]
    fn rays_from_one_point_change_a_cell_once_per_call() {
        // 400 beams fan out from one point: near it they share cells, which one call clears once
        let mut g = OccupancyGrid::new(0.05, -3.0, -3.0, 120, 120).unwrap();
        let ranges = vec![2.5f32; 400];
        g.integrate_scan(&ranges, 0.0, std::f64::consts::TAU / 400.0, [0.01, 0.02, 0.0], 0.0, 30.0).unwrap();
        let at = |x: f64, y: f64| {
            let (i, j) = g.cell(x, y).unwrap();
            g.log_odds[i * g.width + j]
        };
        assert_eq!(at(0.01, 0.02), g.l_free);
        assert_eq!(at(0.5, 0.5), g.l_free);
        assert_eq!(at(2.5, 0.0), g.l_occ);
        assert_eq!(at(2.7, 0.0), 0.0);
        assert!(g.log_odds.iter().all(|&v| v == 0.0 || v == g.l_free || v == g.l_occ));
        // the same rays cast as points, one call: the same grid
        let (xs, ys): (Vec<f32>, Vec<f32>) = (0..400)
            .map(|k| (k as f64 * std::f64::consts::TAU / 400.0).sin_cos())
            .map(|(s, c)| ((2.5 * c) as f32, (2.5 * s) as f32))
            .unzip();
        let mut h = OccupancyGrid::new(0.05, -3.0, -3.0, 120, 120).unwrap();
        let pose = Pose::translation(0.01, 0.02, 0.0);
        h.integrate(&xs, &ys, &vec![0.0; 400], &pose, -1.0, 1.0, 30.0).unwrap();
        let (a, b) = (g.occupancy_values(), h.occupancy_values());
        let differ = a.iter().zip(&b).filter(|(a, b)| a != b).count();
        assert!(differ < 40, "{differ}"); // (f32 end points: a few end cells move)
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
        // cleared once by the one call, however many beams crossed it
        let (i, j) = g.cell(1.5, 0.0).unwrap();
        assert_eq!(g.log_odds[i * g.width + j], g.l_free);
        assert!((p[i * g.width + j] - 0.4013).abs() < 1e-4);
        let img = g.trinary_image(0.65, 0.45);
        let (i, j) = g.cell(3.0, 0.0).unwrap();
        assert_eq!(img[(g.height - 1 - i) * g.width + j], 0);
        assert!(OccupancyGrid::new(0.0, 0.0, 0.0, 1, 1).is_err());
    }
}
