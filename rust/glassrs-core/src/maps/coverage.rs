//! Full-coverage paths over the free space of a map and the map metrics of Zhang et al. 2024
//! (§4.4, Table 3).
//!
//! Maps are row-major `height × width` cells of ROS `OccupancyGrid` values (i8): < 0 unknown,
//! ≥ 50 occupied, else free; row 0 is the lowest y, cell (i, j) has its centre at
//! (origin_x + (j + ½)·res, origin_y + (i + ½)·res).
//!
//! [`plan`]: obstacles (occupied, and unknown unless told otherwise) are inflated by the robot
//! radius with an exact Euclidean distance transform (the map border counts as an obstacle); the
//! free space 4-connected to the start is split by a boustrophedon cellular decomposition (Choset
//! 2000) sweeping along x: a cell is a run of columns whose free segments continue one another, a new
//! cell begins wherever a segment splits, merges, appears or ends. Each cell is covered by a bow-type
//! path — lanes along y, at most `lane_spacing` apart, the first and last on the cell's edges,
//! alternately up and down — and the cells are visited greedily: next the unvisited cell whose
//! nearest lane end (of four: first or last lane, bottom or top) is closest by a grid path. Moves
//! between lanes and cells go straight where the line stays free, else along a shortest grid path
//! (8-connected).
//!
//! [`evaluate`] scores a path on the map it was planned on against a ground-truth map of the same
//! grid: GOR (known cells / all cells of the planning map), OPN (occupied cells of the planning map),
//! CPL (path length, m), WCR (share of the path length outside the truly reachable area: the truth's
//! free space, inflated like the plan's, 4-connected to the path's start), CP (the path crosses a truly
//! occupied cell or enters true free space cut off from the start, e.g. behind a glass wall), and the
//! share of the truly reachable area the robot's disc sweeps.

use std::collections::VecDeque;

use crate::error::{Error, Result};

/// A map given as plain arrays.
#[derive(Debug, Clone, Copy)]
pub struct MapView<'a> {
    pub cells: &'a [i8],
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin_x: f64,
    pub origin_y: f64,
}

impl<'a> MapView<'a> {
    /// Check the sizes; errors name the argument.
    pub fn new(
        cells: &'a [i8],
        width: usize,
        height: usize,
        resolution: f64,
        origin_x: f64,
        origin_y: f64,
    ) -> Result<Self> {
        let n = width
            .checked_mul(height)
            .filter(|&n| n > 0)
            .ok_or_else(|| Error::input("map shape", "a non-empty 2-D grid", format!("{height}×{width}")))?;
        if cells.len() != n {
            return Err(Error::input("map", format!("{n} cells ({height}×{width})"), cells.len()));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::input("resolution", "a finite value > 0 m", resolution));
        }
        if !(origin_x.is_finite() && origin_y.is_finite()) {
            return Err(Error::input("origin", "finite coordinates", format!("({origin_x}, {origin_y})")));
        }
        Ok(MapView { cells, width, height, resolution, origin_x, origin_y })
    }

    /// Cell (row, column) of a world point, if inside.
    pub fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let j = ((x - self.origin_x) / self.resolution).floor();
        let i = ((y - self.origin_y) / self.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.height && (j as usize) < self.width)
            .then_some((i as usize, j as usize))
    }

    /// World centre of cell (row, column).
    pub fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        (
            self.origin_x + (j as f64 + 0.5) * self.resolution,
            self.origin_y + (i as f64 + 0.5) * self.resolution,
        )
    }
}

/// Cell states of a map value.
#[inline]
pub fn is_occupied(v: i8) -> bool {
    v >= 50
}
#[inline]
pub fn is_free(v: i8) -> bool {
    (0..50).contains(&v)
}

/// Settings of [`plan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverageParams {
    /// Robot radius, m: the centre keeps this far from obstacles.
    pub robot_radius_m: f64,
    /// Distance between lanes, m (≤ 0: twice the radius).
    pub lane_spacing_m: f64,
    /// Start (world x, y); None: the free cell of the largest free region with the lowest x, then y.
    pub start: Option<(f64, f64)>,
    /// Unknown cells are obstacles (true) or free (false).
    pub unknown_is_obstacle: bool,
}

impl Default for CoverageParams {
    fn default() -> Self {
        CoverageParams { robot_radius_m: 0.2, lane_spacing_m: 0.0, start: None, unknown_is_obstacle: true }
    }
}

/// A coverage path.
#[derive(Debug, Clone, PartialEq)]
pub struct CoveragePlan {
    /// Waypoints (world x, y), start first; consecutive waypoints are joined by straight segments.
    pub path: Vec<(f64, f64)>,
    /// Cells of the decomposition.
    pub cells: usize,
    /// Free cells the robot's centre can reach (after inflation).
    pub reachable_cells: usize,
}

/// Squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012) of the cells where
/// `seed` is true; distances in cells².
#[allow(clippy::needless_range_loop)] // the 1-D pass indexes its envelope arrays
pub fn distance_transform_sq(seed: &[bool], width: usize, height: usize) -> Vec<f64> {
    const INF: f64 = 1e20;
    let mut f: Vec<f64> = seed.iter().map(|&s| if s { 0.0 } else { INF }).collect();
    let n = width.max(height);
    let mut d = vec![0f64; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0f64; n + 1];
    let mut buf = vec![0f64; n];
    let mut dt1 = |g: &mut [f64], stride: usize, len: usize, off: usize| {
        for q in 0..len {
            buf[q] = g[off + q * stride];
        }
        let mut k = 0usize;
        v[0] = 0;
        z[0] = -INF;
        z[1] = INF;
        for q in 1..len {
            let fq = buf[q] + (q * q) as f64;
            loop {
                let p = v[k];
                let s = (fq - (buf[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
                if s <= z[k] && k > 0 {
                    k -= 1;
                } else if s <= z[k] {
                    // k == 0 and the parabola of q hides that of v[0] entirely
                    v[0] = q;
                    z[0] = -INF;
                    z[1] = INF;
                    break;
                } else {
                    k += 1;
                    v[k] = q;
                    z[k] = s;
                    z[k + 1] = INF;
                    break;
                }
            }
        }
        k = 0;
        for q in 0..len {
            while z[k + 1] < q as f64 {
                k += 1;
            }
            let p = v[k];
            let dq = q as f64 - p as f64;
            d[q] = dq * dq + buf[p];
        }
        for q in 0..len {
            g[off + q * stride] = d[q];
        }
    };
    for j in 0..width {
        dt1(&mut f, width, height, j);
    }
    for i in 0..height {
        dt1(&mut f, 1, width, i * width);
    }
    f
}

/// Cells the robot's centre may occupy: free (or unknown when allowed) and at least `radius_m`
/// (+ half a cell) from every obstacle cell and from the map border.
pub fn inflate(map: &MapView<'_>, radius_m: f64, unknown_is_obstacle: bool) -> Vec<bool> {
    let (w, h) = (map.width, map.height);
    let obstacle: Vec<bool> = map
        .cells
        .iter()
        .map(|&v| is_occupied(v) || (v < 0 && unknown_is_obstacle) || (!is_free(v) && v >= 0))
        .collect();
    let r = radius_m / map.resolution + 0.5;
    let r2 = r * r;
    let d2 = distance_transform_sq(&obstacle, w, h);
    (0..w * h)
        .map(|k| {
            let (i, j) = (k / w, k % w);
            // the border: outside the map is unknown
            let edge = [i + 1, j + 1, h - i, w - j].into_iter().min().unwrap_or(0) as f64;
            !obstacle[k] && d2[k] >= r2 && (edge >= r || (!unknown_is_obstacle && radius_m <= 0.0))
        })
        .collect()
}

/// The cells the robot's centre can reach from the world point `start`: [`inflate`]d free space
/// 4-connected to the nearest such cell of `start`'s cell (all false when `start` lies outside
/// the map or no cell is free).
pub fn reachable(
    map: &MapView<'_>,
    start: (f64, f64),
    radius_m: f64,
    unknown_is_obstacle: bool,
) -> Result<Vec<bool>> {
    if !(radius_m.is_finite() && radius_m >= 0.0) {
        return Err(Error::input("robot_radius", "a finite value ≥ 0 m", radius_m));
    }
    if !(start.0.is_finite() && start.1.is_finite()) {
        return Err(Error::input("start", "finite coordinates", format!("({}, {})", start.0, start.1)));
    }
    let (w, h) = (map.width, map.height);
    let free = inflate(map, radius_m, unknown_is_obstacle);
    Ok(match map.cell(start.0, start.1).and_then(|(i, j)| nearest_free(&free, w, h, i * w + j)) {
        Some(k) => component(&free, w, h, k),
        None => vec![false; w * h],
    })
}

/// 4-connected component of `free` containing `start` (as a mask); empty start = all false.
fn component(free: &[bool], w: usize, h: usize, start: usize) -> Vec<bool> {
    let mut seen = vec![false; w * h];
    if !free[start] {
        return seen;
    }
    let mut q = VecDeque::from([start]);
    seen[start] = true;
    while let Some(k) = q.pop_front() {
        let (i, j) = (k / w, k % w);
        let mut push = |kk: usize| {
            if free[kk] && !seen[kk] {
                seen[kk] = true;
                q.push_back(kk);
            }
        };
        if i > 0 {
            push(k - w);
        }
        if i + 1 < h {
            push(k + w);
        }
        if j > 0 {
            push(k - 1);
        }
        if j + 1 < w {
            push(k + 1);
        }
    }
    seen
}

/// The nearest cell of `free` to cell `k` (breadth-first over all cells).
fn nearest_free(free: &[bool], w: usize, h: usize, k: usize) -> Option<usize> {
    if free[k] {
        return Some(k);
    }
    let mut seen = vec![false; w * h];
    let mut q = VecDeque::from([k]);
    seen[k] = true;
    while let Some(c) = q.pop_front() {
        if free[c] {
            return Some(c);
        }
        let (i, j) = (c / w, c % w);
        for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
            let (ii, jj) = (i as i64 + di, j as i64 + dj);
            if ii >= 0 && jj >= 0 && (ii as usize) < h && (jj as usize) < w {
                let kk = ii as usize * w + jj as usize;
                if !seen[kk] {
                    seen[kk] = true;
                    q.push_back(kk);
                }
            }
        }
    }
    None
}

/// A boustrophedon cell: its first column and one free segment (lo, hi inclusive rows) per column.
#[derive(Debug, Clone)]
struct Cell {
    c0: usize,
    segs: Vec<(usize, usize)>,
}

fn decompose(free: &[bool], w: usize, h: usize) -> Vec<Cell> {
    let mut cells: Vec<Cell> = Vec::new();
    // (segment, cell id) of the previous column
    let mut prev: Vec<((usize, usize), usize)> = Vec::new();
    for j in 0..w {
        let mut segs = Vec::new();
        let mut i = 0;
        while i < h {
            if free[i * w + j] {
                let s = i;
                while i < h && free[i * w + j] {
                    i += 1;
                }
                segs.push((s, i - 1));
            } else {
                i += 1;
            }
        }
        let overlap = |a: (usize, usize), b: (usize, usize)| a.0 <= b.1 && b.0 <= a.1;
        let mut cur = Vec::with_capacity(segs.len());
        for &s in &segs {
            let ov: Vec<usize> = (0..prev.len()).filter(|&p| overlap(prev[p].0, s)).collect();
            let id = if ov.len() == 1 && segs.iter().filter(|&&t| overlap(prev[ov[0]].0, t)).count() == 1 {
                let id = prev[ov[0]].1;
                cells[id].segs.push(s);
                id
            } else {
                cells.push(Cell { c0: j, segs: vec![s] });
                cells.len() - 1
            };
            cur.push((s, id));
        }
        prev = cur;
    }
    cells
}

/// Breadth-first distances (8-connected, cost 1 / √2) over `free` from `src`: (dist, parent).
fn dijkstra8(free: &[bool], w: usize, h: usize, src: usize) -> (Vec<f64>, Vec<u32>) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let mut dist = vec![f64::INFINITY; w * h];
    let mut par = vec![u32::MAX; w * h];
    let mut heap = BinaryHeap::new();
    dist[src] = 0.0;
    heap.push(Reverse((0u64, src)));
    const SCALE: f64 = 1e6;
    while let Some(Reverse((dk, k))) = heap.pop() {
        let d = dk as f64 / SCALE;
        if d > dist[k] + 1e-9 {
            continue;
        }
        let (i, j) = ((k / w) as i64, (k % w) as i64);
        for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
            let (ii, jj) = (i + di, j + dj);
            if ii < 0 || jj < 0 || ii as usize >= h || jj as usize >= w {
                continue;
            }
            let kk = ii as usize * w + jj as usize;
            if !free[kk] {
                continue;
            }
            // no corner cutting
            if di != 0
                && dj != 0
                && !(free[(i + di) as usize * w + j as usize] && free[i as usize * w + (j + dj) as usize])
            {
                continue;
            }
            let nd = d + if di != 0 && dj != 0 { std::f64::consts::SQRT_2 } else { 1.0 };
            if nd + 1e-9 < dist[kk] {
                dist[kk] = nd;
                par[kk] = k as u32;
                heap.push(Reverse(((nd * SCALE) as u64, kk)));
            }
        }
    }
    (dist, par)
}

/// The straight line between two cells stays on `free` (every cell the segment between their
/// centres crosses).
fn line_free(free: &[bool], w: usize, a: usize, b: usize) -> bool {
    let (ai, aj) = ((a / w) as f64 + 0.5, (a % w) as f64 + 0.5);
    let (bi, bj) = ((b / w) as f64 + 0.5, (b % w) as f64 + 0.5);
    let steps = ((bi - ai).abs().max((bj - aj).abs()) * 4.0).ceil() as usize + 1;
    (0..=steps).all(|s| {
        let t = s as f64 / steps as f64;
        let (i, j) = (ai + (bi - ai) * t, aj + (bj - aj) * t);
        free[i as usize * w + j as usize]
    })
}

struct Walker<'a> {
    free: &'a [bool],
    w: usize,
    h: usize,
    path: Vec<usize>,
}

impl Walker<'_> {
    fn at(&self) -> usize {
        *self.path.last().expect("a path has its start")
    }
    /// Move to cell `b`: straight if free, else along a shortest grid path (its turning points).
    fn go(&mut self, b: usize) {
        let a = self.at();
        if a == b {
            return;
        }
        if line_free(self.free, self.w, a, b) {
            self.path.push(b);
            return;
        }
        let (dist, par) = dijkstra8(self.free, self.w, self.h, a);
        if !dist[b].is_finite() {
            return; // not reachable (cannot happen within one component)
        }
        let mut chain = vec![b];
        let mut k = b;
        while k != a {
            k = par[k] as usize;
            chain.push(k);
        }
        chain.reverse();
        // keep the cells where the straight line from the last kept one would leave the free space
        let mut last = a;
        for idx in 1..chain.len() {
            if idx + 1 == chain.len() || !line_free(self.free, self.w, last, chain[idx + 1]) {
                self.path.push(chain[idx]);
                last = chain[idx];
            }
        }
    }
}

/// Plan a bow-type coverage path over the free space of `map`.
pub fn plan(map: &MapView<'_>, params: &CoverageParams) -> Result<CoveragePlan> {
    if !(params.robot_radius_m.is_finite() && params.robot_radius_m >= 0.0) {
        return Err(Error::input("robot_radius_m", "a finite value ≥ 0 m", params.robot_radius_m));
    }
    if !params.lane_spacing_m.is_finite() {
        return Err(Error::input("lane_spacing_m", "a finite value", params.lane_spacing_m));
    }
    let (w, h) = (map.width, map.height);
    let free_all = inflate(map, params.robot_radius_m, params.unknown_is_obstacle);
    let start = match params.start {
        Some((x, y)) => {
            if !(x.is_finite() && y.is_finite()) {
                return Err(Error::input("start", "finite coordinates", format!("({x}, {y})")));
            }
            let (i, j) = map
                .cell(x, y)
                .ok_or_else(|| Error::input("start", "a point inside the map", format!("({x}, {y})")))?;
            nearest_free(&free_all, w, h, i * w + j)
        }
        None => largest_component_start(&free_all, w, h),
    }
    .ok_or_else(|| {
        Error::input("map", "free space wider than the robot (after inflation)", "no free cell")
    })?;
    let free = component(&free_all, w, h, start);
    let reachable_cells = free.iter().filter(|&&f| f).count();
    let cells = decompose(&free, w, h);
    let spacing =
        if params.lane_spacing_m > 0.0 { params.lane_spacing_m } else { 2.0 * params.robot_radius_m };
    let s_cells = ((spacing / map.resolution).floor() as usize).max(1);

    let mut walker = Walker { free: &free, w, h, path: vec![start] };
    let mut done = vec![false; cells.len()];
    // cells swept by the lanes so far (a band of the robot's radius each side of a lane): a cell
    // already inside it (a sliver beside a lane of its neighbour) is not visited
    let mut swept = vec![false; w * h];
    let rc = (params.robot_radius_m / map.resolution).floor() as usize;
    let is_swept = |cell: &Cell, swept: &[bool]| {
        cell.segs.iter().enumerate().all(|(o, &(lo, hi))| (lo..=hi).all(|i| swept[i * w + cell.c0 + o]))
    };
    while done.iter().any(|d| !d) {
        let (dist, _) = dijkstra8(&free, w, h, walker.at());
        // the best (cell, from the right?, from the top?)
        let mut best: Option<(f64, usize, bool, bool)> = None;
        for (c, cell) in cells.iter().enumerate() {
            if done[c] {
                continue;
            }
            let (first, last) = (cell.segs[0], *cell.segs.last().unwrap_or(&cell.segs[0]));
            let c1 = cell.c0 + cell.segs.len() - 1;
            for (right, top, k) in [
                (false, false, first.0 * w + cell.c0),
                (false, true, first.1 * w + cell.c0),
                (true, false, last.0 * w + c1),
                (true, true, last.1 * w + c1),
            ] {
                if dist[k] < best.map_or(f64::INFINITY, |b| b.0) {
                    best = Some((dist[k], c, right, top));
                }
            }
        }
        let Some((_, c, right, mut top)) = best else { break };
        done[c] = true;
        let cell = &cells[c];
        if is_swept(cell, &swept) {
            continue;
        }
        let ncol = cell.segs.len();
        let lanes = if ncol == 1 { 1 } else { (ncol - 1).div_ceil(s_cells) + 1 };
        for l in 0..lanes {
            let l = if right { lanes - 1 - l } else { l };
            let off =
                if lanes == 1 { (ncol - 1) / 2 } else { (l * (ncol - 1) + (lanes - 1) / 2) / (lanes - 1) };
            let (lo, hi) = cell.segs[off];
            let j = cell.c0 + off;
            let (a, b) = if top { (hi, lo) } else { (lo, hi) };
            walker.go(a * w + j);
            walker.go(b * w + j);
            top = !top;
            for i in lo..=hi {
                swept[i * w + j.saturating_sub(rc)..=i * w + (j + rc).min(w - 1)].fill(true);
            }
        }
    }
    let path = walker.path.iter().map(|&k| map.centre(k / w, k % w)).collect();
    Ok(CoveragePlan { path, cells: cells.len(), reachable_cells })
}

fn largest_component_start(free: &[bool], w: usize, h: usize) -> Option<usize> {
    let mut label = vec![u32::MAX; w * h];
    let (mut best, mut best_n) = (None, 0usize);
    // column-major scan: a component's first cell is its lowest x, then y
    for j in 0..w {
        for i in 0..h {
            let k = i * w + j;
            if free[k] && label[k] == u32::MAX {
                let comp = component(free, w, h, k);
                let mut n = 0;
                for (kk, &c) in comp.iter().enumerate() {
                    if c {
                        label[kk] = k as u32;
                        n += 1;
                    }
                }
                if n > best_n {
                    best_n = n;
                    best = Some(k);
                }
            }
        }
    }
    best
}

/// Scores of a coverage path (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverageMetrics {
    /// Known cells / all cells of the planning map, %.
    pub gor_pct: f64,
    /// Occupied cells of the planning map.
    pub opn: usize,
    /// Path length, m.
    pub cpl_m: f64,
    /// Share of the path length outside the truly reachable area, %.
    pub wcr_pct: f64,
    /// The path crosses a truly occupied cell or enters true free space cut off from the start.
    pub cp: bool,
    /// Path length over truly occupied cells, m.
    pub collision_m: f64,
    /// Share of the truly reachable area within the robot radius of the path, %.
    pub coverage_pct: f64,
    /// Truly reachable cells.
    pub true_reachable_cells: usize,
}

/// Score `path` (world waypoints) planned on `planning` against `truth` (same grid).
pub fn evaluate(
    path: &[(f64, f64)],
    planning: &MapView<'_>,
    truth: &MapView<'_>,
    robot_radius_m: f64,
    unknown_is_obstacle: bool,
) -> Result<CoverageMetrics> {
    if (planning.width, planning.height) != (truth.width, truth.height)
        || (planning.resolution - truth.resolution).abs() > 1e-9
        || (planning.origin_x - truth.origin_x).abs() > 1e-6
        || (planning.origin_y - truth.origin_y).abs() > 1e-6
    {
        return Err(Error::input(
            "truth",
            format!(
                "the planning map's grid ({}×{}, {} m, origin ({}, {}))",
                planning.height, planning.width, planning.resolution, planning.origin_x, planning.origin_y
            ),
            format!(
                "{}×{}, {} m, origin ({}, {})",
                truth.height, truth.width, truth.resolution, truth.origin_x, truth.origin_y
            ),
        ));
    }
    if path.is_empty() {
        return Err(Error::input("path", "at least one waypoint", 0));
    }
    if path.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return Err(Error::input("path", "finite waypoints", "a non-finite coordinate"));
    }
    let (w, h) = (truth.width, truth.height);
    let n = w * h;
    let known = planning.cells.iter().filter(|&&v| v >= 0).count();
    let opn = planning.cells.iter().filter(|&&v| is_occupied(v)).count();
    let cpl: f64 = path.windows(2).map(|p| (p[1].0 - p[0].0).hypot(p[1].1 - p[0].1)).sum();

    let reach = reachable(truth, path[0], robot_radius_m, unknown_is_obstacle)?;
    let start_cell = truth.cell(path[0].0, path[0].1).map(|(i, j)| i * w + j);
    // true free space (no inflation) connected to the start
    let raw_free: Vec<bool> =
        truth.cells.iter().map(|&v| is_free(v) || (v < 0 && !unknown_is_obstacle)).collect();
    let raw_reach = match start_cell.and_then(|k| nearest_free(&raw_free, w, h, k)) {
        Some(k) => component(&raw_free, w, h, k),
        None => vec![false; n],
    };

    // walk the path in steps of a quarter cell
    let step = truth.resolution / 4.0;
    let (mut outside, mut collision, mut total) = (0f64, 0f64, 0f64);
    let mut cp = false;
    let mut swept = vec![false; n];
    let mut visit = |x: f64, y: f64, len: f64| {
        total += len;
        match truth.cell(x, y) {
            Some((i, j)) => {
                let k = i * w + j;
                swept[k] = true;
                if !reach[k] {
                    outside += len;
                }
                if is_occupied(truth.cells[k]) {
                    collision += len;
                    cp = true;
                } else if !raw_reach[k] {
                    cp = true;
                }
            }
            None => {
                outside += len;
                cp = true;
            }
        }
    };
    if path.len() == 1 {
        visit(path[0].0, path[0].1, 0.0);
    }
    for p in path.windows(2) {
        let (dx, dy) = (p[1].0 - p[0].0, p[1].1 - p[0].1);
        let len = dx.hypot(dy);
        let m = ((len / step).ceil() as usize).max(1);
        for s in 0..m {
            let t = (s as f64 + 0.5) / m as f64;
            visit(p[0].0 + dx * t, p[0].1 + dy * t, len / m as f64);
        }
    }
    let d2 = distance_transform_sq(&swept, w, h);
    let r = robot_radius_m / truth.resolution + 0.5;
    let true_reachable = reach.iter().filter(|&&f| f).count();
    let covered = (0..n).filter(|&k| reach[k] && d2[k] <= r * r).count();
    Ok(CoverageMetrics {
        gor_pct: 100.0 * known as f64 / n as f64,
        opn,
        cpl_m: cpl,
        wcr_pct: if total > 0.0 { 100.0 * outside / total } else { 0.0 },
        cp,
        collision_m: collision,
        coverage_pct: if true_reachable > 0 { 100.0 * covered as f64 / true_reachable as f64 } else { 0.0 },
        true_reachable_cells: true_reachable,
    })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// A W × H room of free cells with a one-cell wall all around.
    fn room(w: usize, h: usize) -> Vec<i8> {
        let mut m = vec![0i8; w * h];
        for i in 0..h {
            for j in 0..w {
                if i == 0 || j == 0 || i == h - 1 || j == w - 1 {
                    m[i * w + j] = 100;
                }
            }
        }
        m
    }

    #[test]
    fn reachable_stops_at_a_gap_narrower_than_the_robot() {
        // 40 × 20 cells of 0.1 m, a wall at column 20 with a gap of rows 9–10 (0.2 m)
        let (w, h) = (40, 20);
        let mut m = room(w, h);
        for i in 0..h {
            if !(9..=10).contains(&i) {
                m[i * w + 20] = 100;
            }
        }
        let v = MapView::new(&m, w, h, 0.1, 0.0, 0.0).unwrap();
        // a point robot passes the gap, a robot of radius 0.15 m does not
        let thin = reachable(&v, (0.5, 0.5), 0.0, true).unwrap();
        assert!(thin[5 * w + 30]);
        let wide = reachable(&v, (0.5, 0.5), 0.15, true).unwrap();
        assert!(wide[5 * w + 5] && !wide[5 * w + 30]);
        // with radius r the centre keeps r + half a cell = 0.2 m from a wall cell's centre
        assert!(!wide[w + 5] && wide[2 * w + 5]);
        // a start outside the map reaches nothing; a bad radius is named
        assert!(reachable(&v, (-1.0, 0.5), 0.0, true).unwrap().iter().all(|&b| !b));
        assert!(reachable(&v, (0.5, 0.5), f64::NAN, true).unwrap_err().to_string().contains("robot_radius"));
    }

    #[test]
    fn edt_matches_brute_force() {
        let (w, h) = (13, 9);
        let seed: Vec<bool> = (0..w * h).map(|k| k % 17 == 3 || k == 50).collect();
        let d = distance_transform_sq(&seed, w, h);
        for k in 0..w * h {
            let (i, j) = ((k / w) as f64, (k % w) as f64);
            let want = (0..w * h)
                .filter(|&s| seed[s])
                .map(|s| ((s / w) as f64 - i).powi(2) + ((s % w) as f64 - j).powi(2))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d[k], want, "{k}");
        }
    }

    #[test]
    fn a_rectangle_room_is_covered_lane_by_lane() {
        // 0.1 m cells, room interior columns 1..=40, rows 1..=20; radius 0.2 m + half a cell keeps
        // the centre ≥ 3 cells from the walls: free columns 3..=38 (36), rows 3..=18 (16)
        let (w, h) = (42, 22);
        let m = room(w, h);
        let map = MapView::new(&m, w, h, 0.1, 0.0, 0.0).unwrap();
        let p = CoverageParams {
            robot_radius_m: 0.2,
            lane_spacing_m: 0.4,
            start: Some((0.35, 0.35)),
            ..Default::default()
        };
        let plan = plan(&map, &p).unwrap();
        assert_eq!(plan.cells, 1);
        assert_eq!(plan.reachable_cells, 36 * 16);
        // lanes ≤ 4 cells apart over 35 cells of width: 10 lanes of 15 cells (1.5 m), and steps
        // between them adding up to the 3.5 m width
        let m2 = evaluate(&plan.path, &map, &map, 0.2, true).unwrap();
        assert!((m2.cpl_m - (10.0 * 1.5 + 3.5)).abs() < 1e-9, "{}", m2.cpl_m);
        assert_eq!(m2.wcr_pct, 0.0);
        assert!(!m2.cp);
        assert_eq!(m2.coverage_pct, 100.0);
    }
}
