//! The persistent glass map: panes seen once are kept in the world frame, and every later beam
//! that crosses a known pane is labelled BEHIND_GLASS and moved onto it, from any angle.
//!
//! - **Cells.** A 2-D grid in the world's x–y plane (row 0 = lowest y, as the occupancy grid) holds
//!   a log-odds of "a pane stands here" and the height span (z min / max) of the pane points seen
//!   in it. A point the fused detection puts on a pane — a GLASS return, or a BEHIND_GLASS return
//!   moved onto the pane — adds `l_hit` to its cell when a single-frame cue saw it as glass (the map
//!   never learns from its own labels). A beam that meets a known pane — returning from beyond it,
//!   or from the pane itself — while no single-frame cue saw glass adds `l_miss` (< 0) to the met
//!   cell: a pane that turns out to be open space (an open door) or a wall (a false alarm put on
//!   it: most beams return from a wall, few from glass) decays. Log-odds are
//!   clamped to [`l_min`, `l_max`].
//! - **Panes.** The known cells (log-odds > `l_known`) are grouped into 8-connected components;
//!   each is fitted with straight segments (principal axis; a component whose cells lie farther
//!   than `pane_tolerance_m` from its segment is split at its median along the axis, so curved
//!   glass becomes a chain of segments). A pane carries its segment, its height span and its
//!   confidence (the mean probability of its cells).
//! - **Labelling.** Each column of a frame is a vertical fan of beams with one horizontal direction.
//!   Its ray from the sensor's position is intersected with every pane segment; a return whose
//!   horizontal distance lies more than `margin_m` beyond the nearest crossing, and whose beam
//!   crosses it inside the pane's height span (± `z_margin_m`), is BEHIND_GLASS with the pane's
//!   confidence, its range moved to the crossing; a return within `margin_m` of the crossing is on
//!   the pane (GLASS).
//! - **Following.** A pane's own returns are seen where the pane shows itself (near the normal's
//!   foot, where its faint echo wins), rarely across its whole width. In each frame a known pane is
//!   followed along its line, past its fitted ends, up to `extend_m`: through the columns whose
//!   returns lie beyond the line (through glass) and at most as bright as those seen through the
//!   pane in the same ring (`open_ratio`: what lies past a frameless edge reads brighter, as no
//!   pane dims it), across short stretches of returns on the line (mullions, frames, up to
//!   `max_frame_m`), and no farther than a longer stretch (a wall) or a column that reads open.
//!   The followed part labels this frame only (its returns on the line stay OPAQUE: frames); the
//!   map's cells still learn from the single-frame cues alone. A pane also goes on above and
//!   below the heights its returns were seen at, ring by ring in each column that sees through
//!   it, while the next ring still returns from beyond its line, up to `grow_z_m`: a return on the
//!   line (a transom, a frame, a sill) or before it ends it. Only panes that a precise cue saw
//!   are followed (the pipeline's `map_follows`): a depth edge a cue took for glass is not carried
//!   along a wall.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::detect::Detection;
use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::labels::Label;

/// Parameters of the glass map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Cell size, m.
    pub resolution: f64,
    /// Side of the square mapped area around the first pose, m.
    pub size_m: f64,
    /// Log-odds added to a cell per pane point seen in it.
    pub l_hit: f32,
    /// Log-odds added to a cell per beam that crossed it with no cue seeing glass (< 0).
    pub l_miss: f32,
    /// Clamp bounds.
    pub l_min: f32,
    pub l_max: f32,
    /// A cell is part of a known pane above this log-odds.
    pub l_known: f32,
    /// Fewest cells of a pane.
    pub min_cells: usize,
    /// Largest distance of a pane's cells from its fitted segment before it is split, m.
    pub pane_tolerance_m: f64,
    /// A return this far beyond (before) the crossing is behind (on) the pane, m.
    pub margin_m: f64,
    /// Height tolerance around a pane's span, m.
    pub z_margin_m: f64,
    /// How far a known pane is followed along its line in each frame, m (0: not at all): a pane
    /// goes on, past where its own returns were seen, while the beams that cross its line return
    /// from beyond it.
    pub extend_m: f64,
    /// The longest stretch of returns on the pane's line (a mullion, a frame) the following
    /// crosses, m; a longer one (a wall) ends the pane.
    pub max_frame_m: f64,
    /// How far a known pane is followed up and down past the heights its returns were seen at,
    /// m (0: not at all), ring by ring in each column that sees through it.
    pub grow_z_m: f64,
    /// Returns beyond the line this many times brighter than those seen through the pane (ring by
    /// ring, this frame) are not behind glass: the pane has ended in open space (0: no test). A
    /// pane passes a share of the pulse each way (≈ 0.3–0.55 round trip), so what lies behind it
    /// reads darker than the same surface seen past its edge.
    pub open_ratio: f32,
    /// Pane points farther from the sensor than this teach the map nothing, m: the single-frame
    /// cues see glass up close (the pane's own returns come from within a few metres, and a
    /// through-glass span is corrected between ends that far ranges blur).
    pub max_hit_range_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            resolution: 0.1,
            size_m: 100.0,
            l_hit: 0.4,
            l_miss: -0.15,
            l_min: -1.0,
            l_max: 6.0,
            l_known: 1.5,
            min_cells: 3,
            pane_tolerance_m: 0.1,
            margin_m: 0.15,
            z_margin_m: 0.25,
            extend_m: 1.5,
            max_frame_m: 0.3,
            grow_z_m: 1.0,
            open_ratio: 1.5,
            max_hit_range_m: 8.0,
        }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        let pos = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::input(what, "a finite value > 0", v))
            }
        };
        pos(self.resolution, "glass map resolution")?;
        pos(self.size_m, "glass map size_m")?;
        pos(self.pane_tolerance_m, "glass map pane_tolerance_m")?;
        pos(self.margin_m, "glass map margin_m")?;
        pos(self.max_hit_range_m, "glass map max_hit_range_m")?;
        for (v, what) in [
            (self.extend_m, "glass map extend_m"),
            (self.max_frame_m, "glass map max_frame_m"),
            (self.grow_z_m, "glass map grow_z_m"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::input(what, "a finite value ≥ 0 m", v));
            }
        }
        if !(self.open_ratio.is_finite() && (self.open_ratio == 0.0 || self.open_ratio > 1.0)) {
            return Err(Error::input(
                "glass map open_ratio",
                "0 (no test) or a finite value > 1",
                self.open_ratio,
            ));
        }
        if !(self.z_margin_m.is_finite() && self.z_margin_m >= 0.0) {
            return Err(Error::input("glass map z_margin_m", "a finite value ≥ 0", self.z_margin_m));
        }
        if !(self.l_hit > 0.0 && self.l_miss <= 0.0 && self.l_min < 0.0 && self.l_max > self.l_known) {
            return Err(Error::input(
                "glass map log-odds",
                "l_hit > 0, l_miss ≤ 0, l_min < 0, l_max > l_known",
                format!("{} {} {} {} {}", self.l_hit, self.l_miss, self.l_min, self.l_max, self.l_known),
            ));
        }
        let cells = (self.size_m / self.resolution).ceil();
        if cells > 20_000.0 {
            return Err(Error::input("glass map size_m / resolution", "at most 20000 cells a side", cells));
        }
        Ok(())
    }
}

/// A fitted pane: a vertical segment in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pane {
    /// Ends of the segment (world x, y), m.
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// Height span of the pane points, m (world z).
    pub z_min: f64,
    pub z_max: f64,
    /// Cells of the pane.
    pub cells: usize,
    /// Mean probability of its cells.
    pub confidence: f32,
    /// Whether a cue that may carry panes past their seen part (see [`GlassMap::observe`]) saw
    /// any of its points; only such panes are followed.
    pub followable: bool,
}

/// Per-point result of labelling a frame against the map.
#[derive(Debug, Clone)]
pub struct MapCue {
    /// The detection (GLASS / BEHIND_GLASS from known panes, OPAQUE elsewhere).
    pub detection: Detection,
    /// The pane cell each GLASS / BEHIND_GLASS point's beam met (index into the map's cells), else
    /// `u32::MAX`.
    pub crossed: Vec<u32>,
}

/// The persistent glass map.
#[derive(Debug, Clone)]
pub struct GlassMap {
    pub config: Config,
    /// World x, y of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
    pub width: usize,
    pub height: usize,
    /// Log-odds per cell, row-major.
    pub log_odds: Vec<f32>,
    z_lo: Vec<f32>,
    z_hi: Vec<f32>,
    /// Sum of the x, y offsets (from the cell's centre) of the pane points seen in each cell, and
    /// their count: the panes are fitted through these means, finer than the cells.
    sum_dx: Vec<f32>,
    sum_dy: Vec<f32>,
    hits: Vec<u32>,
    /// Hits from points a followable cue saw, per cell.
    follow_hits: Vec<u32>,
    /// Cells that ever had a hit (the only ones that can be part of a pane).
    touched: Vec<u32>,
    panes: Vec<Pane>,
}

impl GlassMap {
    /// An empty map centred on (cx, cy).
    pub fn new(config: Config, cx: f64, cy: f64) -> Result<GlassMap> {
        config.validate()?;
        let side = (config.size_m / config.resolution).ceil() as usize;
        let half = side as f64 * config.resolution / 2.0;
        Ok(GlassMap {
            origin: [cx - half, cy - half],
            width: side,
            height: side,
            log_odds: vec![0.0; side * side],
            z_lo: vec![f32::INFINITY; side * side],
            z_hi: vec![f32::NEG_INFINITY; side * side],
            sum_dx: vec![0.0; side * side],
            sum_dy: vec![0.0; side * side],
            hits: vec![0; side * side],
            follow_hits: vec![0; side * side],
            touched: Vec::new(),
            panes: Vec::new(),
            config,
        })
    }

    /// The fitted panes (refitted by [`GlassMap::observe`]).
    pub fn panes(&self) -> &[Pane] {
        &self.panes
    }

    /// Probability per cell, row-major (0.5 where nothing was seen).
    pub fn probability(&self) -> Vec<f32> {
        self.log_odds.iter().map(|&l| 1.0 / (1.0 + (-l).exp())).collect()
    }

    fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let j = ((x - self.origin[0]) / self.config.resolution).floor();
        let i = ((y - self.origin[1]) / self.config.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.height && (j as usize) < self.width)
            .then(|| i as usize * self.width + j as usize)
    }

    /// The cell of the 3 × 3 around (x, y) with the highest log-odds (the pane's own cell where the
    /// crossing falls on a cell border).
    fn pane_cell_near(&self, x: f64, y: f64) -> Option<usize> {
        let r = self.config.resolution;
        let mut best: Option<usize> = None;
        for di in [-1.0, 0.0, 1.0] {
            for dj in [-1.0, 0.0, 1.0] {
                if let Some(k) = self.cell_of(x + dj * r, y + di * r) {
                    if best.is_none_or(|b| self.log_odds[k] > self.log_odds[b]) {
                        best = Some(k);
                    }
                }
            }
        }
        best
    }

    fn centre(&self, k: usize) -> [f64; 2] {
        let r = self.config.resolution;
        [
            self.origin[0] + ((k % self.width) as f64 + 0.5) * r,
            self.origin[1] + ((k / self.width) as f64 + 0.5) * r,
        ]
    }

    /// Label the returns of `frame` (layer 0) seen from `pose` against the known panes.
    pub fn label(&self, frame: &Frame, pose: &Pose) -> MapCue {
        let n = frame.layer_len();
        let (rings, cols) = (frame.rings, frame.columns);
        let mut d = Detection::unlabelled(frame);
        let mut crossed = vec![u32::MAX; n];
        if self.panes.is_empty() {
            return MapCue { detection: d, crossed };
        }
        let o = pose.translation.vector;
        let (margin, zm) = (self.config.margin_m, self.config.z_margin_m);
        let dirs = column_dirs(frame, pose);
        let bearings = Bearings::new(&dirs);
        let reach = reaches(frame, pose);
        let panes = self.followed(frame, pose, &dirs, &bearings, &reach);
        // each column's nearest pane crossing along its ray
        let mut best = vec![(f64::INFINITY, usize::MAX); cols];
        let mut toward = Vec::new();
        for (k, p) in panes.iter().enumerate() {
            bearings.toward([o.x, o.y], p.a, p.b, &mut toward);
            for &c in &toward {
                let Some((dx, dy)) = dirs[c as usize] else { continue };
                if let Some(t) = ray_segment(o.x, o.y, dx, dy, p.a, p.b) {
                    if t < best[c as usize].0 {
                        best[c as usize] = (t, k);
                    }
                }
            }
        }
        for (c, dir) in dirs.iter().enumerate() {
            let Some((dx, dy)) = *dir else { continue };
            let (t, k) = best[c];
            if k == usize::MAX {
                continue;
            }
            let pane = &panes[k];
            // a return on the line is the pane's own where its returns were seen, a frame where the
            // pane was only followed
            let seen = &self.panes[k];
            let own = ray_segment(o.x, o.y, dx, dy, seen.a, seen.b).is_some();
            let cell = self.pane_cell_near(o.x + t * dx, o.y + t * dy).map_or(u32::MAX, |k| k as u32);
            let behind = |d: &mut Detection, crossed: &mut [u32], i: usize, s: f64| {
                d.glass_prob[i] = pane.confidence;
                crossed[i] = cell;
                d.labels[i] = Label::BehindGlass as u8;
                d.reconstructed[i] = true;
                let sf = s as f32;
                d.range[i] *= sf;
                d.x[i] *= sf;
                d.y[i] *= sf;
                d.z[i] *= sf;
            };
            // the rings through the pane's height span, lowest and highest
            let band = (pane.z_min - zm, pane.z_max + zm);
            let (mut lo, mut hi) = (usize::MAX, 0usize);
            for r in 0..rings {
                let i = r * cols + c;
                let Some((at, s)) = place(&reach, i, t, o.z, band, margin) else { continue };
                if at == Place::On {
                    if own {
                        d.glass_prob[i] = pane.confidence;
                        crossed[i] = cell;
                        d.labels[i] = Label::Glass as u8;
                    }
                    continue;
                }
                behind(&mut d, &mut crossed, i, s);
                (lo, hi) = (lo.min(r), hi.max(r));
            }
            // the pane goes on above and below the heights its returns were seen at while the
            // column's next rings still return from beyond its line, up to `grow_z_m`; a return on
            // the line (a transom, a frame, a sill) or before it ends it
            if lo != usize::MAX && self.config.grow_z_m > 0.0 {
                let g = self.config.grow_z_m;
                let grown = (pane.z_min - g - zm, pane.z_max + g + zm);
                for order in [&mut (hi + 1..rings) as &mut dyn Iterator<Item = usize>, &mut (0..lo).rev()] {
                    for r in order {
                        let i = r * cols + c;
                        if !reach[i].hd.is_finite() {
                            continue; // no return: says nothing
                        }
                        match place(&reach, i, t, o.z, grown, margin) {
                            Some((Place::Beyond, s)) => behind(&mut d, &mut crossed, i, s),
                            _ => break,
                        }
                    }
                }
            }
        }
        MapCue { detection: d, crossed }
    }

    /// Update the map from a frame's fused detection seen from `pose`: pane points that a
    /// single-frame cue saw as glass (`cue_glass[i]`) add `l_hit`, beams that crossed a known pane
    /// (`cue.crossed`) with no single-frame cue seeing glass add `l_miss`; then the panes are
    /// refitted. A pane is followed along its line ([`Config::extend_m`]) once one of its points
    /// was seen by a cue that may carry it there (`follow_glass[i]`: a cue precise enough that a
    /// pane it reports is a pane, not a depth edge).
    pub fn observe(
        &mut self,
        fused: &Detection,
        pose: &Pose,
        cue: Option<&MapCue>,
        cue_glass: &[bool],
        follow_glass: &[bool],
    ) {
        let cfg = self.config.clone();
        for i in 0..fused.labels.len() {
            let l = fused.labels[i];
            let on_pane =
                l == Label::Glass as u8 || (l == Label::BehindGlass as u8 && fused.reconstructed[i]);
            // the map learns from the single-frame cues only, never from its own labels (a pane
            // put on a wall by a false alarm would otherwise feed itself with the wall's returns)
            let seen = cue_glass.get(i).copied().unwrap_or(false);
            let near = (fused.range[i] as f64) <= cfg.max_hit_range_m; // false for NaN
            if !on_pane || !seen || !near {
                continue;
            }
            let wp = pose * nalgebra::Point3::new(fused.x[i] as f64, fused.y[i] as f64, fused.z[i] as f64);
            let Some(k) = self.cell_of(wp.x, wp.y) else { continue };
            if self.z_lo[k] == f32::INFINITY {
                self.touched.push(k as u32);
            }
            self.log_odds[k] = (self.log_odds[k] + cfg.l_hit).min(cfg.l_max);
            let c = self.centre(k);
            self.sum_dx[k] += (wp.x - c[0]) as f32;
            self.sum_dy[k] += (wp.y - c[1]) as f32;
            self.hits[k] += 1;
            self.follow_hits[k] += follow_glass.get(i).copied().unwrap_or(false) as u32;
            self.z_lo[k] = self.z_lo[k].min(wp.z as f32);
            self.z_hi[k] = self.z_hi[k].max(wp.z as f32);
        }
        if let Some(cue) = cue {
            for (i, &k) in cue.crossed.iter().enumerate() {
                if k != u32::MAX && !cue_glass.get(i).copied().unwrap_or(false) {
                    let k = k as usize;
                    self.log_odds[k] = (self.log_odds[k] + cfg.l_miss).max(cfg.l_min);
                }
            }
        }
        self.refit();
    }

    /// Group the known cells into panes and fit their segments.
    fn refit(&mut self) {
        let known: Vec<usize> = self
            .touched
            .iter()
            .map(|&k| k as usize)
            .filter(|&k| self.log_odds[k] > self.config.l_known)
            .collect();
        let index: HashMap<usize, usize> = known.iter().enumerate().map(|(n, &k)| (k, n)).collect();
        let mut seen = vec![false; known.len()];
        let mut panes = Vec::new();
        let w = self.width as i64;
        for s in 0..known.len() {
            if seen[s] {
                continue;
            }
            seen[s] = true;
            let mut comp = vec![known[s]];
            let mut q = 0;
            while q < comp.len() {
                let k = comp[q] as i64;
                q += 1;
                let (i, j) = (k / w, k % w);
                for di in -1..=1i64 {
                    for dj in -1..=1i64 {
                        let (ni, nj) = (i + di, j + dj);
                        if ni < 0 || nj < 0 || ni >= self.height as i64 || nj >= w {
                            continue;
                        }
                        if let Some(&m) = index.get(&((ni * w + nj) as usize)) {
                            if !seen[m] {
                                seen[m] = true;
                                comp.push(known[m]);
                            }
                        }
                    }
                }
            }
            self.fit(&comp, 0, &mut panes);
        }
        self.panes = panes;
    }

    fn fit(&self, cells: &[usize], depth: usize, out: &mut Vec<Pane>) {
        if cells.len() < self.config.min_cells {
            return;
        }
        let pts: Vec<[f64; 2]> = cells
            .iter()
            .map(|&k| {
                let (c, n) = (self.centre(k), self.hits[k].max(1) as f64);
                [c[0] + self.sum_dx[k] as f64 / n, c[1] + self.sum_dy[k] as f64 / n]
            })
            .collect();
        let n = pts.len() as f64;
        let (mx, my) = (pts.iter().map(|p| p[0]).sum::<f64>() / n, pts.iter().map(|p| p[1]).sum::<f64>() / n);
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for p in &pts {
            let (dx, dy) = (p[0] - mx, p[1] - my);
            sxx += dx * dx;
            sxy += dx * dy;
            syy += dy * dy;
        }
        let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let (ux, uy) = (theta.cos(), theta.sin());
        let along: Vec<f64> = pts.iter().map(|p| (p[0] - mx) * ux + (p[1] - my) * uy).collect();
        let off = pts.iter().map(|p| (-(p[0] - mx) * uy + (p[1] - my) * ux).abs()).fold(0.0, f64::max);
        if off > self.config.pane_tolerance_m && depth < 6 && cells.len() >= 2 * self.config.min_cells {
            let mut sorted = along.clone();
            sorted.sort_by(f64::total_cmp);
            let mid = sorted[sorted.len() / 2];
            let lo: Vec<usize> =
                cells.iter().zip(&along).filter(|(_, &t)| t < mid).map(|(&k, _)| k).collect();
            let hi: Vec<usize> =
                cells.iter().zip(&along).filter(|(_, &t)| t >= mid).map(|(&k, _)| k).collect();
            if !lo.is_empty() && !hi.is_empty() {
                self.fit(&lo, depth + 1, out);
                self.fit(&hi, depth + 1, out);
                return;
            }
        }
        let half = self.config.resolution / 2.0;
        let t0 = along.iter().copied().fold(f64::INFINITY, f64::min) - half;
        let t1 = along.iter().copied().fold(f64::NEG_INFINITY, f64::max) + half;
        let z_min = cells.iter().map(|&k| self.z_lo[k]).fold(f32::INFINITY, f32::min) as f64;
        let z_max = cells.iter().map(|&k| self.z_hi[k]).fold(f32::NEG_INFINITY, f32::max) as f64;
        let conf =
            cells.iter().map(|&k| 1.0 / (1.0 + (-self.log_odds[k]).exp())).sum::<f32>() / cells.len() as f32;
        out.push(Pane {
            a: [mx + t0 * ux, my + t0 * uy],
            b: [mx + t1 * ux, my + t1 * uy],
            z_min,
            z_max,
            cells: cells.len(),
            confidence: conf,
            followable: cells.iter().any(|&k| self.follow_hits[k] > 0),
        });
    }
}

impl GlassMap {
    /// The known panes followed along their lines in this frame (see [`Config::extend_m`]): from
    /// each end outwards, the columns whose ray crosses the line there are taken in order; a column
    /// whose returns (inside the pane's height span) mostly lie beyond the line carries the pane
    /// on to it, returns on the line (a mullion, a frame) are crossed for up to
    /// [`Config::max_frame_m`], and a longer stretch of them (a wall), or `extend_m`, ends it.
    fn followed(
        &self,
        frame: &Frame,
        pose: &Pose,
        dirs: &[Option<(f64, f64)>],
        bearings: &Bearings,
        reach: &[Reach],
    ) -> Vec<Pane> {
        let cfg = &self.config;
        let o = pose.translation.vector;
        if cfg.extend_m <= 0.0 {
            return self.panes.clone();
        }
        let mut out = Vec::with_capacity(self.panes.len());
        let mut ends: [Vec<(f64, Place)>; 2] = [Vec::new(), Vec::new()];
        let (mut toward, mut past_b) = (Vec::new(), Vec::new());
        for p in &self.panes {
            let (ex, ey) = (p.b[0] - p.a[0], p.b[1] - p.a[1]);
            let len = (ex * ex + ey * ey).sqrt();
            if len < 1e-9 || !p.followable {
                out.push(p.clone());
                continue;
            }
            let band = (p.z_min - cfg.z_margin_m, p.z_max + cfg.z_margin_m);
            let (ux, uy) = (ex / len, ey / len);
            for e in ends.iter_mut() {
                e.clear();
            }
            // per ring, the mean intensity of the returns seen through the pane in this frame
            let mut through = vec![(0.0f64, 0usize); frame.rings];
            if cfg.open_ratio > 0.0 {
                bearings.toward([o.x, o.y], p.a, p.b, &mut toward);
                for &c in &toward {
                    let c = c as usize;
                    let Some((dx, dy)) = dirs[c] else { continue };
                    let Some(t) = ray_segment(o.x, o.y, dx, dy, p.a, p.b) else { continue };
                    for (r, acc) in through.iter_mut().enumerate() {
                        let i = r * frame.columns + c;
                        if frame.range[i].is_finite()
                            && matches!(place(reach, i, t, o.z, band, cfg.margin_m), Some((Place::Beyond, _)))
                        {
                            acc.0 += frame.intensity[i] as f64;
                            acc.1 += 1;
                        }
                    }
                }
            }
            // the columns toward the two stretches of line past the ends
            let (ea, eb) = (cfg.extend_m * ux, cfg.extend_m * uy);
            bearings.toward([o.x, o.y], [p.a[0] - ea, p.a[1] - eb], p.a, &mut toward);
            bearings.toward([o.x, o.y], p.b, [p.b[0] + ea, p.b[1] + eb], &mut past_b);
            toward.extend_from_slice(&past_b);
            for &c in &toward {
                let c = c as usize;
                let Some((dx, dy)) = dirs[c] else { continue };
                // crossing of the column's ray with the pane's line: o + t·d = a + s·u
                let den = dx * uy - dy * ux;
                if den.abs() < 1e-9 {
                    continue;
                }
                let (ax, ay) = (p.a[0] - o.x, p.a[1] - o.y);
                let t = (ax * uy - ay * ux) / den;
                let s = (ax * dy - ay * dx) / den;
                if t <= 1e-6 || (s >= 0.0 && s <= len) || s < -cfg.extend_m || s > len + cfg.extend_m {
                    continue;
                }
                let (side, out_m) = if s < 0.0 { (0, -s) } else { (1, s - len) };
                let (mut beyond, mut on, mut open) = (0usize, 0usize, 0usize);
                for (r, &(sum, n)) in through.iter().enumerate() {
                    let i = r * frame.columns + c;
                    if !frame.range[i].is_finite() {
                        continue;
                    }
                    match place(reach, i, t, o.z, band, cfg.margin_m) {
                        // with the test on, a ring with nothing seen through the pane says nothing
                        Some((Place::Beyond, _)) if cfg.open_ratio > 0.0 && n == 0 => {}
                        Some((Place::Beyond, _)) => {
                            let bright = cfg.open_ratio > 0.0
                                && frame.intensity[i] as f64
                                    > cfg.open_ratio as f64 * (sum / n as f64).max(1.0);
                            if bright {
                                open += 1;
                            } else {
                                beyond += 1;
                            }
                        }
                        Some((Place::On, _)) => on += 1,
                        None => {}
                    }
                }
                // a column that is neither through glass nor on the line ends the pane like a wall
                if beyond > on + open {
                    ends[side].push((out_m, Place::Beyond));
                } else if on + open > 0 {
                    ends[side].push((out_m, Place::On));
                }
            }
            let mut reach = [0.0f64; 2];
            for (e, reach) in ends.iter_mut().zip(reach.iter_mut()) {
                e.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut frame_from: Option<f64> = None;
                for &(m, what) in e.iter() {
                    match what {
                        Place::Beyond => {
                            *reach = m;
                            frame_from = None;
                        }
                        Place::On => {
                            let from = *frame_from.get_or_insert(m);
                            if m - from > cfg.max_frame_m {
                                break;
                            }
                        }
                    }
                }
            }
            out.push(Pane {
                a: [p.a[0] - ux * reach[0], p.a[1] - uy * reach[0]],
                b: [p.b[0] + ux * reach[1], p.b[1] + uy * reach[1]],
                ..p.clone()
            });
        }
        out
    }
}

/// The frame's columns sorted by the world bearing of their rays: the columns whose rays can meet a
/// segment are those whose bearing lies in the arc the segment spans, found by two binary searches
/// instead of a test of every column.
struct Bearings {
    angle: Vec<f64>,
    column: Vec<u32>,
}

impl Bearings {
    fn new(dirs: &[Option<(f64, f64)>]) -> Bearings {
        let mut v: Vec<(f64, u32)> =
            dirs.iter().enumerate().filter_map(|(c, d)| d.map(|(x, y)| (y.atan2(x), c as u32))).collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        Bearings { angle: v.iter().map(|x| x.0).collect(), column: v.iter().map(|x| x.1).collect() }
    }

    /// The columns whose bearing from `o` lies in the arc spanned by the segment `p`–`q` (the
    /// shorter one: a segment not through `o` spans less than a half turn), into `out`.
    fn toward(&self, o: [f64; 2], p: [f64; 2], q: [f64; 2], out: &mut Vec<u32>) {
        use std::f64::consts::{PI, TAU};
        out.clear();
        let a = (p[1] - o[1]).atan2(p[0] - o[0]);
        let mut d = (q[1] - o[1]).atan2(q[0] - o[0]) - a;
        if d > PI {
            d -= TAU;
        } else if d < -PI {
            d += TAU;
        }
        // a hair wider than the arc: the exact test of each ray follows
        let pad = 1e-9;
        let (lo, hi) = if d >= 0.0 { (a - pad, a + d + pad) } else { (a + d - pad, a + pad) };
        let mut take = |lo: f64, hi: f64| {
            let i = self.angle.partition_point(|&x| x < lo);
            let j = self.angle.partition_point(|&x| x <= hi);
            out.extend_from_slice(&self.column[i..j.max(i)]);
        };
        if lo < -PI {
            take(lo + TAU, PI);
            take(-PI, hi);
        } else if hi > PI {
            take(lo, PI);
            take(-PI, hi - TAU);
        } else {
            take(lo, hi);
        }
    }
}

/// Where a return lies against a pane its beam crosses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    /// On the pane (within the margin of the crossing).
    On,
    /// Beyond it: the beam went through.
    Beyond,
}

/// The place of return `i` against a pane whose line its column's horizontal ray crosses at
/// horizontal distance `t` from the sensor at height `oz`, from the return's [`Reach`]; and the
/// share of the beam before the crossing. `None` for no return, a return before the pane, or a beam
/// crossing the line outside the heights `band` (min, max).
fn place(reach: &[Reach], i: usize, t: f64, oz: f64, band: (f64, f64), margin: f64) -> Option<(Place, f64)> {
    let Reach { hd, z } = reach[i];
    let hd = hd as f64;
    if !(hd >= t - margin && hd > 0.0) {
        return None; // no return, or the return lies before the pane
    }
    let s = t / hd; // share of the beam before the crossing
    let zc = oz + s * (z as f64 - oz);
    if zc < band.0 || zc > band.1 {
        return None; // passes above or below the pane
    }
    Some((if hd <= t + margin { Place::On } else { Place::Beyond }, s))
}

/// Where a return lies in the world: its horizontal distance from the sensor (NaN for no return)
/// and its height.
#[derive(Debug, Clone, Copy)]
struct Reach {
    hd: f32,
    z: f32,
}

/// The [`Reach`] of every return of layer 0 of `frame` seen from `pose`.
fn reaches(frame: &Frame, pose: &Pose) -> Vec<Reach> {
    let o = pose.translation.vector;
    (0..frame.layer_len())
        .map(|i| {
            if !frame.range[i].is_finite() {
                return Reach { hd: f32::NAN, z: f32::NAN };
            }
            let wp = pose * nalgebra::Point3::new(frame.x[i] as f64, frame.y[i] as f64, frame.z[i] as f64);
            let (hx, hy) = (wp.x - o.x, wp.y - o.y);
            Reach { hd: (hx * hx + hy * hy).sqrt() as f32, z: wp.z as f32 }
        })
        .collect()
}

/// Each column's horizontal direction in the world (unit; from its azimuth, every ring of a column
/// shares it), `None` for a column looking straight up or down.
fn column_dirs(frame: &Frame, pose: &Pose) -> Vec<Option<(f64, f64)>> {
    frame
        .azimuth_deg
        .iter()
        .map(|&a| {
            let az = (a as f64).to_radians();
            let w = pose.rotation * nalgebra::Vector3::new(az.cos(), az.sin(), 0.0);
            let h = (w.x * w.x + w.y * w.y).sqrt();
            (h >= 1e-9).then(|| (w.x / h, w.y / h))
        })
        .collect()
}

/// Distance along the ray (ox, oy) + t·(dx, dy), t > 0, to the segment a–b, if it crosses it.
fn ray_segment(ox: f64, oy: f64, dx: f64, dy: f64, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let den = dx * ey - dy * ex;
    if den.abs() < 1e-12 {
        return None; // parallel
    }
    let (ax, ay) = (a[0] - ox, a[1] - oy);
    let t = (ax * ey - ay * ex) / den;
    let u = (ax * dy - ay * dx) / den;
    (t > 1e-6 && (0.0..=1.0).contains(&u)).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-ring frame looking along +x from the origin, columns at the given azimuths, every
    /// return at `range`.
    fn fan(az: &[f32], range: f32) -> Frame {
        Frame::from_ranges(vec![range; az.len()], az.to_vec(), vec![0.0]).unwrap()
    }

    fn pane_points(map: &mut GlassMap, x: f32, n: usize) {
        // a GLASS detection of points on the plane x = `x`, y in [-1, 1], seen from the origin
        let az: Vec<f32> =
            (0..n).map(|k| (-1.0f32 + 2.0 * k as f32 / (n - 1) as f32).atan2(x).to_degrees()).collect();
        let f = fan(&az, 1.0);
        let mut d = map.label(&f, &Pose::identity()).detection;
        for (c, a) in az.iter().enumerate() {
            let r = x / a.to_radians().cos();
            d.range[c] = r;
            d.x[c] = x;
            d.y[c] = r * a.to_radians().sin();
            d.labels[c] = Label::Glass as u8;
        }
        for _ in 0..8 {
            map.observe(
                &d,
                &Pose::identity(),
                None,
                &vec![true; d.labels.len()],
                &vec![true; d.labels.len()],
            );
        }
    }

    #[test]
    fn a_pane_seen_once_labels_later_beams_from_any_angle() {
        let mut map = GlassMap::new(Config::default(), 0.0, 0.0).unwrap();
        pane_points(&mut map, 2.0, 41);
        assert_eq!(map.panes().len(), 1);
        let p = &map.panes()[0];
        // the fitted segment lies on x = 2 (through the mean of the points of each cell)
        assert!((p.a[0] - 2.0).abs() < 1e-3 && (p.b[0] - 2.0).abs() < 1e-3, "{p:?}");
        assert!(p.a[1].min(p.b[1]) < -0.9 && p.a[1].max(p.b[1]) > 0.9);
        // a later beam at 20° to the normal, returning from 5 m away, crosses the pane
        let f = fan(&[20.0, 80.0], 5.0);
        let cue = map.label(&f, &Pose::identity());
        assert_eq!(cue.detection.labels, [Label::BehindGlass as u8, Label::Opaque as u8]);
        // moved onto the crossing: horizontal distance to x = 2 along the beam
        let want = 2.0 / 20f64.to_radians().cos();
        assert!((cue.detection.range[0] as f64 - want).abs() < 1e-3, "{} vs {want}", cue.detection.range[0]);
        assert!(cue.detection.reconstructed[0] && cue.crossed[0] != u32::MAX);
        // a return in front of the pane is left alone
        let near = map.label(&fan(&[0.0], 1.0), &Pose::identity());
        assert_eq!(near.detection.labels, [Label::Opaque as u8]);
    }

    /// A one-ring frame from the origin whose column k meets the line x = 2 at y = `ys[k]`, with
    /// its return at `(x, intensity)` of `ret(y)`.
    fn across(ys: &[f64], ret: impl Fn(f64) -> (f64, f32)) -> Frame {
        let az: Vec<f32> = ys.iter().map(|y| y.atan2(2.0).to_degrees() as f32).collect();
        let mut f = fan(&az, 1.0);
        for (k, &y) in ys.iter().enumerate() {
            let (x, it) = ret(y);
            f.range[k] = (x * (1.0 + (y / 2.0).powi(2)).sqrt()) as f32;
            f.intensity[k] = it;
        }
        f.compute_xyz();
        f
    }

    #[test]
    fn a_pane_is_followed_along_its_line_to_its_frame_or_open_space() {
        let mut map = GlassMap::new(Config::default(), 0.0, 0.0).unwrap();
        pane_points(&mut map, 2.0, 41); // seen for |y| ≤ 1
        let ys: Vec<f64> = (-300..=300).map(|k| k as f64 * 0.01).collect();
        let labels = |map: &GlassMap, f: &Frame| map.label(f, &Pose::identity()).detection.labels;
        // the glass goes on to |y| = 1.8, then a wall on the line: followed to the wall, and the
        // wall's returns stay opaque
        let f = across(&ys, |y| if y.abs() < 1.8 { (5.0, 20.0) } else { (2.0, 20.0) });
        let l = labels(&map, &f);
        for (k, &y) in ys.iter().enumerate() {
            let want = if y.abs() < 1.79 { Label::BehindGlass } else { Label::Opaque };
            if (y.abs() - 1.8).abs() > 0.02 {
                assert_eq!(l[k], want as u8, "y = {y}");
            }
        }
        // nothing on the line but open space past |y| = 1.3: what lies beyond reads 3× brighter
        // than through the pane, so the pane ends there
        let f = across(&ys, |y| (5.0, if y.abs() < 1.3 { 20.0 } else { 60.0 }));
        let l = labels(&map, &f);
        for (k, &y) in ys.iter().enumerate() {
            let want = if y.abs() < 1.29 { Label::BehindGlass } else { Label::Opaque };
            if (y.abs() - 1.3).abs() > 0.02 {
                assert_eq!(l[k], want as u8, "y = {y}");
            }
        }
        // followed at most extend_m (1.5 m) past the part seen, and not at all with extend_m = 0
        let p = map.panes()[0].clone();
        let (lo, hi) = (p.a[1].min(p.b[1]), p.a[1].max(p.b[1]));
        let f = across(&ys, |_| (5.0, 20.0));
        for reach in [1.5, 0.0] {
            map.config.extend_m = reach;
            let l = labels(&map, &f);
            for (k, &y) in ys.iter().enumerate() {
                let (a, b) = (lo - reach, hi + reach);
                if (y - a).abs() > 0.02 && (y - b).abs() > 0.02 {
                    assert_eq!(l[k] == Label::BehindGlass as u8, y > a && y < b, "y = {y}, reach {reach}");
                }
            }
        }
    }

    #[test]
    fn a_pane_grows_up_and_down_to_its_frame() {
        let mut map = GlassMap::new(Config::default(), 0.0, 0.0).unwrap();
        pane_points(&mut map, 2.0, 41); // seen at the sensor's height only (z = 0)
                                        // one column looking at the pane, 16 rings −15° … 15°: through the glass (a wall at
                                        // x = 5) except for a transom on the pane's line from 0.4 m up
        let el: Vec<f32> = (0..16).map(|k| -15.0 + 2.0 * k as f32).collect();
        let cross = |e: f32| 2.0 * (e as f64).to_radians().tan(); // height where ring e meets x = 2
        let range: Vec<f32> = el
            .iter()
            .map(|&e| {
                let x = if cross(e) >= 0.4 { 2.0 } else { 5.0 };
                (x / (e as f64).to_radians().cos()) as f32
            })
            .collect();
        let mut f = Frame::from_ranges(range, vec![0.0], el.clone()).unwrap();
        f.compute_xyz();
        for grow in [1.0, 0.0] {
            map.config.grow_z_m = grow;
            let l = map.label(&f, &Pose::identity()).detection.labels;
            for (r, &e) in el.iter().enumerate() {
                let z = cross(e);
                // the height span seen (0 ± z_margin 0.25), then grown to the transom above and
                // down to the floor's side (1 m below: every ring here)
                let behind = z < 0.4 && (grow > 0.0 || z.abs() <= 0.25);
                assert_eq!(l[r] == Label::BehindGlass as u8, behind, "ring {e}°, z {z:.3}, grow {grow}");
            }
        }
    }

    #[test]
    fn a_pane_crossed_without_evidence_decays() {
        let mut map = GlassMap::new(Config::default(), 0.0, 0.0).unwrap();
        pane_points(&mut map, 2.0, 41);
        let az: Vec<f32> = (-60..=60).map(|k| k as f32 * 0.5).collect(); // the whole pane, ±30°
        let f = fan(&az, 6.0);
        for _ in 0..400 {
            let cue = map.label(&f, &Pose::identity());
            let fused = Detection { labels: vec![Label::Opaque as u8; az.len()], ..cue.detection.clone() };
            map.observe(
                &fused,
                &Pose::identity(),
                Some(&cue),
                &vec![false; az.len()],
                &vec![false; az.len()],
            );
            if map.panes().is_empty() {
                return;
            }
        }
        panic!("the pane never decayed");
    }

    #[test]
    fn curved_glass_is_a_chain_of_segments_and_bad_config_is_named() {
        let mut map = GlassMap::new(Config::default(), 0.0, 0.0).unwrap();
        // a quarter circle of radius 3 m
        let mut d = map.label(&fan(&[0.0; 91], 3.0), &Pose::identity()).detection;
        for k in 0..91 {
            let a = (k as f32).to_radians();
            (d.x[k], d.y[k], d.z[k]) = (3.0 * a.cos(), 3.0 * a.sin(), 0.0);
            d.labels[k] = Label::Glass as u8;
        }
        for _ in 0..8 {
            map.observe(
                &d,
                &Pose::identity(),
                None,
                &vec![true; d.labels.len()],
                &vec![true; d.labels.len()],
            );
        }
        assert!(map.panes().len() >= 4, "{} segments", map.panes().len());
        for p in map.panes() {
            let mid = [(p.a[0] + p.b[0]) / 2.0, (p.a[1] + p.b[1]) / 2.0];
            assert!(((mid[0].hypot(mid[1])) - 3.0).abs() < 0.15);
        }
        let e = GlassMap::new(Config { resolution: 0.0, ..Config::default() }, 0.0, 0.0).unwrap_err();
        assert!(e.to_string().contains("resolution"));
    }
}
