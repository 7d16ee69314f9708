//! Ring-variance glass filter with range correction (Tibebu et al. 2021, seed 001).
//!
//! Beams that pass through glass return from what lies behind it, and their range varies more
//! between neighbouring pulses of a ring than on a directly hit surface. The filter works on each
//! ring of a frame (return layer 0) on its own:
//!
//! 1. **Filter 1** (Algorithm 1): the rolling standard deviation σ of range over the window
//!    `before + 1 + after` (paper: 5 + 1 + 5) of every point ([`crate::stats`]); σ > threshold
//!    makes the point a glass candidate (PCoG), otherwise it is opaque (PCoO).
//! 2. **Filter 2** (Algorithm 2): along the ring's sequence of returns (no-return samples are
//!    skipped) a *span* starts where range rises by more than `jump_abs_m + jump_rel · r` and ends
//!    where range falls by that much; intensity must fall into the span and rise out of it (the
//!    span's median intensity below the medians of the `before` returns ahead and the `after`
//!    returns behind it, by more than `intensity_step`). A span is
//!    accepted when at least `min_candidate_fraction` of its interior points (those more than
//!    `after` / `before` samples from its ends, whose windows do not straddle the jumps) are
//!    candidates; for each end the earliest open start whose span passes is taken, and a fall that
//!    closes no span leaves the starts open (so objects seen through the pane at other ranges do not
//!    split the span). Candidates outside accepted spans go back
//!    to opaque. With `whole_span` every return of an accepted span is judged through glass (the
//!    paper keeps only the candidates: `whole_span = false`).
//! 3. **Correction** (Eq. 6, Algorithm 3): the span's ends D1 (the last return before the rise)
//!    and D2 (the first after the fall) lie on the pane's plane; each through-glass point is moved
//!    along its own beam onto the straight segment D1–D2 in the horizontal plane (exact for a
//!    vertical planar pane; [`Correction::Beam`]), or, with [`Correction::Index`], its range is
//!    the paper's linear interpolation D1 + (D2 − D1)·k/N by sample count. Beam mode falls back to
//!    Index where the segment is nearly parallel to the beam. A corrected range never exceeds the
//!    raw one. Raw and corrected ranges and coordinates are both kept.
//!
//! Labels: [`Label::BehindGlass`] for beams judged through glass, [`Label::Opaque`] for other
//! returns, [`Label::None`] for no return. `glass_prob` per point: with z = σ/threshold,
//! f = z²/(1 + z²) (½ at the threshold); outside accepted spans p = f/2 (< ½); for through-glass
//! points p = ½ + (q + f)/4 where q is the span's candidate fraction (> ½); no return: 0.
//!
//! Edges: a frame covering a full rotation (not `partial`, azimuths spanning 360°) is a closed
//! ring (σ windows and spans continue across the seam); otherwise the ring is cut at its ends and a
//! span still open at the end is dropped. Scans without intensity (all values equal, e.g. a 2-D
//! scanner that reports none) use range-only jumps in filter 2.

#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::labels::Label;
use crate::stats::{self, Edge, Window};

/// Edge handling of a frame: decided from the frame, or forced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeMode {
    /// Wrap for full rotations, truncate otherwise.
    Auto,
    /// Always cut at the ring's ends.
    Truncate,
    /// Always a closed ring.
    Wrap,
}

/// Whether filter 2 uses intensity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntensityMode {
    /// Use it unless every return of the frame has the same intensity (no intensity channel).
    Auto,
    /// Always use it.
    Use,
    /// Range-only filter 2.
    Ignore,
}

/// How through-glass ranges are corrected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Correction {
    /// Each point moved along its beam onto the straight segment between the span's ends.
    Beam,
    /// The paper's Eq. 6: ranges interpolated linearly by sample count between the ends.
    Index,
}

/// Parameters of the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Samples before the centre of the σ window (H).
    pub before: usize,
    /// Samples after the centre (J).
    pub after: usize,
    /// Fewest returns in a window for a σ (else no candidate).
    pub min_count: usize,
    /// σ threshold Trh in metres (Eq. 3; see [`calibrate`]).
    pub threshold_m: f64,
    /// Edge handling.
    pub edge: EdgeMode,
    /// Range jump of a span end: more than `jump_abs_m + jump_rel · r` (r the nearer range).
    pub jump_abs_m: f64,
    /// Relative part of the range jump.
    pub jump_rel: f64,
    /// Intensity must fall (rise) by more than this at a span start (end).
    pub intensity_step: f64,
    /// Intensity use in filter 2.
    pub intensity: IntensityMode,
    /// Share of candidates among a span's interior points for the span to be accepted.
    pub min_candidate_fraction: f64,
    /// Judge every return of an accepted span through glass (else only its candidates).
    pub whole_span: bool,
    /// Correction mode.
    pub correction: Correction,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            before: 5,
            after: 5,
            min_count: 3,
            threshold_m: 0.02,
            edge: EdgeMode::Auto,
            jump_abs_m: 0.2,
            jump_rel: 0.05,
            intensity_step: 0.0,
            intensity: IntensityMode::Auto,
            min_candidate_fraction: 0.5,
            whole_span: true,
            correction: Correction::Beam,
        }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.threshold_m.is_finite() && self.threshold_m > 0.0) {
            return Err(Error::input("threshold_m", "a finite value > 0", self.threshold_m));
        }
        if !(self.jump_abs_m.is_finite() && self.jump_abs_m >= 0.0) {
            return Err(Error::input("jump_abs_m", "a finite value ≥ 0", self.jump_abs_m));
        }
        if !(self.jump_rel.is_finite() && self.jump_rel >= 0.0) {
            return Err(Error::input("jump_rel", "a finite value ≥ 0", self.jump_rel));
        }
        if !(self.intensity_step.is_finite() && self.intensity_step >= 0.0) {
            return Err(Error::input("intensity_step", "a finite value ≥ 0", self.intensity_step));
        }
        if !(0.0..=1.0).contains(&self.min_candidate_fraction) {
            return Err(Error::input(
                "min_candidate_fraction",
                "a value in [0, 1]",
                self.min_candidate_fraction,
            ));
        }
        if self.min_count == 0 {
            return Err(Error::input("min_count", "at least 1", 0));
        }
        Ok(())
    }

    fn window(&self, edge: Edge) -> Window {
        Window { before: self.before, after: self.after, min_count: self.min_count.max(2), ddof: 0, edge }
    }
}

/// One accepted glass span of a ring.
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    /// Ring index.
    pub ring: usize,
    /// Column of the first through-glass return.
    pub first_column: usize,
    /// Column of the last through-glass return (before `first_column` when the span wraps).
    pub last_column: usize,
    /// Returns in the span.
    pub points: usize,
    /// Range of the last return before the span (D1), m.
    pub d1_m: f32,
    /// Range of the first return after the span (D2), m.
    pub d2_m: f32,
    /// Glass profile width: horizontal distance between D1 and D2, m.
    pub width_m: f32,
    /// Share of candidates among the span's interior points.
    pub candidate_fraction: f32,
}

/// Result of the filter on one frame; per-point arrays are `rings × columns` (layer 0).
#[derive(Debug, Clone)]
pub struct Detection {
    pub rings: usize,
    pub columns: usize,
    /// [`Label`] ids.
    pub labels: Vec<u8>,
    /// Glass probability (see the module docs).
    pub glass_prob: Vec<f32>,
    /// Corrected range, m (raw where not corrected; NaN no return).
    pub range: Vec<f32>,
    /// Raw range, m.
    pub raw_range: Vec<f32>,
    /// Corrected coordinates (sensor frame), m.
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    /// 1 where the range was corrected onto the pane.
    pub reconstructed: Vec<u8>,
    /// Rolling σ of range, m (NaN where the window has too few returns).
    pub sigma: Vec<f32>,
    /// Accepted spans.
    pub spans: Vec<Span>,
    /// Edge handling used.
    pub edge: Edge,
    /// Whether filter 2 used intensity.
    pub used_intensity: bool,
}

/// Whether a frame covers a full rotation: not partial, and its azimuths sweep 360° (within 1.5
/// column steps).
pub fn is_full_rotation(frame: &Frame) -> bool {
    let az = &frame.azimuth_deg;
    if frame.partial || az.len() < 8 {
        return false;
    }
    let mut total = 0.0f64;
    let mut steps: Vec<f64> = Vec::with_capacity(az.len());
    for w in az.windows(2) {
        let mut d = (w[1] as f64 - w[0] as f64).rem_euclid(360.0);
        if d > 180.0 {
            d -= 360.0;
        }
        total += d;
        steps.push(d.abs());
    }
    let mid = steps.len() / 2;
    let step = *steps.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    total.abs() + step >= 360.0 - 1.5 * step
}

fn resolve_edge(frame: &Frame, mode: EdgeMode) -> Edge {
    match mode {
        EdgeMode::Truncate => Edge::Truncate,
        EdgeMode::Wrap => Edge::Wrap,
        EdgeMode::Auto if is_full_rotation(frame) => Edge::Wrap,
        EdgeMode::Auto => Edge::Truncate,
    }
}

fn edge_for(frame: &Frame, mode: EdgeMode, win_len: usize) -> Edge {
    let e = resolve_edge(frame, mode);
    if e == Edge::Wrap && win_len > frame.columns {
        Edge::Truncate
    } else {
        e
    }
}

/// Rolling σ of range of layer 0 (`rings × columns`), f64.
pub fn range_sigma(
    frame: &Frame,
    before: usize,
    after: usize,
    min_count: usize,
    edge: Edge,
) -> Result<Vec<f64>> {
    let n = frame.layer_len();
    let win = Window { before, after, min_count: min_count.max(1), ddof: 0, edge };
    stats::rolling_std(&frame.range[..n], frame.rings, frame.columns, &win)
}

fn has_intensity(frame: &Frame) -> bool {
    let n = frame.layer_len();
    let mut first: Option<f32> = None;
    for (r, i) in frame.range[..n].iter().zip(&frame.intensity[..n]) {
        if r.is_finite() && i.is_finite() {
            match first {
                None => first = Some(*i),
                Some(f) if f != *i => return true,
                _ => {}
            }
        }
    }
    false
}

/// Run the filter on one frame.
pub fn detect(frame: &Frame, cfg: &Config) -> Result<Detection> {
    cfg.validate()?;
    frame.validate()?;
    let (rings, cols) = (frame.rings, frame.columns);
    let n = rings * cols;
    let win_len = cfg.before + 1 + cfg.after;
    let edge = edge_for(frame, cfg.edge, win_len);
    let win = cfg.window(edge);
    let sigma = stats::rolling_std(&frame.range[..n], rings, cols, &win)?;
    let used_intensity = match cfg.intensity {
        IntensityMode::Use => true,
        IntensityMode::Ignore => false,
        IntensityMode::Auto => has_intensity(frame),
    };
    let mut det = Detection {
        rings,
        columns: cols,
        labels: vec![Label::None as u8; n],
        glass_prob: vec![0.0; n],
        range: frame.range[..n].to_vec(),
        raw_range: frame.range[..n].to_vec(),
        x: frame.x[..n].to_vec(),
        y: frame.y[..n].to_vec(),
        z: frame.z[..n].to_vec(),
        reconstructed: vec![0; n],
        sigma: sigma.iter().map(|&s| s as f32).collect(),
        spans: Vec::new(),
        edge,
        used_intensity,
    };
    if cols == 0 {
        return Ok(det);
    }
    let per_ring: Vec<RingOut> = (0..rings)
        .into_par_iter()
        .with_min_len(4)
        .map(|r| {
            let o = r * cols;
            ring_filter(
                RingIn {
                    ring: r,
                    range: &frame.range[o..o + cols],
                    intensity: &frame.intensity[o..o + cols],
                    x: &frame.x[o..o + cols],
                    y: &frame.y[o..o + cols],
                    sigma: &sigma[o..o + cols],
                },
                cfg,
                edge,
                used_intensity,
            )
        })
        .collect();
    for (r, ro) in per_ring.into_iter().enumerate() {
        let o = r * cols;
        det.labels[o..o + cols].copy_from_slice(&ro.labels);
        det.glass_prob[o..o + cols].copy_from_slice(&ro.prob);
        for (c, scale) in ro.corrections {
            let i = o + c;
            det.range[i] *= scale;
            det.x[i] *= scale;
            det.y[i] *= scale;
            det.z[i] *= scale;
            det.reconstructed[i] = 1;
        }
        det.spans.extend(ro.spans);
    }
    Ok(det)
}

/// Run the filter on many frames in parallel.
pub fn detect_many(frames: &[&Frame], cfg: &Config) -> Result<Vec<Detection>> {
    frames.par_iter().map(|f| detect(f, cfg)).collect()
}

struct RingIn<'a> {
    ring: usize,
    range: &'a [f32],
    intensity: &'a [f32],
    x: &'a [f32],
    y: &'a [f32],
    sigma: &'a [f64],
}

struct RingOut {
    labels: Vec<u8>,
    prob: Vec<f32>,
    /// (column, corrected/raw range ratio)
    corrections: Vec<(usize, f32)>,
    spans: Vec<Span>,
}

fn ring_filter(inp: RingIn<'_>, cfg: &Config, edge: Edge, use_int: bool) -> RingOut {
    let cols = inp.range.len();
    let thr = cfg.threshold_m;
    let mut out = RingOut {
        labels: vec![Label::None as u8; cols],
        prob: vec![0.0; cols],
        corrections: Vec::new(),
        spans: Vec::new(),
    };
    // Filter 1 and the default labels.
    let f1 = |c: usize| -> f64 {
        let s = inp.sigma[c];
        if s.is_finite() {
            let z = s / thr;
            z * z / (1.0 + z * z)
        } else {
            0.0
        }
    };
    let valid: Vec<usize> = (0..cols).filter(|&c| inp.range[c].is_finite()).collect();
    for &c in &valid {
        out.labels[c] = Label::Opaque as u8;
        out.prob[c] = (0.5 * f1(c)) as f32;
    }
    let nv = valid.len();
    if nv < 3 {
        return out;
    }
    let rise = |p: usize, c: usize| -> bool {
        let (rp, rc) = (inp.range[p] as f64, inp.range[c] as f64);
        rc - rp > cfg.jump_abs_m + cfg.jump_rel * rp
    };
    let fall = |p: usize, c: usize| -> bool {
        let (rp, rc) = (inp.range[p] as f64, inp.range[c] as f64);
        rp - rc > cfg.jump_abs_m + cfg.jump_rel * rc
    };
    // The sequence of returns scanned: linear, or for a closed ring rotated to start at the first
    // return after a fall, with that return repeated at the end.
    let seq: Vec<usize> = match edge {
        Edge::Truncate => valid.clone(),
        Edge::Wrap => {
            let first_fall = (0..nv).find(|&k| fall(valid[(k + nv - 1) % nv], valid[k]));
            match first_fall {
                None => return out,
                Some(f) => (0..=nv).map(|k| valid[(f + k) % nv]).collect(),
            }
        }
    };
    let m = seq.len();
    // prefix count of candidates along seq
    let mut pref = vec![0u32; m + 1];
    for k in 0..m {
        let s = inp.sigma[seq[k]];
        pref[k + 1] = pref[k] + u32::from(s.is_finite() && s > thr);
    }
    let is_cand = |k: usize| pref[k + 1] > pref[k];
    let mut starts: Vec<usize> = Vec::new();
    for k in 1..m {
        let (p, c) = (seq[k - 1], seq[k]);
        if rise(p, c) {
            starts.push(k);
        } else if fall(p, c) {
            // earliest pending start whose span [s, k) passes
            let mut accepted = None;
            for &s in &starts {
                let (mut a, mut b) = (s + cfg.after, k.saturating_sub(cfg.before));
                if b < a + 3 {
                    a = s;
                    b = k;
                }
                let q = (pref[b] - pref[a]) as f64 / (b - a) as f64;
                if q >= cfg.min_candidate_fraction
                    && q > 0.0
                    && (!use_int || intensity_dips(&inp, cfg, &seq, s, k))
                {
                    accepted = Some((s, q));
                    break;
                }
            }
            // A fall that closes no span (e.g. onto a nearer object seen through the pane) leaves
            // the starts open for a later fall.
            if let Some((s, q)) = accepted {
                starts.clear();
                apply_span(&inp, cfg, &seq, s, k, q, &is_cand, f1, &mut out);
            }
        }
    }
    out
}

/// Filter 2's intensity condition at span level: the median intensity inside the span is below
/// the medians of the `before` returns ahead of it and of the `after` returns behind it (intensity
/// falls at the start and rises at the end). Comparing medians rather than the two samples at each
/// jump keeps the test stable where the intensity already sinks over the returns next to the pane's
/// edge.
fn intensity_dips(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, e: usize) -> bool {
    let med = |a: usize, b: usize| -> f64 {
        let mut v: Vec<f32> = seq[a..b].iter().map(|&c| inp.intensity[c]).collect();
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, |x, y| x.total_cmp(y)).1 as f64
    };
    let inside = med(s, e);
    let before = med(s.saturating_sub(cfg.before.max(1)), s);
    let after = med(e, (e + cfg.after.max(1)).min(seq.len()));
    inside < before - cfg.intensity_step && inside < after - cfg.intensity_step
}

#[allow(clippy::too_many_arguments)]
fn apply_span(
    inp: &RingIn<'_>,
    cfg: &Config,
    seq: &[usize],
    s: usize,
    e: usize,
    q: f64,
    is_cand: &dyn Fn(usize) -> bool,
    f1: impl Fn(usize) -> f64,
    out: &mut RingOut,
) {
    let (c1, c2) = (seq[s - 1], seq[e]);
    let (x1, y1) = (inp.x[c1] as f64, inp.y[c1] as f64);
    let (x2, y2) = (inp.x[c2] as f64, inp.y[c2] as f64);
    let (d1, d2) = (inp.range[c1] as f64, inp.range[c2] as f64);
    let (ex, ey) = (x2 - x1, y2 - y1);
    let elen = ex.hypot(ey);
    let nspan = (e - (s - 1)) as f64;
    for k in s..e {
        if !(cfg.whole_span || is_cand(k)) {
            continue;
        }
        let c = seq[k];
        let raw = inp.range[c] as f64;
        let index_range = d1 + (d2 - d1) * (k - (s - 1)) as f64 / nspan;
        let mut corrected = index_range;
        if cfg.correction == Correction::Beam {
            let (px, py) = (inp.x[c] as f64, inp.y[c] as f64);
            let rho = px.hypot(py);
            if rho > 0.0 && elen > 0.0 {
                let (dx, dy) = (px / rho, py / rho);
                let den = dx * ey - dy * ex;
                // beam not within ~3° of the segment's direction
                if den.abs() > 0.05 * elen {
                    let t = (x1 * ey - y1 * ex) / den;
                    if t > 0.0 {
                        corrected = raw * t / rho;
                    }
                }
            }
        }
        let corrected = corrected.min(raw);
        if raw > 0.0 && corrected > 0.0 {
            out.corrections.push((c, (corrected / raw) as f32));
        }
        out.labels[c] = Label::BehindGlass as u8;
        out.prob[c] = (0.5 + 0.25 * (q + f1(c))) as f32;
    }
    out.spans.push(Span {
        ring: inp.ring,
        first_column: seq[s],
        last_column: seq[e - 1],
        points: e - s,
        d1_m: d1 as f32,
        d2_m: d2 as f32,
        width_m: elen as f32,
        candidate_fraction: q as f32,
    });
}

/// Threshold calibration (Eq. 1–3).
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Typical rolling σ of through-glass points (PCoG, [`Label::BehindGlass`]), m.
    pub sigma_glass_m: f64,
    /// Typical rolling σ of direct hits (PCoO, [`Label::Opaque`] and [`Label::Glass`]), m.
    pub sigma_object_m: f64,
    /// Trh = (σ_PCoG + σ_PCoO) / 2, m.
    pub threshold_m: f64,
    /// PCoG points used.
    pub glass_points: usize,
    /// PCoO points used.
    pub object_points: usize,
}

/// Calibrate the σ threshold from labelled frames: the rolling σ (the filter's window, edges as
/// the filter resolves them) of every labelled return is computed; each group's σ is the median
/// over its points (robust against the few windows that straddle depth edges); the threshold is
/// their mean (Eq. 3). `labels` holds one `rings × columns` label array per frame.
pub fn calibrate(frames: &[&Frame], labels: &[&[u8]], cfg: &Config) -> Result<Calibration> {
    if frames.len() != labels.len() {
        return Err(Error::input(
            "labels",
            format!("{} label arrays (one per frame)", frames.len()),
            labels.len(),
        ));
    }
    let mut g: Vec<f64> = Vec::new();
    let mut o: Vec<f64> = Vec::new();
    for (i, (f, l)) in frames.iter().zip(labels).enumerate() {
        f.validate()?;
        if l.len() != f.layer_len() {
            return Err(Error::input(
                &format!("labels[{i}]"),
                format!("{}×{} values", f.rings, f.columns),
                l.len(),
            ));
        }
        let edge = edge_for(f, cfg.edge, cfg.before + 1 + cfg.after);
        let sigma = stats::rolling_std(&f.range[..f.layer_len()], f.rings, f.columns, &cfg.window(edge))?;
        for (s, &lab) in sigma.iter().zip(l.iter()) {
            if !s.is_finite() {
                continue;
            }
            if lab == Label::BehindGlass as u8 {
                g.push(*s);
            } else if lab == Label::Opaque as u8 || lab == Label::Glass as u8 {
                o.push(*s);
            }
        }
    }
    if g.is_empty() || o.is_empty() {
        return Err(Error::input(
            "labels",
            "through-glass (BEHIND_GLASS) and direct-hit (OPAQUE/GLASS) returns",
            format!("{} and {}", g.len(), o.len()),
        ));
    }
    let med = |v: &mut Vec<f64>| -> f64 {
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
    };
    let (sg, so) = (med(&mut g), med(&mut o));
    Ok(Calibration {
        sigma_glass_m: sg,
        sigma_object_m: so,
        threshold_m: 0.5 * (sg + so),
        glass_points: g.len(),
        object_points: o.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall at 3 m along x = 3 (one ring, elevation 0) with a glass pane for |y| < 1: through
    /// the pane the beams return from a wall at x = 8 with range noise and low intensity.
    fn wall_frame(noise: f64) -> (Frame, Vec<bool>) {
        let cols = 400;
        let az: Vec<f32> = (0..cols).map(|c| -40.0 + 80.0 * c as f32 / cols as f32).collect();
        let mut range = vec![0f32; cols];
        let mut inten = vec![0f32; cols];
        let mut glass = vec![false; cols];
        let mut seed = 3u64;
        for c in 0..cols {
            let a = (az[c] as f64).to_radians();
            let y3 = 3.0 * a.tan();
            if y3.abs() < 1.0 {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                range[c] = (8.0 / a.cos() + noise * u) as f32;
                inten[c] = 10.0;
                glass[c] = true;
            } else {
                range[c] = (3.0 / a.cos()) as f32;
                inten[c] = 60.0;
            }
        }
        let mut f = Frame::from_ranges(range, az, vec![0.0]).unwrap();
        f.intensity = inten;
        (f, glass)
    }

    #[test]
    fn finds_the_pane_and_moves_points_onto_it() {
        let (f, glass) = wall_frame(0.3);
        let cfg = Config { threshold_m: 0.05, ..Config::default() };
        let d = detect(&f, &cfg).unwrap();
        assert_eq!(d.edge, Edge::Truncate);
        assert_eq!(d.spans.len(), 1);
        for c in 0..f.columns {
            assert_eq!(d.labels[c] == Label::BehindGlass as u8, glass[c], "column {c}");
            if glass[c] {
                let a = (f.azimuth_deg[c] as f64).to_radians();
                let truth = 3.0 / a.cos();
                assert!((d.range[c] as f64 - truth).abs() < 0.01, "{} vs {truth}", d.range[c]);
                assert!(d.glass_prob[c] > 0.5 && d.reconstructed[c] == 1);
            } else {
                assert!(d.glass_prob[c] < 0.5 && d.range[c] == d.raw_range[c]);
            }
        }
    }

    #[test]
    fn a_quiet_far_patch_is_not_glass() {
        // same geometry, no noise: the σ evidence is missing, the span is rejected
        let (f, _) = wall_frame(0.0);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        assert!(d.labels.iter().all(|&l| l == Label::Opaque as u8));
    }

    #[test]
    fn calibration_separates_the_groups() {
        let (f, glass) = wall_frame(0.3);
        let labels: Vec<u8> =
            glass.iter().map(|&g| if g { Label::BehindGlass as u8 } else { Label::Opaque as u8 }).collect();
        let c = calibrate(&[&f], &[&labels], &Config::default()).unwrap();
        assert!(c.sigma_glass_m > 0.05 && c.sigma_object_m < 0.03, "{c:?}");
        assert!((c.threshold_m - 0.5 * (c.sigma_glass_m + c.sigma_object_m)).abs() < 1e-12);
        assert!(calibrate(&[&f], &[&labels[..3]], &Config::default()).is_err());
    }
}
