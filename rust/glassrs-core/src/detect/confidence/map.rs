//! The glass confidence map of Jiang et al., built one scan at a time.
//!
//! Per scan (the scan nearest in time to a pose, from that pose): every beam is ray cast on the
//! occupancy map; the first occupied cell it enters is the cell it is aimed at, and the beam is
//! kept only when its measured range agrees with the ray-cast range within `tolerance_m` (noise
//! removal: a beam that went through the cell — glass seen off its normal — or stopped short of it
//! is dropped). Per cell the kept beams give the mean intensity and mean range; the incidence
//! angle is that of the line from the sensor to the cell's centre on the cell's surface normal
//! (from the map's local structure). The classifier turns (I, θ, d) into a glass probability;
//! a cell's confidence is the mean over the scans that observed it, or, as an option, a binary
//! Bayes update of its log-odds. Cells no scan observed stay NaN.

use serde::{Deserialize, Serialize};

use super::mlp::Mlp;
use crate::error::{Error, Result};
use crate::maps::normals::{cell_normals, incidence_deg};
use crate::maps::raycast::RayCaster;

/// How per-scan probabilities of a cell combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Fusion {
    /// The mean over the scans (the paper).
    #[default]
    Mean,
    /// Binary Bayes: log-odds of the probabilities summed (prior 0.5), clamped to ±`bayes_clamp`.
    Bayes,
}

/// Parameters of the map building.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// A beam is kept when |measured − ray-cast range| ≤ this, m.
    pub tolerance_m: f64,
    /// Beams longer than this are not used, m.
    pub max_range_m: f64,
    /// Radius of the window of the cell normals, cells.
    pub normal_radius: usize,
    pub fusion: Fusion,
    /// Bound of the log-odds in the Bayes fusion.
    pub bayes_clamp: f32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            tolerance_m: 0.1,
            max_range_m: 30.0,
            normal_radius: 3,
            fusion: Fusion::Mean,
            bayes_clamp: 10.0,
        }
    }
}

/// One beam kept by the noise removal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamHit {
    /// Beam index in the scan.
    pub beam: usize,
    /// Cell (row-major index) the beam is aimed at.
    pub cell: usize,
    pub intensity: f32,
    pub range_m: f32,
    /// Incidence of the beam on the cell's normal, degrees (NaN where the cell has no normal).
    pub incidence_deg: f32,
}

/// One cell seen in one scan: the means over its kept beams.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellObservation {
    pub cell: usize,
    pub beams: u32,
    pub intensity: f32,
    pub range_m: f32,
    /// Incidence of the line sensor → cell centre on the cell's normal, degrees.
    pub incidence_deg: f32,
}

/// The map and its per-cell accumulators.
#[derive(Debug, Clone)]
pub struct ConfidenceMap {
    pub params: Params,
    caster: RayCaster,
    normals: Vec<[f32; 2]>,
    sum: Vec<f64>,
    count: Vec<u32>,
    log_odds: Vec<f32>,
}

/// A scan in the ROS LaserScan layout.
#[derive(Debug, Clone, Copy)]
pub struct Scan<'a> {
    pub ranges: &'a [f32],
    pub intensities: &'a [f32],
    pub angle_min: f64,
    pub angle_increment: f64,
}

impl ConfidenceMap {
    /// A map over the occupancy grid (`occupied` and `free` cells, row-major, row 0 = lowest y,
    /// origin = (x, y, yaw) of cell (0, 0)'s lower-left corner).
    pub fn new(
        occupied: &[bool],
        free: &[bool],
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 3],
        params: Params,
    ) -> Result<Self> {
        if !(params.tolerance_m.is_finite() && params.tolerance_m > 0.0) {
            return Err(Error::input("tolerance_m", "a finite value > 0", params.tolerance_m));
        }
        if !(params.max_range_m.is_finite() && params.max_range_m > 0.0) {
            return Err(Error::input("max_range_m", "a finite value > 0", params.max_range_m));
        }
        if !(params.bayes_clamp.is_finite() && params.bayes_clamp > 0.0) {
            return Err(Error::input("bayes_clamp", "a finite value > 0", params.bayes_clamp));
        }
        let caster = RayCaster::new(occupied, width, height, resolution, origin)?;
        let normals = cell_normals(occupied, free, width, height, params.normal_radius)?;
        let n = width * height;
        Ok(ConfidenceMap {
            params,
            caster,
            normals,
            sum: vec![0.0; n],
            count: vec![0; n],
            log_odds: vec![0.0; n],
        })
    }

    pub fn width(&self) -> usize {
        self.caster.width
    }
    pub fn height(&self) -> usize {
        self.caster.height
    }

    /// Unit normal of a cell in the grid's frame (NaN when it has none).
    pub fn normal(&self, cell: usize) -> [f32; 2] {
        self.normals[cell]
    }

    /// World direction → the grid's frame.
    fn to_grid_dir(&self, dx: f64, dy: f64) -> (f64, f64) {
        let (s, c) = self.caster.origin[2].sin_cos();
        (c * dx + s * dy, -s * dx + c * dy)
    }

    /// World centre of a cell.
    pub fn cell_center(&self, cell: usize) -> (f64, f64) {
        let (w, res) = (self.caster.width, self.caster.resolution);
        let (gx, gy) = (((cell % w) as f64 + 0.5) * res, ((cell / w) as f64 + 0.5) * res);
        let (s, c) = self.caster.origin[2].sin_cos();
        (self.caster.origin[0] + c * gx - s * gy, self.caster.origin[1] + s * gx + c * gy)
    }

    fn check_scan(scan: &Scan<'_>, pose: [f64; 3]) -> Result<()> {
        if scan.ranges.len() != scan.intensities.len() {
            return Err(Error::input(
                "intensities",
                format!("{} values (one per range)", scan.ranges.len()),
                scan.intensities.len(),
            ));
        }
        if !(scan.angle_min.is_finite() && scan.angle_increment.is_finite()) {
            return Err(Error::input(
                "angle_min, angle_increment",
                "finite (rad)",
                format!("{}, {}", scan.angle_min, scan.angle_increment),
            ));
        }
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(Error::input("pose", "finite x, y, yaw", format!("{pose:?}")));
        }
        Ok(())
    }

    /// The beams of one scan kept by the noise removal, with the cell each is aimed at.
    pub fn beam_hits(&self, scan: &Scan<'_>, pose: [f64; 3]) -> Result<Vec<BeamHit>> {
        Self::check_scan(scan, pose)?;
        let mut out = Vec::new();
        let w = self.caster.width;
        for (b, (&r, &inten)) in scan.ranges.iter().zip(scan.intensities).enumerate() {
            if !(r.is_finite() && r > 0.0 && (r as f64) <= self.params.max_range_m && inten.is_finite()) {
                continue;
            }
            let th = pose[2] + scan.angle_min + b as f64 * scan.angle_increment;
            let reach =
                (r as f64 + self.params.tolerance_m).min(self.params.max_range_m + self.params.tolerance_m);
            let Some((i, j, expected)) = self.caster.cast_cell(pose[0], pose[1], th, reach) else {
                continue;
            };
            if (r as f64 - expected).abs() > self.params.tolerance_m {
                continue;
            }
            let cell = i * w + j;
            let n = self.normals[cell];
            let (dx, dy) = self.to_grid_dir(th.cos(), th.sin());
            out.push(BeamHit {
                beam: b,
                cell,
                intensity: inten,
                range_m: r,
                incidence_deg: incidence_deg(dx, dy, n[0] as f64, n[1] as f64) as f32,
            });
        }
        Ok(out)
    }

    /// The cells one scan observes: per cell the mean intensity and range of its kept beams and
    /// the incidence of the line from the sensor to its centre. Cells without a normal are left
    /// out.
    pub fn observe(&self, scan: &Scan<'_>, pose: [f64; 3]) -> Result<Vec<CellObservation>> {
        let mut hits = self.beam_hits(scan, pose)?;
        hits.sort_by_key(|h| h.cell);
        let mut out = Vec::new();
        let mut k = 0;
        while k < hits.len() {
            let cell = hits[k].cell;
            let (mut si, mut sr, mut n) = (0.0f64, 0.0f64, 0u32);
            while k < hits.len() && hits[k].cell == cell {
                si += hits[k].intensity as f64;
                sr += hits[k].range_m as f64;
                n += 1;
                k += 1;
            }
            let nrm = self.normals[cell];
            if !nrm[0].is_finite() {
                continue;
            }
            let (cx, cy) = self.cell_center(cell);
            let (dx, dy) = self.to_grid_dir(cx - pose[0], cy - pose[1]);
            out.push(CellObservation {
                cell,
                beams: n,
                intensity: (si / n as f64) as f32,
                range_m: (sr / n as f64) as f32,
                incidence_deg: incidence_deg(dx, dy, nrm[0] as f64, nrm[1] as f64) as f32,
            });
        }
        Ok(out)
    }

    /// Add one probability to a cell.
    fn add(&mut self, cell: usize, p: f32) {
        if !p.is_finite() {
            return;
        }
        self.sum[cell] += p as f64;
        self.count[cell] += 1;
        let p = p.clamp(1e-6, 1.0 - 1e-6);
        let c = self.params.bayes_clamp;
        self.log_odds[cell] = (self.log_odds[cell] + (p / (1.0 - p)).ln()).clamp(-c, c);
    }

    /// Integrate one scan from `pose` (x, y, yaw in the map frame); returns the number of cells
    /// it observed.
    pub fn integrate(&mut self, mlp: &Mlp, scan: &Scan<'_>, pose: [f64; 3]) -> Result<usize> {
        let obs = self.observe(scan, pose)?;
        let i: Vec<f32> = obs.iter().map(|o| o.intensity).collect();
        let a: Vec<f32> = obs.iter().map(|o| o.incidence_deg).collect();
        let r: Vec<f32> = obs.iter().map(|o| o.range_m).collect();
        let p = mlp.probs(&i, &a, &r)?;
        for (o, p) in obs.iter().zip(p) {
            self.add(o.cell, p);
        }
        Ok(obs.len())
    }

    /// Number of scans that observed each cell.
    pub fn counts(&self) -> &[u32] {
        &self.count
    }

    /// Glass confidence per cell (row 0 = lowest y), NaN where no scan observed the cell.
    pub fn glass_prob(&self) -> Vec<f32> {
        (0..self.count.len())
            .map(|k| {
                if self.count[k] == 0 {
                    f32::NAN
                } else {
                    match self.params.fusion {
                        Fusion::Mean => (self.sum[k] / self.count[k] as f64) as f32,
                        Fusion::Bayes => 1.0 / (1.0 + (-self.log_odds[k]).exp()),
                    }
                }
            })
            .collect()
    }

    /// Forget every observation.
    pub fn reset(&mut self) {
        self.sum.iter_mut().for_each(|v| *v = 0.0);
        self.count.iter_mut().for_each(|v| *v = 0);
        self.log_odds.iter_mut().for_each(|v| *v = 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_seen_straight_on_and_a_beam_through_it() {
        // a wall along y = 2.0 … 2.1 m (row 20 of 0.1 m cells), free below
        let (w, h) = (60, 40);
        let occ: Vec<bool> = (0..w * h).map(|k| k / w == 20).collect();
        let free: Vec<bool> = (0..w * h).map(|k| k / w < 20).collect();
        let m = ConfidenceMap::new(&occ, &free, w, h, 0.1, [0.0; 3], Params::default()).unwrap();
        // sensor at (3.05, 0.55), beams at 80°, 90°, 100°; the 90° one measures 1.45 m (the
        // wall), the 80° one 4 m (through it: dropped), the 100° one NaN
        let ranges = [4.0f32, 1.45, f32::NAN];
        let inten = [100.0f32, 900.0, 0.0];
        let scan = Scan {
            ranges: &ranges,
            intensities: &inten,
            angle_min: 80f64.to_radians(),
            angle_increment: 10f64.to_radians(),
        };
        let hits = m.beam_hits(&scan, [3.05, 0.55, 0.0]).unwrap();
        assert_eq!(hits.len(), 1);
        assert_eq!(hits[0].cell, 20 * w + 30);
        assert!(hits[0].incidence_deg.abs() < 1e-3);
        let obs = m.observe(&scan, [3.05, 0.55, 0.0]).unwrap();
        assert_eq!(obs.len(), 1);
        assert_eq!((obs[0].beams, obs[0].intensity, obs[0].range_m), (1, 900.0, 1.45));
        let bad = Scan { intensities: &inten[..2], ..scan };
        assert!(m.beam_hits(&bad, [0.0; 3]).is_err());
    }
}
