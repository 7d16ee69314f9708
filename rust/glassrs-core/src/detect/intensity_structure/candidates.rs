//! Algorithm 1 of Ye et al. 2023: candidates by DistanceThreshold and IntensityThreshold,
//! suppression of weaker candidates inside the RangeThreshold cone, and per survivor the plane G
//! (normal along the beam, transform T of Eq. 1–4), the cylinder sub-cloud (radius R, height H),
//! the intensity matrix on G (maximum per cell), its gradient and divergence, and the DivThreshold
//! test.

use std::ops::Range;

use nalgebra::Vector3;

use super::config::{CellStatistic, Config};
use crate::frame::Frame;
use crate::geometry::field::{divergence_at, Grid};
use crate::geometry::neighbourhood::{ring_window, Columns};
use crate::geometry::plane::{fit_plane, PlaneFrame};

/// A candidate point (layer 0 of the frame).
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    pub ring: usize,
    pub column: usize,
    /// Flat index into the frame's layer 0.
    pub index: usize,
    /// Sensor-frame position, m.
    pub p: Vector3<f64>,
    pub intensity: f64,
    pub range: f64,
}

/// A candidate that passed the intensity filter, with its plane and sub-cloud.
#[derive(Debug, Clone)]
pub struct Peak {
    pub cand: Candidate,
    /// The plane G and its frame (T of Eq. 4); refined when [`Config::refine_plane`].
    pub frame: PlaneFrame,
    /// Divergence of the intensity gradient at the centre (positive for a peak), per cell².
    pub divergence: f64,
    /// Flat indices of the sub-cloud's points.
    pub subcloud: Vec<u32>,
    /// Their local (x′, y′, z′) coordinates in the (unrefined) candidate frame.
    pub local: Vec<[f64; 3]>,
    /// Of the beams whose crossing of G lies in the cylinder's rim (radius `rim_inner`·R … R),
    /// the share that returned from G itself with at least `boundary_min_intensity`: about 0
    /// around glass's specular disc (the beams there pass through the pane), about 1 on a wall
    /// or a metal panel.
    pub rim_share: f64,
}

/// Position of a point of layer 0, if it has a return.
#[inline]
pub(crate) fn point(frame: &Frame, i: usize) -> Option<Vector3<f64>> {
    let r = frame.range[i];
    if !r.is_finite() || r <= 0.0 {
        return None;
    }
    let p = Vector3::new(frame.x[i] as f64, frame.y[i] as f64, frame.z[i] as f64);
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// Lines 1–14: the candidates, strongest first, after the suppression in the RangeThreshold cone.
/// Without the intensity feature every return nearer than DistanceThreshold is a candidate and
/// the nearest comes first (the normal's foot is the nearest point of a plane).
pub fn select(frame: &Frame, cfg: &Config, out: &mut Vec<Candidate>) -> usize {
    out.clear();
    let n = frame.layer_len();
    let dmax = cfg.distance_threshold_m as f32;
    let imin = if cfg.use_intensity { cfg.intensity_threshold as f32 } else { f32::NEG_INFINITY };
    for i in 0..n {
        let r = frame.range[i];
        if r < dmax && r > 0.0 && frame.intensity[i] > imin {
            if let Some(p) = point(frame, i) {
                out.push(Candidate {
                    ring: i / frame.columns,
                    column: i % frame.columns,
                    index: i,
                    p,
                    intensity: frame.intensity[i] as f64,
                    range: r as f64,
                });
            }
        }
    }
    let found = out.len();
    if cfg.use_intensity {
        out.sort_by(|a, b| b.intensity.total_cmp(&a.intensity).then(a.range.total_cmp(&b.range)));
    } else {
        out.sort_by(|a, b| a.range.total_cmp(&b.range).then(a.index.cmp(&b.index)));
    }
    // suppression: a candidate inside the cone (half the apex angle) of a kept, stronger one goes
    let cos_half = (0.5 * cfg.range_threshold_deg).to_radians().cos();
    let mut kept: Vec<Candidate> = Vec::new();
    let mut dirs: Vec<Vector3<f64>> = Vec::new();
    for c in out.iter() {
        let d = c.p / c.range.max(1e-9);
        if dirs.iter().all(|k| k.dot(&d) < cos_half) {
            kept.push(*c);
            dirs.push(d);
        }
    }
    *out = kept;
    found
}

/// Reusable buffers of [`evaluate`].
#[derive(Debug, Default)]
pub struct Scratch {
    grid: Option<Grid>,
    /// sin, cos of the azimuth of each column of the frame of [`Scratch::for_frame`]
    trig: Vec<(f64, f64)>,
    /// the returns near a candidate's centre, for [`divergence`]
    near: Vec<(u32, [f64; 2])>,
    fit: Vec<Vector3<f64>>,
    count: Vec<u32>,
}

impl Scratch {
    /// Buffers for the candidates of `frame`, with a table of its columns' azimuths (use it with
    /// this frame only; [`Scratch::default`] computes them as needed).
    pub fn for_frame(frame: &Frame) -> Scratch {
        let trig = frame.azimuth_deg.iter().map(|&a| (a as f64).to_radians().sin_cos()).collect();
        Scratch { trig, ..Default::default() }
    }

    /// sin, cos of the azimuth of column `col` of `frame`.
    #[inline]
    fn azimuth_sin_cos(&self, frame: &Frame, col: usize) -> (f64, f64) {
        match self.trig.get(col) {
            Some(&t) if self.trig.len() == frame.columns => t,
            _ => (frame.azimuth_deg[col] as f64).to_radians().sin_cos(),
        }
    }
}

/// Lines 15–25 for one candidate: plane, sub-cloud, intensity matrix, divergence. Returns the
/// peak (whatever its divergence; the caller applies DivThreshold) or `None` when the beam is
/// vertical (X′ undefined). The candidate is first re-centred on its bright disc
/// ([`recentred`]).
pub fn evaluate(frame: &Frame, cols: &Columns, c: &Candidate, cfg: &Config, s: &mut Scratch) -> Option<Peak> {
    let c = recentred(frame, cols, c, cfg)?;
    evaluate_at(frame, cols, &c, cfg, s)
}

/// The candidate whose peak [`evaluate`] computes: with the intensity feature, a saturated
/// specular patch has many returns of the same (maximum) intensity, and the one the sort picked
/// may sit at its rim; the disc of a flat pane is centred on the normal's foot, so the candidate
/// moves to the bright return (≥ `bright_level` × IntensityThreshold, on G) nearest the centroid
/// of the bright returns of its cylinder when that centroid lies more than half a cell away (and
/// at least 3 are bright). Only bright returns are placed: a cheap pass. `None` when the beam is
/// vertical.
pub fn recentred(frame: &Frame, cols: &Columns, c: &Candidate, cfg: &Config) -> Option<Candidate> {
    let f = PlaneFrame::along_beam(c.p)?;
    if !cfg.use_intensity {
        return Some(*c);
    }
    let level = (cfg.bright_level * cfg.intensity_threshold) as f32;
    let (r, h2) = (cfg.radius_m, 0.5 * cfg.height_m);
    let shift = f.rotate(&f.origin);
    let (rings, windows) = window(frame, cols, c, cfg);
    let mut bright: Vec<(usize, f64, f64)> = Vec::new();
    for ring in rings {
        let base = ring * frame.columns;
        for w in windows.iter() {
            for col in w.clone() {
                let i = base + col;
                if frame.intensity[i] < level {
                    continue;
                }
                let Some(p) = point(frame, i) else { continue };
                let l = f.rotate(&p) - shift;
                if l.z.abs() <= h2 && l.x * l.x + l.y * l.y <= r * r && l.z.abs() <= cfg.plane_tolerance_m {
                    bright.push((i, l.x, l.y));
                }
            }
        }
    }
    if bright.len() < 3 {
        return Some(*c);
    }
    let n = bright.len() as f64;
    let (cx, cy) = (bright.iter().map(|b| b.1).sum::<f64>() / n, bright.iter().map(|b| b.2).sum::<f64>() / n);
    if cx.hypot(cy) <= 0.5 * cfg.cell_m {
        return Some(*c);
    }
    let mut best: Option<(f64, usize)> = None;
    for &(i, x, y) in &bright {
        let d = (x - cx).hypot(y - cy);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, i));
        }
    }
    let Some((_, i)) = best else { return Some(*c) };
    let Some(p) = point(frame, i) else { return Some(*c) };
    if PlaneFrame::along_beam(p).is_none() {
        return Some(*c);
    }
    Some(Candidate {
        ring: i / frame.columns,
        column: i % frame.columns,
        index: i,
        p,
        intensity: frame.intensity[i] as f64,
        range: frame.range[i] as f64,
    })
}

/// The rings and column ranges holding a candidate's cylinder (its nearest face lies at
/// range − H/2; at elevation el a horizontal offset R spans R / (near · cos el) of azimuth).
fn window(frame: &Frame, cols: &Columns, c: &Candidate, cfg: &Config) -> (Range<usize>, [Range<usize>; 2]) {
    let (r, h2) = (cfg.radius_m, 0.5 * cfg.height_m);
    let near = (c.range - h2).max(0.05);
    let half_deg = (r / near).atan().to_degrees() + 0.5;
    let el = (c.p.z / c.range).clamp(-1.0, 1.0).asin().to_degrees();
    let rings = ring_window(&frame.elevation_deg, el, half_deg);
    let col_half = (r / (near * el.to_radians().cos().max(0.1))).atan().to_degrees() + 0.5;
    (rings, cols.window(c.column, col_half))
}

/// The candidate's divergence alone: the value [`evaluate_at`] gives for it, from the returns of
/// the cells it needs. The divergence at the centre cell takes the gradients of the cells one
/// either side, which take the cells two either side; an empty cell among them is filled from the
/// nearest filled cells of its row within the fill's gap. A candidate that fails DivThreshold is
/// rejected for the price of these few cells. `None` when the beam is vertical.
pub fn divergence(
    frame: &Frame,
    cols: &Columns,
    c: &Candidate,
    cfg: &Config,
    s: &mut Scratch,
) -> Option<f64> {
    let f = PlaneFrame::along_beam(c.p)?;
    let (r, h2) = (cfg.radius_m, 0.5 * cfg.height_m);
    let shift = f.rotate(&f.origin);
    let gap = fill_gap(frame, c, cfg);
    // half a cell more than the cells needed: (2 + ½) along x′, (2 + gap + 1 + ½) along y′
    let (reach_x, reach_y) = (3.0 * cfg.cell_m, (4.0 + gap as f64) * cfg.cell_m);
    let (rings, windows) = window(frame, cols, c, cfg);
    let mut near = std::mem::take(&mut s.near);
    near.clear();
    for ring in rings {
        let base = ring * frame.columns;
        for w in windows.iter() {
            for col in w.clone() {
                let i = base + col;
                let Some(p) = point(frame, i) else { continue };
                let l = f.rotate(&p) - shift;
                if l.x.abs() <= reach_x
                    && l.y.abs() <= reach_y
                    && l.z.abs() <= h2
                    && l.x * l.x + l.y * l.y <= r * r
                {
                    near.push((i as u32, [l.x, l.y]));
                }
            }
        }
    }
    let d = intensity_divergence(frame, near.iter().copied(), gap, cfg, s);
    s.near = near;
    Some(d)
}

/// Empty cells of a row are filled across at most the ring spacing at the candidate's range.
fn fill_gap(frame: &Frame, c: &Candidate, cfg: &Config) -> usize {
    let spacing = ring_spacing_deg(&frame.elevation_deg).to_radians().tan() * c.range;
    ((spacing / cfg.cell_m).ceil() as usize).max(1)
}

/// The intensity matrix of sub-cloud returns (index, local x′, y′) — max or mean per cell; empty
/// cells between rings interpolated along y′ over at most `gap` cells, the rest 0 (no echo) — and
/// the negated divergence of its gradient at the centre cell (positive on a peak).
fn intensity_divergence(
    frame: &Frame,
    points: impl Iterator<Item = (u32, [f64; 2])>,
    gap: usize,
    cfg: &Config,
    s: &mut Scratch,
) -> f64 {
    let r = cfg.radius_m;
    let grid = s.grid.get_or_insert_with(|| Grid::new(r, cfg.cell_m));
    grid.reset(r, cfg.cell_m);
    match cfg.cell_statistic {
        CellStatistic::Max => {
            for (i, l) in points {
                grid.put_max(l[0], l[1], frame.intensity[i as usize] as f64);
            }
        }
        CellStatistic::Mean => {
            s.count.clear();
            s.count.resize(grid.v.len(), 0);
            for (i, l) in points {
                if let Some((a, b)) = grid.cell_of(l[0], l[1]) {
                    let k = a * grid.n + b;
                    let it = frame.intensity[i as usize] as f64;
                    grid.v[k] = if s.count[k] == 0 { it } else { grid.v[k] + it };
                    s.count[k] += 1;
                }
            }
            for (v, &k) in grid.v.iter_mut().zip(&s.count) {
                if k > 0 {
                    *v /= k as f64;
                }
            }
        }
    }
    grid.fill(gap, 0.0);
    let m = grid.centre();
    -divergence_at(grid, m, m)
}

/// [`evaluate`] of a candidate already re-centred.
pub fn evaluate_at(
    frame: &Frame,
    cols: &Columns,
    c: &Candidate,
    cfg: &Config,
    s: &mut Scratch,
) -> Option<Peak> {
    let f = PlaneFrame::along_beam(c.p)?;
    let (r, h2) = (cfg.radius_m, 0.5 * cfg.height_m);
    let (rings, windows) = window(frame, cols, c, cfg);
    // local coordinates are the sensor frame rotated onto (X′, Y′, Z′) and shifted: l = R·p − R·o
    let shift = f.rotate(&f.origin);
    // room for half the window's beams
    let room = rings.len() * windows.iter().map(|w| w.len()).sum::<usize>() / 2;
    let mut subcloud = Vec::with_capacity(room);
    let mut local = Vec::with_capacity(room);
    let (rim2, r2) = ((cfg.rim_inner * r).powi(2), r * r);
    let (mut rim_beams, mut rim_hits) = (0usize, 0usize);
    for ring in rings {
        let base = ring * frame.columns;
        let (se, ce) = (frame.elevation_deg[ring] as f64).to_radians().sin_cos();
        for w in windows.iter() {
            for col in w.clone() {
                let i = base + col;
                let pt = point(frame, i);
                // the point and the beam's direction in plane coordinates (before the shift)
                let (lp, ld) = match pt {
                    Some(p) => {
                        let lp = f.rotate(&p);
                        (Some(lp), lp / frame.range[i] as f64)
                    }
                    None => {
                        let (sa, ca) = s.azimuth_sin_cos(frame, col);
                        (None, f.rotate(&Vector3::new(ce * ca, ce * sa, se)))
                    }
                };
                // the rim: where does this beam cross G? (n·dir = −Z′·dir)
                let den = -ld.z;
                if den > 1e-6 {
                    let t = c.range / den;
                    let (gx, gy) = (t * ld.x - shift.x, t * ld.y - shift.y);
                    let q = gx * gx + gy * gy;
                    if q >= rim2 && q <= r2 {
                        rim_beams += 1;
                        if let Some(lp) = lp {
                            if (lp.z - shift.z).abs() <= cfg.plane_tolerance_m
                                && frame.intensity[i] as f64 >= cfg.boundary_min_intensity
                            {
                                rim_hits += 1;
                            }
                        }
                    }
                }
                let Some(lp) = lp else { continue };
                let l = lp - shift;
                if l.z.abs() <= h2 && l.x * l.x + l.y * l.y <= r * r {
                    subcloud.push(i as u32);
                    local.push([l.x, l.y, l.z]);
                }
            }
        }
    }
    let points = subcloud.iter().zip(&local).map(|(&i, l)| (i, [l[0], l[1]]));
    let divergence = intensity_divergence(frame, points, fill_gap(frame, c, cfg), cfg, s);
    // refined plane: fit to the bright returns near G (the specular disc about the normal's foot)
    let mut frame_out = f;
    if cfg.refine_plane {
        s.fit.clear();
        let level = cfg.bright_level * cfg.intensity_threshold.max(1.0);
        for (k, l) in local.iter().enumerate() {
            let i = subcloud[k] as usize;
            if l[2].abs() <= cfg.plane_tolerance_m && frame.intensity[i] as f64 >= level {
                s.fit.push(f.to_parent(&Vector3::new(l[0], l[1], l[2])));
            }
        }
        if s.fit.len() >= 6 {
            if let Some((pl, rms)) = fit_plane(&s.fit) {
                let mut n = pl.normal;
                if n.dot(&c.p) < 0.0 {
                    n = -n;
                }
                let tilt = n.dot(&(c.p / c.range)).clamp(-1.0, 1.0).acos().to_degrees();
                if rms <= 0.5 * cfg.plane_tolerance_m && tilt <= cfg.specular_cone_deg {
                    // origin: the candidate moved onto the fitted plane along its beam
                    let dir = c.p / c.range;
                    if let Some(rho) = pl.range_along_dir(&dir) {
                        if let Some(g) = PlaneFrame::new(dir * rho, n) {
                            frame_out = g;
                        }
                    }
                }
            }
        }
    }
    let rim_share = if rim_beams > 0 { rim_hits as f64 / rim_beams as f64 } else { 1.0 };
    Some(Peak { cand: *c, frame: frame_out, divergence, subcloud, local, rim_share })
}

/// The median elevation step between neighbouring rings, degrees (2° on a VLP-16 / RS-16).
pub fn ring_spacing_deg(el: &[f32]) -> f64 {
    if el.len() < 2 {
        return 2.0;
    }
    let mut d: Vec<f64> = el.windows(2).map(|w| (w[1] - w[0]) as f64).filter(|v| *v > 0.0).collect();
    if d.is_empty() {
        return 2.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_frame(range: impl Fn(f64, f64) -> f64, intensity: impl Fn(f64, f64) -> f64) -> Frame {
        let el: Vec<f32> = (0..16).map(|r| -15.0 + 2.0 * r as f32).collect();
        let az: Vec<f32> = (0..1800).map(|c| (180.0 - 0.2 * c as f32).rem_euclid(360.0)).collect();
        let mut rg = Vec::new();
        let mut it = Vec::new();
        for &e in &el {
            for &a in &az {
                let a = ((a as f64 + 180.0).rem_euclid(360.0) - 180.0).to_radians();
                let e = (e as f64).to_radians();
                rg.push(range(a, e) as f32);
                it.push(intensity(a, e) as f32);
            }
        }
        let mut f = Frame::from_ranges(rg, az, el).unwrap();
        f.intensity = it;
        f
    }

    /// A wall at x = d seen by the sensor (range along each beam).
    fn wall(d: f64) -> impl Fn(f64, f64) -> f64 {
        move |a: f64, e: f64| {
            let cx = a.cos() * e.cos();
            if cx > 0.05 && a.abs() < 1.2 {
                d / cx
            } else {
                f64::NAN
            }
        }
    }

    #[test]
    fn peaked_intensity_passes_divergence_and_flat_bright_wall_does_not() {
        let cfg = Config::default();
        // glass-like: 250 · (1 − 0.6 (θ/7°)²) inside 7° of the normal, 0 outside
        let glass = flat_frame(wall(1.5), |a, e| {
            let th = (a.cos() * e.cos()).acos().to_degrees();
            if th <= 7.0 {
                250.0 * (1.0 - 0.6 * (th / 7.0).powi(2))
            } else {
                0.0
            }
        });
        // a white Lambertian wall: 100 cos θ
        let white = flat_frame(wall(1.5), |a, e| 100.0 * a.cos() * e.cos());
        let cols = Columns::new(&glass.azimuth_deg);
        let mut cands = Vec::new();
        let mut s = Scratch::default();
        select(&glass, &cfg, &mut cands);
        // the strongest candidate is the normal's foot (θ = 1°, the rings at ±1°); the cone of
        // 7.5° half-angle suppresses every other candidate but a few at the rim of the disc
        assert!(cands[0].p.y.abs() < 0.01 && cands[0].intensity > 240.0, "{:?}", cands[0]);
        assert!(cands.len() <= 5 && cands[1..].iter().all(|c| c.intensity < 110.0));
        let pk = evaluate(&glass, &cols, &cands[0], &cfg, &mut s).unwrap();
        assert!(pk.divergence > cfg.div_threshold, "glass divergence {}", pk.divergence);
        assert!(pk.rim_share < 0.01, "glass rim {}", pk.rim_share);
        // the refined plane is the wall x = 1.5
        assert!((pk.frame.normal() - Vector3::x()).norm() < 0.02, "{:?}", pk.frame.normal());
        select(&white, &cfg, &mut cands);
        assert!(!cands.is_empty());
        let pk = evaluate(&white, &cols, &cands[0], &cfg, &mut s).unwrap();
        assert!(pk.divergence < 5.0, "white wall divergence {}", pk.divergence);
        assert!(pk.rim_share > 0.99, "wall rim {}", pk.rim_share);
        // every sub-cloud point lies in the cylinder
        for l in &pk.local {
            assert!(l[0].hypot(l[1]) <= cfg.radius_m + 1e-12 && l[2].abs() <= 0.5 * cfg.height_m + 1e-12);
        }
        // and every point of the frame inside the cylinder is in the sub-cloud (window complete)
        let f = PlaneFrame::along_beam(cands[0].p).unwrap();
        let mut inside = 0;
        for i in 0..white.layer_len() {
            if let Some(p) = point(&white, i) {
                let l = f.to_local(&p);
                if l.z.abs() <= 0.1 && l.x.hypot(l.y) <= 0.3 {
                    inside += 1;
                }
            }
        }
        assert_eq!(inside, pk.subcloud.len());
    }

    #[test]
    fn the_divergence_alone_equals_the_whole_evaluation() {
        // every candidate of simulated frames of the glass parapet and the glass corridor: the
        // shortcut over the cells the divergence needs gives the same value as the full matrix
        use crate::sim::{
            lidar::simulate, scenes::builtin, trajectory::Trajectory, GlassPhysics, LidarModel,
        };
        let mut checked = 0;
        for name in ["glass_parapet", "glass_corridor"] {
            let scene = builtin(name).unwrap();
            let t = Trajectory::for_scene(&scene, 3, 10.0, 0.0).unwrap();
            let (frames, _) =
                simulate(&scene, &LidarModel::vlp16(), &GlassPhysics::default(), &t.poses, &t.timestamps, 3)
                    .unwrap();
            for cfg in [Config::default(), Config { cell_statistic: CellStatistic::Max, ..Config::default() }]
            {
                for f in &frames {
                    let cols = Columns::new(&f.azimuth_deg);
                    let mut cands = Vec::new();
                    select(f, &cfg, &mut cands);
                    let mut s = Scratch::for_frame(f);
                    for c in &cands {
                        let Some(c) = recentred(f, &cols, c, &cfg) else { continue };
                        let full = evaluate_at(f, &cols, &c, &cfg, &mut s).unwrap().divergence;
                        assert_eq!(divergence(f, &cols, &c, &cfg, &mut s).unwrap(), full, "{name} {c:?}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 50, "{checked} candidates");
    }

    #[test]
    fn cone_suppression_keeps_one_per_cone() {
        let cfg = Config::default();
        // two bright spots 30° apart in azimuth and a dimmer one 3° from the first
        let f = flat_frame(wall(1.0), |a, e| {
            let (ad, ed) = (a.to_degrees(), e.to_degrees());
            if (ad - 0.0).abs() < 0.1 && (ed - 1.0).abs() < 0.5 {
                200.0
            } else if (ad - 3.0).abs() < 0.1 && (ed - 1.0).abs() < 0.5 {
                150.0
            } else if (ad - 30.0).abs() < 0.1 && (ed - 1.0).abs() < 0.5 {
                180.0
            } else {
                10.0
            }
        });
        let mut c = Vec::new();
        let found = select(&f, &cfg, &mut c);
        assert_eq!(found, 3);
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].intensity, c[1].intensity), (200.0, 180.0));
    }
}
