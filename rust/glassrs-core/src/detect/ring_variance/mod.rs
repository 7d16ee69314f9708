//! Ring-variance glass filter with range correction (Tibebu et al. 2021, seed 001).
//!
//! Beams that pass through glass return from what lies behind it, and their range varies more
//! between neighbouring pulses of a ring than on a directly hit surface. The filter works on each
//! ring of a frame (return layer 0) on its own:
//!
//! 1. **Filter 1** (Algorithm 1): the rolling standard deviation σ of range over the window
//!    `before + 1 + after` (paper: 5 + 1 + 5) of every point ([`crate::kernels::rolling`]); σ > threshold
//!    makes the point a glass candidate (PCoG), otherwise it is opaque (PCoO).
//! 2. **Filter 2** (Algorithm 2): along the ring's sequence of returns (no-return samples are
//!    skipped) a *span* starts where range rises by more than `jump_abs_m + jump_rel · r` and ends
//!    where range falls by that much (also over two steps where neither step alone is a jump);
//!    intensity must fall into the span and rise out of it (the span's median intensity below the
//!    medians of the 3·`before` returns ahead and the 3·`after` returns behind it, by more than
//!    `intensity_step`); 80 % of its returns must lie behind the line through its ends and no run
//!    of 11 on it. A span is accepted when at least `min_candidate_fraction` of its interior points
//!    (those more than `after` / `before` samples from its ends, whose windows do not straddle the
//!    jumps) are candidates and its surroundings are √`transmission_ratio` times brighter, or when
//!    they are `transmission_ratio` times brighter (the pane's transmission loss). At each fall the
//!    earliest open start whose span passes is taken, then the longest span that still passes
//!    over the next falls and the earlier open starts (objects seen through the pane, and direct
//!    returns from it, make falls and rises inside one pane); a fall that closes no span leaves
//!    the starts open. Spans accepted on intensity alone, lying mostly on horizontal surfaces or
//!    extended are kept only where other spans of 2 other rings cover 70 % of their columns (an
//!    extended span falls back to its first closing). Candidates outside accepted spans go back to
//!    opaque. With `whole_span` every return of an accepted span is judged through glass, except
//!    those on the pane line, which are the pane itself (the paper keeps only the candidates:
//!    `whole_span = false`).
//! 3. **Correction** (Eq. 6, Algorithm 3): the span's ends D1 (the last return before the rise)
//!    and D2 (the first after the fall) lie on the pane's plane; each through-glass point is moved
//!    along its own beam onto the straight segment D1–D2 in the horizontal plane (exact for a
//!    vertical planar pane; [`Correction::Beam`]), or, with [`Correction::Index`], its range is
//!    the paper's linear interpolation D1 + (D2 − D1)·k/N by sample count. Beam mode falls back to
//!    Index where the segment is nearly parallel to the beam, and uses a least-squares line through
//!    the ends and up to 3 returns beside each when they are collinear within 3 cm. A pane set
//!    back in its opening lies behind its span's ends (on the wall face, or on the opening's
//!    reveal): where the spans of one pane have the wall face on both sides, their returns are
//!    moved onto that face shifted by the pane's depth behind it, from direct returns of the pane
//!    at a span's end, or else from where the reveal dims behind the pane (its transmission loss,
//!    pooled over the rings); the reveal returns behind that pane line were seen through the pane
//!    too and are labelled and moved likewise. Without such a cue the line through the ends stays.
//!    In a column where 3 rings were corrected, each is moved to their median horizontal
//!    distance. A corrected range never exceeds the raw one. Raw and corrected ranges and
//!    coordinates are both kept.
//! 4. **The floor behind a pane's foot** (no range jump there): in such a column, floor returns
//!    below the through-glass ones that lie more than `column_margin_m` beyond the pane are through
//!    glass too, and moved onto it.
//!
//! Labels: [`Label::BehindGlass`] for beams judged through glass, [`Label::Glass`] for returns on
//! the pane line inside an accepted span, [`Label::Opaque`] for other returns, [`Label::None`] for
//! no return. `glass_prob` per point: with z = σ/threshold, f = z²/(1 + z²) (½ at the threshold);
//! outside accepted spans p = f/2 (< ½); inside them p = ½ + (q + f)/4 where q is the span's
//! evidence (> ½); no return: 0.
//!
//! Edges: a frame covering a full rotation (not `partial`, azimuths spanning 360°) is a closed
//! ring (σ windows and spans continue across the seam); otherwise the ring is cut at its ends and a
//! span still open at the end is dropped. Scans without intensity (all values equal, e.g. a 2-D
//! scanner that reports none) use range-only jumps in filter 2.

#![allow(clippy::needless_range_loop)]

use std::mem::MaybeUninit;
use std::ops::Range;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::kernels::rolling::{self as stats, Edge, Window};
use crate::labels::Label;

/// Edge handling of a frame: decided from the frame, or forced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeMode {
    /// Wrap for full rotations, truncate otherwise.
    Auto,
    /// Always cut at the ring's ends.
    Truncate,
    /// Always a closed ring.
    Wrap,
}

/// Whether filter 2 uses intensity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntensityMode {
    /// Use it unless every return of the frame has the same intensity (no intensity channel).
    Auto,
    /// Always use it.
    Use,
    /// Range-only filter 2.
    Ignore,
}

/// How through-glass ranges are corrected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Correction {
    /// Each point moved along its beam onto the straight segment between the span's ends.
    Beam,
    /// The paper's Eq. 6: ranges interpolated linearly by sample count between the ends.
    Index,
}

/// Parameters of the filter (serde: the names of the fields, `#[serde(default)]`, unknown names
/// rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// The span's median intensity times this must stay below the intensity around it (≥ 1).
    pub intensity_ratio: f64,
    /// A span whose surroundings are at least this many times brighter than it (median
    /// intensities) is accepted without the σ evidence: a beam through glass loses the round-trip
    /// transmittance T² of the pane (0 disables this rule; else > 1).
    pub transmission_ratio: f64,
    /// Intensity use in filter 2.
    pub intensity: IntensityMode,
    /// Share of candidates among a span's interior points for the span to be accepted.
    pub min_candidate_fraction: f64,
    /// Judge every return of an accepted span through glass (else only its candidates).
    pub whole_span: bool,
    /// Correction mode.
    pub correction: Correction,
    /// Below the lowest through-glass return of a column, a return whose horizontal distance lies
    /// more than this beyond the pane's met the floor (or an object) behind the same pane, m
    /// (≈ 2σ of the range noise).
    pub column_margin_m: f64,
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
            intensity_ratio: 1.0,
            transmission_ratio: 1.5,
            intensity: IntensityMode::Auto,
            min_candidate_fraction: 0.5,
            whole_span: true,
            correction: Correction::Beam,
            column_margin_m: 0.05,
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
        if !(self.column_margin_m.is_finite() && self.column_margin_m >= 0.0) {
            return Err(Error::input("column_margin_m", "a finite value ≥ 0", self.column_margin_m));
        }
        if !(self.intensity_step.is_finite() && self.intensity_step >= 0.0) {
            return Err(Error::input("intensity_step", "a finite value ≥ 0", self.intensity_step));
        }
        if !(self.intensity_ratio.is_finite() && self.intensity_ratio >= 1.0) {
            return Err(Error::input("intensity_ratio", "a finite value ≥ 1", self.intensity_ratio));
        }
        if !(self.transmission_ratio.is_finite()
            && (self.transmission_ratio == 0.0 || self.transmission_ratio > 1.0))
        {
            return Err(Error::input(
                "transmission_ratio",
                "0 or a finite value > 1",
                self.transmission_ratio,
            ));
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

/// Result of the filter on one frame: the common [`Detection`](crate::detect::Detection) fields and
/// the filter's own (σ, spans); per-point arrays are `rings × columns` (layer 0).
#[derive(Debug, Clone)]
pub struct Output {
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
    /// Whether the range was corrected onto the pane.
    pub reconstructed: Vec<bool>,
    /// Rolling σ of range, m (NaN where the window has too few returns): the float32 root of the
    /// float64 variance rounded to float32, as [`stats::rolling`] gives it; filters 1 and 2 read
    /// these values.
    pub sigma: Vec<f32>,
    /// Accepted spans.
    pub spans: Vec<Span>,
    /// Edge handling used.
    pub edge: Edge,
    /// Whether filter 2 used intensity.
    pub used_intensity: bool,
}

impl From<Output> for crate::detect::Detection {
    fn from(o: Output) -> Self {
        crate::detect::Detection {
            rings: o.rings,
            columns: o.columns,
            labels: o.labels,
            glass_prob: o.glass_prob,
            range: o.range,
            raw_range: o.raw_range,
            x: o.x,
            y: o.y,
            z: o.z,
            reconstructed: o.reconstructed,
        }
    }
}

/// The filter behind the common interface (single-frame: no state, the pose is not used).
#[derive(Debug, Clone, Default)]
pub struct RingVariance {
    pub config: Config,
}

impl crate::detect::Detector for RingVariance {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(
        &mut self,
        frame: &Frame,
        _pose: Option<&crate::frame::Pose>,
    ) -> Result<crate::detect::Detection> {
        detect(frame, &self.config).map(Into::into)
    }
}

/// The registry entry of the filter.
pub const METHOD: crate::detect::Method = crate::detect::Method {
    name: "ring",
    module: "ring_variance",
    summary: "ring-variance filter (Tibebu et al. 2021): range σ along each ring, span confirmation, range correction",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config = crate::detect::parse_config("ring", v, Config::validate)?;
        Ok(Box::new(RingVariance { config }))
    },
};

/// Whether a frame covers a full rotation: not partial, and its azimuths sweep 360° (within 1.5
/// column steps).
pub fn is_full_rotation(frame: &Frame) -> bool {
    let az = &frame.azimuth_deg;
    if frame.partial || az.len() < 8 {
        return false;
    }
    sweeps_full_turn(az)
}

built_for_the_cpu! {
    /// [`sweeps_full_turn_body`], built for the CPU.
    fn sweeps_full_turn(az: &[f32]) -> bool => sweeps_full_turn_body
}

/// [`is_full_rotation`]'s test of the azimuths (at least 2). The sweep: the sum of the column
/// steps, each wrapped into (−180°, 180°]; the step: their median magnitude. The test `|sweep| +
/// step ≥ 360° − 1.5 step` grows with the step, so the median passes it when no more than half
/// the steps fail it: they are counted, not sorted.
#[inline(always)]
fn sweeps_full_turn_body(az: &[f32]) -> bool {
    let (a0, a1, m) = (&az[..az.len() - 1], &az[1..], az.len() - 1);
    // (azimuths within [0°, 360°), the usual case, step by less than 360°: their steps are
    // wrapped without the remainder's division, 8 at a time without a branch)
    let usual = az.iter().fold(true, |a, &v| a & (0.0..360.0).contains(&v));
    let sweep = if usual {
        let mut lanes = [0f64; 8];
        for (c0, c1) in a0.chunks_exact(8).zip(a1.chunks_exact(8)) {
            for l in 0..8 {
                lanes[l] += az_step(c0[l], c1[l], true);
            }
        }
        let tail = m / 8 * 8;
        lanes.iter().sum::<f64>() + (tail..m).map(|k| az_step(a0[k], a1[k], true)).sum::<f64>()
    } else {
        (0..m).map(|k| az_step(a0[k], a1[k], false)).sum::<f64>()
    };
    // (the azimuths are finite, and so are the steps and the sweep)
    let fails = |d: f64| usize::from(sweep.abs() + d.abs() < 360.0 - 1.5 * d.abs());
    let fails: usize = a0.iter().zip(a1).map(|(&p, &c)| fails(az_step(p, c, usual))).sum();
    fails <= m / 2
}

/// The step from azimuth `a0` to `a1`, wrapped into (−180°, 180°] (`near`: they differ by less
/// than 360°).
#[inline(always)]
fn az_step(a0: f32, a1: f32, near: bool) -> f64 {
    let d = a1 as f64 - a0 as f64;
    let r = if near || d.abs() < 360.0 { d } else { d % 360.0 };
    let d = if r < 0.0 { r + 360.0 } else { r };
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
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

/// Working arrays of [`detect`] (`rings × columns` each, only the first frame's worth used),
/// kept per thread between frames: about 0.26 MB a VLP-16 frame, which fresh allocations would
/// page-fault in again on every frame.
#[derive(Default)]
struct Work {
    /// Horizontal distance of every return, m.
    rho: Vec<f32>,
    /// Whether the return lies on a near-horizontal surface.
    horiz: Vec<bool>,
    /// The corrected/raw range ratio of a through-glass return, NaN for a return not moved.
    scale: Vec<f32>,
}

impl Work {
    /// The three arrays, `n` values each (contents left from an earlier frame: every value is
    /// written before it is read).
    fn arrays(&mut self, n: usize) -> (&mut [f32], &mut [bool], &mut [f32]) {
        if self.rho.len() < n {
            self.rho.resize(n, 0.0);
            self.horiz.resize(n, false);
            self.scale.resize(n, f32::NAN);
        }
        (&mut self.rho[..n], &mut self.horiz[..n], &mut self.scale[..n])
    }
}

thread_local! {
    static WORK: std::cell::RefCell<Work> = std::cell::RefCell::new(Work::default());
}

/// Run `f` with this thread's [`Work`] (a fresh one where it is in use: a thread waiting inside
/// one frame's parallel loop may run another frame's `detect` of `detect_many`).
fn with_work<R>(f: impl FnOnce(&mut Work) -> R) -> R {
    WORK.with(|cell| match cell.try_borrow_mut() {
        Ok(mut w) => f(&mut w),
        Err(_) => f(&mut Work::default()),
    })
}

/// Run the filter on one frame (its rings in parallel).
pub fn detect(frame: &Frame, cfg: &Config) -> Result<Output> {
    detect_one(frame, cfg, true)
}

/// [`detect`], its rings in parallel or not (frames already run in parallel).
fn detect_one(frame: &Frame, cfg: &Config, parallel: bool) -> Result<Output> {
    cfg.validate()?;
    frame.validate()?;
    let (rings, cols) = (frame.rings, frame.columns);
    let n = rings * cols;
    let win_len = cfg.before + 1 + cfg.after;
    let edge = edge_for(frame, cfg.edge, win_len);
    let win = cfg.window(edge);
    win.validate(cols)?;
    let used_intensity = match cfg.intensity {
        IntensityMode::Use => true,
        IntensityMode::Ignore => false,
        IntensityMode::Auto => has_intensity(frame),
    };
    // (filled ring by ring in `detect_with`: allocated, not zeroed)
    let det = Output {
        rings,
        columns: cols,
        labels: Vec::with_capacity(n),
        glass_prob: Vec::with_capacity(n),
        range: Vec::with_capacity(n),
        raw_range: Vec::with_capacity(n),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        z: Vec::with_capacity(n),
        reconstructed: Vec::with_capacity(n),
        sigma: Vec::with_capacity(n),
        spans: Vec::new(),
        edge,
        used_intensity,
    };
    if cols == 0 {
        return Ok(det);
    }
    // (one hand-over to the thread pool for the whole frame, not one per parallel loop)
    rayon::scope(|_| with_work(|w| detect_with(frame, cfg, &win, det, w, parallel)))
}

/// Rings taken together by the first parallel loop of [`detect`] (σ of several rings in one call
/// of the rolling statistics).
const RING_GROUP: usize = 4;

/// A group of consecutive rings' part of the per-return arrays: the outputs, written once, and
/// the working arrays.
struct RingGroup<'a> {
    labels: &'a mut [MaybeUninit<u8>],
    prob: &'a mut [MaybeUninit<f32>],
    sigma: &'a mut [MaybeUninit<f32>],
    rho: &'a mut [f32],
    horiz: &'a mut [bool],
    scale: &'a mut [f32],
}

/// `src` written into `dst` (as long).
fn copy_into<T: Copy>(dst: &mut [MaybeUninit<T>], src: &[T]) {
    assert_eq!(dst.len(), src.len());
    // SAFETY: `dst` and `src` hold as many values and do not overlap (`dst` is exclusive);
    // `MaybeUninit<T>` has the layout of T.
    unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), dst.as_mut_ptr().cast::<T>(), src.len()) };
}

/// `dst` filled with `v`; the values written.
fn filled<T: Copy>(dst: &mut [MaybeUninit<T>], v: T) -> &mut [T] {
    for d in dst.iter_mut() {
        d.write(v);
    }
    // SAFETY: every value was just written (`MaybeUninit<T>` has the layout of T).
    unsafe { &mut *(dst as *mut [MaybeUninit<T>] as *mut [T]) }
}

/// The first `n` (unwritten) values of an empty vector's capacity.
fn unwritten<T>(v: &mut Vec<T>, n: usize) -> &mut [MaybeUninit<T>] {
    v.clear();
    v.reserve(n);
    &mut v.spare_capacity_mut()[..n]
}

/// [`detect`] after the checks, with `det` holding empty outputs of the frame's size.
fn detect_with(
    frame: &Frame,
    cfg: &Config,
    win: &Window,
    mut det: Output,
    w: &mut Work,
    parallel: bool,
) -> Result<Output> {
    // (a task that is never split runs on this thread)
    let min_len = if parallel { 1 } else { usize::MAX };
    let (rings, cols) = (frame.rings, frame.columns);
    let n = rings * cols;
    let (edge, used_intensity) = (det.edge, det.used_intensity);
    let (rho, horiz, scale) = w.arrays(n);
    let (range, z) = (&frame.range[..n], &frame.z[..n]);
    let inv_thr = 1.0 / cfg.threshold_m;
    // Per group of rings, in parallel: σ (filter 1) and the default labels (every return opaque
    // with p = f/2, no return NONE with 0), ρ, the horizontal-surface test and no ratio of a move
    // (NaN); the heights of the horizontal returns below the sensor.
    let below = {
        let d = &mut det;
        let gl = RING_GROUP * cols;
        let mut labels = unwritten(&mut d.labels, n).chunks_mut(gl);
        let mut prob = unwritten(&mut d.glass_prob, n).chunks_mut(gl);
        let mut sigma = unwritten(&mut d.sigma, n).chunks_mut(gl);
        let (mut rho, mut horiz, mut scale) =
            (rho.chunks_mut(gl), horiz.chunks_mut(gl), scale.chunks_mut(gl));
        // (every array has the same number of groups: the groups end together)
        let parts: Vec<RingGroup<'_>> = std::iter::from_fn(|| {
            Some(RingGroup {
                labels: labels.next()?,
                prob: prob.next()?,
                sigma: sigma.next()?,
                rho: rho.next()?,
                horiz: horiz.next()?,
                scale: scale.next()?,
            })
        })
        .collect();
        parts
            .into_par_iter()
            .enumerate()
            .with_min_len(min_len)
            .map(|(g, a)| ring_prologue(&Prologue { frame, win, inv_thr }, g * RING_GROUP, a))
            .collect::<Result<Vec<Vec<f32>>>>()?
    };
    // SAFETY: each vector has capacity for `n` values (`unwritten`), and `ring_prologue` wrote all
    // values of every group's part of each, for all groups (it returned no error).
    unsafe {
        det.labels.set_len(n);
        det.glass_prob.set_len(n);
        det.sigma.set_len(n);
    }
    // the floor height: the median height of the horizontal returns below the sensor
    let mut below: Vec<f32> = below.concat();
    let floor = (rings >= 2 && below.len() >= 20).then(|| {
        let mid = below.len() / 2;
        *below.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
    });
    let (rho, sigma): (&[f32], &[f32]) = (rho, &det.sigma);
    let per_ring: Vec<RingOut> = horiz
        .par_chunks_mut(cols)
        .enumerate()
        .with_min_len(min_len.max(4))
        .map(|(r, horiz)| {
            let o = r * cols;
            // returns within 5 cm of the floor's height count as horizontal too, so the floor's
            // edge at the foot of a wall is included
            if let Some(floor) = floor {
                for ((h, rv), zi) in horiz.iter_mut().zip(&range[o..o + cols]).zip(&z[o..o + cols]) {
                    *h |= rv.is_finite() & ((zi - floor).abs() < 0.05);
                }
            }
            ring_filter(
                RingIn {
                    ring: r,
                    range: &frame.range[o..o + cols],
                    intensity: &frame.intensity[o..o + cols],
                    x: &frame.x[o..o + cols],
                    y: &frame.y[o..o + cols],
                    rho: &rho[o..o + cols],
                    sigma: &sigma[o..o + cols],
                    horiz,
                },
                cfg,
                edge,
                used_intensity,
            )
        })
        .collect();
    let (horiz, scale): (&[bool], &mut [f32]) = (horiz, scale);
    // The spans confirmed across rings and the ratios by which their through-glass returns are
    // moved onto the panes; meanwhile, on another thread, the outputs' copies of the frame's range
    // (twice: corrected and raw) and coordinates, to which the moves are applied last.
    let Output { labels, glass_prob, spans, range: out_range, raw_range, x, y, z, reconstructed, .. } =
        &mut det;
    let confirm = || confirm_spans(frame, cfg, rho, per_ring, labels, glass_prob, spans, scale);
    let mut copy = || copy_frame(frame, [out_range, raw_range, x, y, z], reconstructed);
    let (mut blocks, ()) = if parallel { rayon::join(confirm, copy) } else { (confirm(), copy()) };
    let runs = settle_columns(
        &Columns { frame, rho, horiz, margin: cfg.column_margin_m },
        Marks { labels: &mut det.labels, prob: &mut det.glass_prob, scale, blocks: &mut blocks },
    );
    // the moves applied to the outputs' copies, per group of rings in parallel, over the runs of
    // columns only
    let scale: &[f32] = scale;
    let gl = RING_GROUP * cols;
    let d = &mut det;
    d.range
        .par_chunks_mut(gl)
        .zip(d.x.par_chunks_mut(gl))
        .zip(d.y.par_chunks_mut(gl))
        .zip(d.z.par_chunks_mut(gl))
        .zip(d.reconstructed.par_chunks_mut(gl))
        .enumerate()
        .with_min_len(min_len)
        .for_each(|(g, ((((range, x), y), z), rec))| {
            apply_moves(scale, cols, &runs, g * gl, [range, x, y, z], rec)
        });
    Ok(det)
}

/// The accepted spans of `per_ring` confirmed across rings (labels and probabilities written into
/// `labels` and `prob`, the spans kept added to `spans`), and the corrected/raw range ratios of
/// their through-glass returns written into `scale` ([`recessed_corrections`]). Returns, per block
/// of [`BLOCK`] columns, whether any of its returns was given a ratio.
#[allow(clippy::too_many_arguments)]
fn confirm_spans(
    frame: &Frame,
    cfg: &Config,
    rho: &[f32],
    per_ring: Vec<RingOut>,
    labels: &mut [u8],
    prob: &mut [f32],
    spans: &mut Vec<Span>,
    scale: &mut [f32],
) -> Vec<bool> {
    let (rings, cols) = (frame.rings, frame.columns);
    // Columns covered by spans that lie mostly on vertical surfaces. A span mostly on a horizontal
    // surface (floor or ceiling seen through a pane, but also floor between objects, dim and noisy
    // at grazing incidence) is kept only where such spans of other rings cover at least
    // `FLOOR_SUPPORT` of its columns: a pane is vertical and also shows on the rings whose beams
    // meet vertical surfaces behind it.
    // Spans extended over objects seen through a pane need that support too, and give none.
    let mut support = vec![0u16; cols];
    for ro in &per_ring {
        for sp in ro.points.iter().filter(|sp| sp.supports()) {
            for &c in &sp.cols {
                support[c] = support[c].saturating_add(1);
            }
        }
    }
    let mut kept_spans: Vec<(usize, SpanPoints)> = Vec::new();
    for (r, ro) in per_ring.into_iter().enumerate() {
        let o = r * cols;
        for sp in ro.points {
            // (frames with too few rings to confirm anything, e.g. 2-D scans, are exempt)
            let confirmed = |sp: &SpanPoints| {
                // own contribution to `support`
                let own = u16::from(sp.supports());
                !(sp.on_floor || sp.by_intensity || sp.extended)
                    || rings <= MIN_SUPPORT_RINGS as usize
                    || sp.cols.iter().filter(|&&c| support[c] >= own + MIN_SUPPORT_RINGS).count() as f64
                        >= FLOOR_SUPPORT * sp.cols.len() as f64
            };
            // an extended span without support falls back to the span as first closed
            let kept =
                if confirmed(&sp) { Some(sp) } else { sp.fallback.map(|b| *b).filter(|b| confirmed(b)) };
            if let Some(sp) = kept {
                for ((&c, &p), &l) in sp.cols.iter().zip(&sp.prob).zip(&sp.labels) {
                    labels[o + c] = l;
                    prob[o + c] = p;
                }
                spans.push(sp.span.clone());
                kept_spans.push((o, sp));
            }
        }
    }
    let mut blocks = vec![false; cols.div_ceil(BLOCK)];
    recessed_corrections(frame, rho, &kept_spans, cfg, Marks { labels, prob, scale, blocks: &mut blocks });
    blocks
}

/// The outputs' copies of the frame's range (twice: corrected and raw) and coordinates, and the
/// reconstructed flags (all false).
fn copy_frame(frame: &Frame, copies: [&mut Vec<f32>; 5], reconstructed: &mut Vec<bool>) {
    let n = frame.rings * frame.columns;
    let sources = [&frame.range, &frame.range, &frame.x, &frame.y, &frame.z];
    for (dst, src) in copies.into_iter().zip(sources) {
        copy_into(unwritten(dst, n), &src[..n]);
        // SAFETY: the vector has capacity for `n` values (`unwritten`), all just written.
        unsafe { dst.set_len(n) };
    }
    filled(unwritten(reconstructed, n), false);
    // SAFETY: as above.
    unsafe { reconstructed.set_len(n) };
}

/// Columns marked together for [`settle_columns`], which takes each run of marked blocks as one
/// (16: one AVX-512 vector of float32 values).
const BLOCK: usize = 16;

/// What [`settle_columns`] reads besides its [`Marks`]: the frame, ρ, the horizontal-surface
/// test and the floor margin.
struct Columns<'a> {
    frame: &'a Frame,
    rho: &'a [f32],
    horiz: &'a [bool],
    margin: f64,
}

built_for_the_cpu! {
    /// The moves of the through-glass returns onto their panes, column by column: on entry
    /// `m.scale` holds the corrected/raw range ratio each span gave its returns (NaN for the
    /// others), on return the ratio by which each return is moved (NaN for those not moved).
    ///
    /// 1. A pane is vertical: in one column its horizontal distance is the same on every ring.
    ///    Where at least [`MIN_COLUMN_RINGS`] rings corrected a return in a column, each is moved
    ///    to the median of their corrected horizontal distances (robust against a ring whose span
    ///    ends lie behind the pane or off it), never beyond its raw range. Elsewhere a corrected
    ///    return keeps its span's ratio.
    /// 2. A pane stands on the floor: going down such a column from its through-glass returns,
    ///    each floor return (on a horizontal surface) of the next rings whose horizontal distance
    ///    lies more than `margin` beyond the pane's met the floor behind the same pane — the floor
    ///    behind a pane's foot continues the floor before it without a range jump, so these rings
    ///    show no span. They are labelled through glass, with the probability of the
    ///    through-glass return above, and moved onto the pane; any other return ends the walk
    ///    until the next through-glass one.
    ///
    /// Only the blocks of [`BLOCK`] columns marked in `m.blocks` hold moves; returns the runs of
    /// such blocks' columns. The columns of a run are taken together, ring by ring (vector loops
    /// along the ring), and the medians come from a sorting network over the rings.
    fn settle_columns(c: &Columns<'_>, m: Marks<'_>) -> Vec<Range<usize>> => settle_columns_body
}

#[inline(always)]
fn settle_columns_body(c: &Columns<'_>, mut m: Marks<'_>) -> Vec<Range<usize>> {
    // (runs of marked blocks taken together: the loops over their columns vectorise)
    let mut runs = Vec::new();
    let mut b = 0;
    while b < m.blocks.len() {
        let e = b + m.blocks[b..].iter().take_while(|&&on| on).count();
        if e > b {
            let run = b * BLOCK..(e * BLOCK).min(c.frame.columns);
            settle_run(c, run.clone(), &mut m);
            runs.push(run);
        }
        b = e + 1;
    }
    runs
}

/// [`settle_columns`] on the columns `run`.
#[inline(always)]
fn settle_run(c: &Columns<'_>, run: Range<usize>, m: &mut Marks<'_>) {
    let (rings, cols) = (c.frame.rings, c.frame.columns);
    let (c0, w) = (run.start, run.len());
    // Each column's median: the value at position n/2 of its n corrected distances ordered by
    // `total_cmp`, as `mid_value` gives it. (Per ring, the order keys of the corrected horizontal
    // distances, the missing ones' after every value's; the rings padded to a power of two for
    // the sort.)
    let mut keys = vec![i32::MAX; rings.next_power_of_two() * w];
    let mut count = vec![0u32; w];
    for (r, key) in keys.chunks_mut(w).take(rings).enumerate() {
        let o = r * cols + c0;
        for (((key, n), &k), &p) in
            key.iter_mut().zip(&mut count).zip(&m.scale[o..o + w]).zip(&c.rho[o..o + w])
        {
            let on = !k.is_nan();
            *key = if on { total_key(p * k) } else { i32::MAX };
            *n += u32::from(on);
        }
    }
    sort_rows(&mut keys, w);
    let pane: Vec<f32> = count
        .iter()
        .enumerate()
        .map(|(l, &n)| {
            let n = n as usize;
            if n >= MIN_COLUMN_RINGS {
                f32::from_bits(total_key_inv(keys[n / 2 * w + l]) as u32)
            } else {
                f32::NAN
            }
        })
        .collect();
    // From the top ring down: the moves, and the walk down the columns with a pane (per column,
    // the probability of the through-glass return above, once one is met).
    let (mut donor, mut walking) = (vec![0f32; w], vec![false; w]);
    for r in (0..rings).rev() {
        let o = r * cols + c0;
        let row = Row { rv: &c.frame.range[o..o + w], p: &c.rho[o..o + w], h: &c.horiz[o..o + w] };
        let (lab, prob, k) = (&mut m.labels[o..o + w], &mut m.prob[o..o + w], &mut m.scale[o..o + w]);
        walk_row(c.margin, &pane, &row, lab, prob, k, &mut donor, &mut walking);
    }
}

/// One ring's part of a run of columns, as [`settle_run`] reads it: range, ρ and the
/// horizontal-surface test.
struct Row<'a> {
    rv: &'a [f32],
    p: &'a [f32],
    h: &'a [bool],
}

/// One ring of [`settle_run`]: the ratios `k` given by the spans made those of the moves, and
/// the walk down the columns (`donor`, `walking`: its state per column).
/// (A function of its own: its slices, arguments, do not alias, so the loop vectorises without
/// checks; every slice as long as `pane`, every step a selection, no branch.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn walk_row(
    margin: f64,
    pane: &[f32],
    row: &Row<'_>,
    lab: &mut [u8],
    prob: &mut [f32],
    k: &mut [f32],
    donor: &mut [f32],
    walking: &mut [bool],
) {
    let w = pane.len();
    let (rv, p, h) = (&row.rv[..w], &row.p[..w], &row.h[..w]);
    let (lab, prob, k, donor, walking) =
        (&mut lab[..w], &mut prob[..w], &mut k[..w], &mut donor[..w], &mut walking[..w]);
    let (through, glass) = (Label::BehindGlass as u8, Label::Glass as u8);
    for l in 0..w {
        let m = pane[l];
        let walked = m.is_finite();
        // (both ratios computed for every return, then selected)
        let (mf, pf) = (f64::from(m), f64::from(p[l]));
        let (to_pane, to_floor) = ((m / p[l]).min(1.0), (mf / pf) as f32);
        // (a return whose ρ is NaN is walked as one beyond the pane, as the comparison says)
        let seen = walked & rv[l].is_finite() & ((p[l] > 0.0) | p[l].is_nan());
        // (each value read once, then the new ones selected: selecting between the slices
        // instead would make the reads indirect, and the loop not vectorise)
        let (pr, d0, lb, wk, kl) = (prob[l], donor[l], lab[l], walking[l], k[l]);
        let glassy = (lb == through) | (lb == glass);
        let floor = seen & !glassy & wk & h[l] & (pf > mf + margin);
        let d = if seen & glassy { pr } else { d0 };
        donor[l] = d;
        prob[l] = if floor { d } else { pr };
        lab[l] = if floor { through } else { lb };
        walking[l] = if seen { glassy | floor } else { wk };
        // a corrected return: onto its column's pane; a floor return: onto the pane
        let onto = if walked & (p[l] > 0.0) { to_pane } else { kl };
        k[l] = if !kl.is_nan() {
            onto
        } else if floor {
            to_floor
        } else {
            f32::NAN
        };
    }
}

built_for_the_cpu! {
    /// The moves of [`settle_columns`] (`scale`: the ratio of each return, NaN for those not
    /// moved, over the runs of columns `runs`) applied to the outputs' copies of one group of
    /// rings (`out`, from return `o` of the frame on): range and coordinates multiplied by the
    /// ratio, the return marked reconstructed.
    fn apply_moves(
        scale: &[f32],
        cols: usize,
        runs: &[Range<usize>],
        o: usize,
        out: [&mut [f32]; 4],
        rec: &mut [bool],
    ) -> () => apply_moves_body
}

#[inline(always)]
fn apply_moves_body(
    scale: &[f32],
    cols: usize,
    runs: &[Range<usize>],
    o: usize,
    mut out: [&mut [f32]; 4],
    rec: &mut [bool],
) {
    for r in 0..rec.len() / cols {
        for run in runs {
            let (a, b) = (r * cols + run.start, r * cols + run.end);
            let s = &scale[o + a..o + b];
            for v in out.iter_mut() {
                for (v, &s) in v[a..b].iter_mut().zip(s) {
                    *v = if s.is_nan() { *v } else { *v * s };
                }
            }
            for (rec, &s) in rec[a..b].iter_mut().zip(s) {
                *rec |= !s.is_nan();
            }
        }
    }
}

/// The key of `v` whose integer order is that of `f32::total_cmp`: the bit pattern, its other bits
/// flipped where the sign bit is set.
#[inline(always)]
fn total_key(v: f32) -> i32 {
    let b = v.to_bits() as i32;
    b ^ (((b >> 31) as u32) >> 1) as i32
}

/// The bit pattern of the value whose [`total_key`] is `k` (the same flip).
#[inline(always)]
fn total_key_inv(k: i32) -> i32 {
    k ^ (((k >> 31) as u32) >> 1) as i32
}

/// Each column of `keys` (rows of `w` values, a power of two of them) sorted ascending down
/// the rows: a bitonic sorting network, whose compare-exchanges are a minimum and a maximum of
/// two rows.
#[inline(always)]
fn sort_rows(keys: &mut [i32], w: usize) {
    let n = keys.len() / w;
    debug_assert!(n.is_power_of_two() && n * w == keys.len());
    let mut k = 2;
    while k <= n {
        let mut j = k / 2;
        while j > 0 {
            for i in (0..n).filter(|&i| i & j == 0) {
                // rows i and i + j: ascending where bit k of i is clear, descending elsewhere
                let (head, tail) = keys.split_at_mut((i + j) * w);
                let (a, b) = (&mut head[i * w..(i + 1) * w], &mut tail[..w]);
                let up = i & k == 0;
                for (a, b) in a.iter_mut().zip(b.iter_mut()) {
                    let (lo, hi) = ((*a).min(*b), (*a).max(*b));
                    (*a, *b) = if up { (lo, hi) } else { (hi, lo) };
                }
            }
            j /= 2;
        }
        k *= 2;
    }
}

/// Run the filter on many frames in parallel.
pub fn detect_many(frames: &[&Frame], cfg: &Config) -> Result<Vec<Output>> {
    // the rings of a frame in parallel too only where there are fewer frames than threads
    let parallel = frames.len() < rayon::current_num_threads();
    frames.par_iter().map(|f| detect_one(f, cfg, parallel)).collect()
}

struct RingIn<'a> {
    ring: usize,
    range: &'a [f32],
    intensity: &'a [f32],
    x: &'a [f32],
    y: &'a [f32],
    /// Horizontal distance of each return, m.
    rho: &'a [f32],
    sigma: &'a [f32],
    horiz: &'a [bool],
}

built_for_the_cpu! {
    /// The group of rings from `r0` on: σ (filter 1), default labels (every return opaque with
    /// p = f/2, no return NONE with 0), ρ, whether each return lies on a horizontal surface by its
    /// neighbours in the column, and no ratio of a move (NaN); returns the heights of those below
    /// the sensor.
    fn ring_prologue(c: &Prologue<'_>, r0: usize, a: RingGroup<'_>) -> Result<Vec<f32>> => ring_prologue_body
}

/// What [`ring_prologue`] needs of the call: the frame, σ's window, 1/threshold.
struct Prologue<'a> {
    frame: &'a Frame,
    win: &'a Window,
    inv_thr: f64,
}

#[inline(always)]
fn ring_prologue_body(c: &Prologue<'_>, r0: usize, a: RingGroup<'_>) -> Result<Vec<f32>> {
    let (frame, win, inv_thr) = (c.frame, c.win, c.inv_thr);
    let cols = frame.columns;
    let (o, m) = (r0 * cols, a.rho.len());
    let rows = &frame.range[o..o + m];
    // (σ: the float32 root of the float64 variance, in the output's type)
    let sigma = filled(a.sigma, 0.0);
    stats::rolling::<f32, f32>(rows, m / cols, cols, win, None, Some(&mut *sigma))?;
    // (branch-free, one array at a time: the loops vectorise)
    for (l, rv) in a.labels.iter_mut().zip(rows) {
        l.write(if rv.is_finite() { Label::Opaque as u8 } else { Label::None as u8 });
    }
    for ((p, rv), &s) in a.prob.iter_mut().zip(rows).zip(&*sigma) {
        p.write(if rv.is_finite() { (0.5 * filter1(s.into(), inv_thr)) as f32 } else { 0.0 });
    }
    ring_rho(&frame.x[o..o + m], &frame.y[o..o + m], a.rho);
    a.scale.fill(f32::NAN);
    // Whether each return lies on a near-horizontal surface (floor, ceiling, table top), judged
    // from the returns of the rings above and below in the same column: with either, the height
    // differs by less than half the horizontal distance (slope below ~27°); a vertical surface
    // (wall, pane, object) gives the opposite. A frame of one ring has none.
    // (first each ring's test with the ring above; then from the group's top ring down, each adds
    // the test of the ring below, still unchanged; the group's first ring that with the ring
    // below the group. The rings' ρ is in `a.rho`, that of the rings just outside the group is
    // computed here.)
    let g = m / cols;
    let rho_of = |r: usize| {
        let mut v = vec![0f32; cols];
        ring_rho(&frame.x[r * cols..(r + 1) * cols], &frame.y[r * cols..(r + 1) * cols], &mut v);
        v
    };
    let rho_top = (r0 + g < frame.rings).then(|| rho_of(r0 + g));
    for (k, up) in a.horiz.chunks_mut(cols).enumerate() {
        let above = if k + 1 < g { Some(&a.rho[(k + 1) * cols..(k + 2) * cols]) } else { rho_top.as_deref() };
        match above {
            Some(above) => flat_above(frame, r0 + k, &a.rho[k * cols..(k + 1) * cols], above, up),
            None => up.fill(false),
        }
    }
    for k in (1..g).rev() {
        let (lo, hi) = a.horiz.split_at_mut(k * cols);
        for (h, u) in hi[..cols].iter_mut().zip(&lo[(k - 1) * cols..]) {
            *h |= *u;
        }
    }
    if r0 > 0 {
        let mut up = vec![false; cols];
        flat_above(frame, r0 - 1, &rho_of(r0 - 1), &a.rho[..cols], &mut up);
        for (h, u) in a.horiz[..cols].iter_mut().zip(&up) {
            *h |= *u;
        }
    }
    // the heights of those below the sensor (the frame's floor is their median)
    // (64 returns tested at once without a branch, those of a block with one picked out)
    let mut below = Vec::new();
    for (h, z) in a.horiz.chunks(64).zip(frame.z[o..o + m].chunks(64)) {
        if h.iter().zip(z).fold(false, |a, (&h, &z)| a | (h & (z < 0.0))) {
            below.extend(h.iter().zip(z).filter(|&(&h, &z)| h & (z < 0.0)).map(|(_, &z)| z));
        }
    }
    Ok(below)
}

/// Horizontal distance of each return, m.
#[inline(always)]
fn ring_rho(x: &[f32], y: &[f32], rho: &mut [f32]) {
    for ((p, &x), &y) in rho.iter_mut().zip(x).zip(y) {
        // (both products of f32 values are exact in f64, their sum rounded once to f32, then the
        // float32 root: within one float32 ulp of the exact distance, the precision of x and y)
        *p = ((x as f64 * x as f64 + y as f64 * y as f64) as f32).sqrt();
    }
}

/// Whether each return of ring `r` (horizontal distances `rho`) and the one of ring `r + 1` in its
/// column (`rho_up`) lie on a flat surface: their heights differ by less than half their
/// horizontal distances (the test is symmetric, so it serves both rings).
#[inline(always)]
fn flat_above(frame: &Frame, r: usize, rho: &[f32], rho_up: &[f32], up: &mut [bool]) {
    let cols = frame.columns;
    let (o, a) = (r * cols, (r + 1) * cols);
    let (ri, rj) = (&frame.range[o..o + cols], &frame.range[a..a + cols]);
    let (zi, zj) = (&frame.z[o..o + cols], &frame.z[a..a + cols]);
    let (pi, pj, up) = (&rho[..cols], &rho_up[..cols], &mut up[..cols]);
    // (in float32, where |Δz| and ½|Δρ| differ by more than 1e-5 of the larger: their roundings,
    // below 1.2e-7 each, keep the order of the exact values, which float64 keeps too; the others
    // are tested again in float64)
    let unsure = |c: usize, dz: f32, h: f32| {
        ri[c].is_finite() & rj[c].is_finite() & ((dz - h).abs() <= 1e-5 * dz.max(h))
    };
    let mut any_unsure = false;
    for c in 0..cols {
        let (dz, h) = ((zj[c] - zi[c]).abs(), 0.5 * (pj[c] - pi[c]).abs());
        up[c] = ri[c].is_finite() & rj[c].is_finite() & (dz < h);
        any_unsure |= unsure(c, dz, h);
    }
    if any_unsure {
        for c in 0..cols {
            if unsure(c, (zj[c] - zi[c]).abs(), 0.5 * (pj[c] - pi[c]).abs()) {
                let dz = (zj[c] as f64 - zi[c] as f64).abs();
                up[c] = dz < 0.5 * (f64::from(pj[c]) - f64::from(pi[c])).abs();
            }
        }
    }
}

/// How a span was accepted.
#[derive(Clone, Copy)]
struct SpanKind {
    on_floor: bool,
    by_intensity: bool,
    extended: bool,
}

/// The through-glass returns of one accepted span, applied once the span is confirmed.
struct SpanPoints {
    span: Span,
    /// For an extended span: the span as it was first closed, kept when the extension is not
    /// confirmed.
    fallback: Option<Box<SpanPoints>>,
    /// Most of the span's returns lie on a horizontal surface.
    on_floor: bool,
    /// Accepted on the intensity ratio alone.
    by_intensity: bool,
    /// Extended beyond the first fall that closed it, or to an earlier start.
    extended: bool,
    cols: Vec<usize>,
    /// GLASS (on the pane line) or BEHIND_GLASS, per column of `cols`
    labels: Vec<u8>,
    prob: Vec<f32>,
    /// (column, corrected/raw range ratio) of the BEHIND_GLASS returns
    corrections: Vec<(usize, f32)>,
    /// The wall around the span and the returns on its opening's reveal, when found.
    cue: Option<PaneCue>,
}

impl SpanPoints {
    /// Whether the span confirms spans of other rings in its columns.
    fn supports(&self) -> bool {
        !(self.on_floor || self.extended)
    }
}

struct RingOut {
    /// The accepted spans, before their confirmation across rings.
    points: Vec<SpanPoints>,
}

/// Filter 1's share f = z²/(1 + z²) with z = σ/threshold (`inv_thr` = 1/threshold); 0 without σ.
#[inline(always)]
fn filter1(s: f64, inv_thr: f64) -> f64 {
    // (computed for every σ, then selected: no branch)
    let z = s * inv_thr;
    let f = z * z / (1.0 + z * z);
    if s.is_finite() {
        f
    } else {
        0.0
    }
}

/// Filter 1: whether a return's window σ exceeds the threshold.
#[inline(always)]
fn candidate(sigma: f32, thr: f64) -> bool {
    let s = f64::from(sigma);
    s.is_finite() & (s > thr)
}

fn ring_filter(inp: RingIn<'_>, cfg: &Config, edge: Edge, use_int: bool) -> RingOut {
    let thr = cfg.threshold_m;
    let inv_thr = 1.0 / thr;
    // (filter 1 and the default labels are set by `detect`)
    let mut out = RingOut { points: Vec::new() };
    let f1 = |c: usize| -> f64 { filter1(inp.sigma[c].into(), inv_thr) };
    let Some(scan) = Scan::new(inp.range, edge, cfg) else { return out };
    let (seq, first_event, nv) = (scan.seq(), scan.first_event, scan.valid.len());
    let is_cand = |k: usize| candidate(inp.sigma[seq[k]], thr);
    // open starts with their `before` median, computed once per start when first needed
    let mut starts: Vec<(usize, Option<f64>)> = Vec::with_capacity(MAX_OPEN_STARTS);
    let mut buf: Vec<f32> = Vec::with_capacity(SAMPLE.max(6 * cfg.before.max(cfg.after).max(1)));
    let judge = JudgeCtx { inp: &inp, cfg, seq, use_int };
    let events = scan.events(inp.range, cfg);
    let fall_at: Vec<usize> = events.iter().filter(|&&(_, ev)| ev == Event::Fall).map(|&(k, _)| k).collect();
    // the next index to look at: an accepted span skips the events up to its end
    let mut resume = first_event;
    for &(k, ev) in &events {
        if k < resume {
            continue;
        }
        if let Event::Rise(start) = ev {
            // (a two-step rise right after a one-step one adds no start)
            if starts.last().is_none_or(|&(s, _)| s + 1 < start) {
                // a start half a ring back can end no span (its ends would be 180° apart)
                starts.retain(|&(s, _)| s + nv / 2 > start);
                if starts.len() == MAX_OPEN_STARTS {
                    starts.remove(0);
                }
                starts.push((start, None));
            }
        } else if ev == Event::Fall {
            // earliest open start whose span [s, k) passes
            let mut after_med = None;
            let mut accepted = None;
            for (i, (s, before_med)) in starts.iter_mut().enumerate() {
                if let Some(ev) = judge.span(*s, k, before_med, &mut after_med, &mut buf) {
                    accepted = Some((i, *s, ev));
                    break;
                }
            }
            // A fall that closes no span (e.g. onto a nearer object seen through the pane) leaves
            // the starts open for a later fall.
            if let Some((i, s_first, ev_first)) = accepted {
                // The span may end at one of the next falls and start at an earlier open start:
                // objects seen through the pane (nearer than what lies behind them, yet behind the
                // pane) make falls and rises inside one pane. The longest span that passes is taken.
                let (mut s, mut end, mut ev) = (s_first, k, ev_first);
                let next = fall_at.partition_point(|&f| f <= k);
                for &f in fall_at[next..].iter().take(MAX_EXTENSIONS) {
                    let mut after_med = None;
                    for (s0, before_med) in starts[..=i].iter_mut() {
                        if let Some(e) = judge.span(*s0, f, before_med, &mut after_med, &mut buf) {
                            if f - *s0 > end - s {
                                (s, end, ev) = (*s0, f, e);
                            }
                            break;
                        }
                    }
                }
                starts.clear();
                let on_floor =
                    |s: usize, e: usize| 2 * seq[s..e].iter().filter(|&&c| inp.horiz[c]).count() > e - s;
                let extended = end > k || s < s_first;
                let kind = SpanKind { on_floor: on_floor(s, end), by_intensity: ev.1, extended };
                let mut sp = apply_span(&inp, cfg, seq, s, end, ev.0, kind, is_cand, f1);
                if use_int {
                    sp.cue = pane_cue(&inp, cfg, seq, s, end);
                }
                if extended {
                    let kind = SpanKind {
                        on_floor: on_floor(s_first, k),
                        by_intensity: ev_first.1,
                        extended: false,
                    };
                    let mut first = apply_span(&inp, cfg, seq, s_first, k, ev_first.0, kind, is_cand, f1);
                    if use_int {
                        first.cue = pane_cue(&inp, cfg, seq, s_first, k);
                    }
                    sp.fallback = Some(Box::new(first));
                }
                out.points.push(sp);
                resume = end + 1;
            }
        }
    }
    out
}

/// Range rises from `rp` to `rc` (a span's start D1).
#[inline(always)]
fn rises(cfg: &Config, rp: f32, rc: f32) -> bool {
    let (rp, rc) = (rp as f64, rc as f64);
    rc - rp > cfg.jump_abs_m + cfg.jump_rel * rp
}

/// Range falls from `rp` to `rc` (a span's end D2): it rises from `rc` to `rp`.
#[inline(always)]
fn falls(cfg: &Config, rp: f32, rc: f32) -> bool {
    rises(cfg, rc, rp)
}

/// The sequence of a ring's returns that filter 2 scans: linear (the returns themselves), or for
/// a closed ring rotated to start at the first return after a fall, with that return repeated at
/// the end, and `ctx` returns of context on both sides (events are taken only inside). Either way
/// `seq[k]` is `valid[(rot + k) mod nv]`, and the indices where events are taken
/// (`first_event ..= last`) hold every return once, but the first of a linear ring.
struct Scan {
    /// The columns with a return, in order.
    valid: Vec<usize>,
    /// The rotated sequence of a closed ring.
    rotated: Option<Vec<usize>>,
    rot: usize,
    first_event: usize,
    last: usize,
}

impl Scan {
    /// The scan of a ring (ranges `range`); None where it has fewer than 3 returns, or, closed,
    /// no fall.
    fn new(range: &[f32], edge: Edge, cfg: &Config) -> Option<Scan> {
        let valid = finite_columns(range);
        let nv = valid.len();
        if nv < 3 {
            return None;
        }
        let fall = |p: usize, c: usize| falls(cfg, range[valid[p]], range[valid[c]]);
        let (rotated, rot, first_event, last) = match edge {
            Edge::Truncate => (None, 0, 1, nv - 1),
            Edge::Wrap => {
                let f = if fall(nv - 1, 0) { 0 } else { (1..nv).find(|&k| fall(k - 1, k))? };
                // context: `ctx` returns before the rotated ring and after its repeated end
                let ctx = (3 * cfg.before.max(cfg.after).max(1)).min(nv);
                let mut v = Vec::with_capacity(nv + 1 + 2 * ctx);
                v.extend((0..ctx).map(|k| valid[(f + 2 * nv - ctx + k) % nv]));
                v.extend(&valid[f..]);
                v.extend(&valid[..f]);
                v.push(valid[f]);
                v.extend((1..=ctx).map(|k| valid[(f + k) % nv]));
                (Some(v), f + nv - ctx, ctx + 1, ctx + nv)
            }
        };
        Some(Scan { valid, rotated, rot, first_event, last })
    }

    fn seq(&self) -> &[usize] {
        self.rotated.as_deref().unwrap_or(&self.valid)
    }

    /// The index of the sequence where the events of return `valid[j]` are taken (None: none).
    fn event_index(&self, j: usize) -> Option<usize> {
        let nv = self.valid.len();
        let k = self.first_event + (j + 2 * nv - self.rot - self.first_event) % nv;
        (k <= self.last).then_some(k)
    }

    /// The event at index `k` of the sequence (`k ≥ 1`). A jump may be spread over two returns
    /// (a beam grazing the pane's edge or the floor at its foot returns a range in between): a
    /// rise or fall over two steps counts when neither step alone does; the return in between
    /// then belongs to the span.
    fn event(&self, range: &[f32], cfg: &Config, k: usize) -> Event {
        let seq = self.seq();
        let r = |k: usize| range[seq[k]];
        let (p, c) = (r(k - 1), r(k));
        if rises(cfg, p, c) {
            Event::Rise(k)
        } else if falls(cfg, p, c) {
            Event::Fall
        } else if k < 2 {
            Event::None
        } else if rises(cfg, r(k - 2), c) && !rises(cfg, r(k - 2), p) {
            Event::Rise(k - 1)
        } else if falls(cfg, r(k - 2), c) && !falls(cfg, r(k - 2), p) {
            Event::Fall
        } else {
            Event::None
        }
    }

    /// The events of the sequence, once, in order: (index, event). Every jump exceeds
    /// `jump_abs_m`, so a return is settled without the full tests where its range differs by no
    /// more from those of the two columns before it, both with a return (they are then the two
    /// returns before it in the sequence). That is tested along the ring's columns, contiguous (a
    /// missing return makes the difference NaN: tested in full), `STEADY_BLOCK` columns at once
    /// without a branch. The differences are taken in float32 and held against a bound a
    /// millionth below `jump_abs_m`: a float32 difference within it is one in float64 too (its
    /// rounding is below 1e-7 relative), so a return settled here is one of the full tests.
    fn events(&self, range: &[f32], cfg: &Config) -> Vec<(usize, Event)> {
        let (r, cols) = (range, range.len());
        let bound = (cfg.jump_abs_m * (1.0 - 1e-6)) as f32;
        let steady = |c: usize, end: usize| {
            let (r0, r1, r2) = (&r[c..end], &r[c - 1..end - 1], &r[c - 2..end - 2]);
            r0.iter().zip(r1).zip(r2).fold(true, |a, ((&r0, &r1), &r2)| {
                a & ((r0 - r1).abs() <= bound) & ((r0 - r2).abs() <= bound)
            })
        };
        let mut events: Vec<(usize, Event)> = Vec::new();
        // (`j`: the returns in the columns before `c0`, the index in `valid` of the next one)
        let (mut c0, mut j) = (0, 0);
        while c0 < cols {
            let end = (c0 + STEADY_BLOCK).min(cols);
            if c0 >= 2 && steady(c0, end) {
                // (a steady column has a return)
                j += end - c0;
            } else {
                for c in c0..end {
                    if !r[c].is_finite() {
                        continue;
                    }
                    if c < 2 || !steady(c, c + 1) {
                        if let Some(k) = self.event_index(j) {
                            let ev = self.event(range, cfg, k);
                            if ev != Event::None {
                                events.push((k, ev));
                            }
                        }
                    }
                    j += 1;
                }
            }
            c0 = end;
        }
        // (a rotated ring's events were met from its column 0, not from its first fall)
        events.sort_unstable_by_key(|&(k, _)| k);
        events
    }
}

/// The columns of a ring with a return (finite range), in order.
fn finite_columns(range: &[f32]) -> Vec<usize> {
    let mut valid = Vec::with_capacity(range.len() + 16);
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; `valid` has room for `range.len() + 16` values.
        done = unsafe { finite_columns_avx512(range, &mut valid) };
    }
    // (compacted without a branch per column)
    let spare = valid.spare_capacity_mut();
    let mut nv = 0;
    for (c, r) in range.iter().enumerate().skip(done) {
        spare[nv].write(c);
        nv += usize::from(r.is_finite());
    }
    // SAFETY: the first `nv` spare values were written.
    unsafe { valid.set_len(valid.len() + nv) };
    valid
}

/// [`finite_columns`] of the first whole blocks of 16 columns, pushed onto `valid` (empty, with
/// room for `range.len() + 16` values) by compressing each block's column indices under its mask
/// of finite ranges. Returns the columns done.
///
/// # Safety
/// The CPU has AVX-512F; `valid` is empty with capacity ≥ `range.len() + 16`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn finite_columns_avx512(range: &[f32], valid: &mut Vec<usize>) -> usize {
    use std::arch::x86_64::*;
    let n16 = range.len() / 16 * 16;
    let (abs, inf) = (_mm512_set1_epi32(i32::MAX), _mm512_set1_ps(f32::INFINITY));
    let mut lo = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
    let (step8, step16) = (_mm512_set1_epi64(8), _mm512_set1_epi64(16));
    let out = valid.as_mut_ptr();
    let mut nv = 0usize;
    for c in (0..n16).step_by(16) {
        // SAFETY: `c + 16 <= range.len()`.
        let r = unsafe { _mm512_loadu_ps(range.as_ptr().add(c)) };
        let a = _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(r), abs));
        let m = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(a, inf);
        let (m0, m1) = ((m & 0xff) as __mmask8, (m >> 8) as __mmask8);
        // SAFETY: at most `c` values were written before, so 8 more stay within the capacity;
        // usize is 64 bits on x86_64.
        unsafe {
            _mm512_storeu_si512(out.add(nv).cast(), _mm512_maskz_compress_epi64(m0, lo));
            nv += m0.count_ones() as usize;
            let hi = _mm512_add_epi64(lo, step8);
            _mm512_storeu_si512(out.add(nv).cast(), _mm512_maskz_compress_epi64(m1, hi));
            nv += m1.count_ones() as usize;
        }
        lo = _mm512_add_epi64(lo, step16);
    }
    // SAFETY: the first `nv` values were written.
    unsafe { valid.set_len(nv) };
    n16
}

/// A range jump between consecutive returns of a ring, or over two steps where neither alone is
/// one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Event {
    /// The span would start at this index of the sequence.
    Rise(usize),
    /// The span would end before the return at the current index (D2).
    Fall,
    None,
}

/// Columns of a ring tested at once for a range step (see [`Scan::events`]).
const STEADY_BLOCK: usize = 16;

/// Later falls tried as the end of an accepted span.
const MAX_EXTENSIONS: usize = 24;

/// What filter 2 judges a span with.
struct JudgeCtx<'a> {
    inp: &'a RingIn<'a>,
    cfg: &'a Config,
    seq: &'a [usize],
    use_int: bool,
}

impl JudgeCtx<'_> {
    /// Filter 2 on the span `seq[s..k]` (rise before `s`, fall before `k`): `Some((evidence,
    /// accepted on intensity alone))` when accepted. The medians of the intensity around it are
    /// computed once, when first needed.
    fn span(
        &self,
        s: usize,
        k: usize,
        before_med: &mut Option<f64>,
        after_med: &mut Option<f64>,
        buf: &mut Vec<f32>,
    ) -> Option<(f64, bool)> {
        let (inp, cfg, seq) = (self.inp, self.cfg, self.seq);
        let (dips, ratio) = if self.use_int {
            let before = *before_med.get_or_insert_with(|| before_median(inp, cfg, seq, s, buf));
            let after = *after_med.get_or_insert_with(|| after_median(inp, cfg, seq, k, buf));
            intensity_dips(inp, cfg, seq, s, k, before, after, buf)
        } else {
            (true, 1.0)
        };
        if !dips || !lies_behind(inp, cfg, seq, s, k) {
            return None;
        }
        // the share of σ candidates, inside the window's reach of the ends where the span is long
        // enough
        let (mut a, mut b) = (s + cfg.after, k.saturating_sub(cfg.before));
        if b < a + 3 {
            a = s;
            b = k;
        }
        let thr = cfg.threshold_m;
        let q = seq[a..b].iter().filter(|&&c| candidate(inp.sigma[c], thr)).count() as f64 / (b - a) as f64;
        let tr = cfg.transmission_ratio;
        // σ evidence counts with at least part of the pane's transmission loss
        let by_sigma =
            q >= cfg.min_candidate_fraction && q > 0.0 && (!self.use_int || tr <= 1.0 || ratio >= tr.sqrt());
        let by_intensity = self.use_int && tr > 1.0 && ratio >= tr;
        if !(by_sigma || by_intensity) {
            return None;
        }
        // span evidence: the σ fraction, or from the intensity ratio ½ at `tr`
        let v = if by_intensity { 1.0 - 0.5 * (tr - 1.0) / (ratio - 1.0) } else { 0.0 };
        Some((q.max(v), !by_sigma))
    }
}

/// Share of a horizontal-surface span's columns that spans on vertical surfaces must cover.
const FLOOR_SUPPORT: f64 = 0.7;

/// Other rings whose spans on vertical surfaces must cover a column for it to support a span
/// accepted without σ evidence or lying on a horizontal surface.
const MIN_SUPPORT_RINGS: u16 = 2;

/// Fewest rings with a corrected return in a column for the column's median pane distance.
const MIN_COLUMN_RINGS: usize = 3;

/// Most returns of a span sampled for its median intensity.
const SAMPLE: usize = 64;

/// Share of a span's returns that must lie behind the line through its ends.
const MIN_BEHIND: f64 = 0.8;

/// Whether the span's returns (`seq[s..e]`) lie behind the line through its ends D1
/// (`seq[s - 1]`) and D2 (`seq[e]`) in the horizontal plane: the beam meets the line ahead of the
/// return by more than half the jump threshold for at least `MIN_BEHIND` of them, and no run of
/// `FRONT_RUN` or more consecutive returns lies on (or before) the line. A pane lies between its
/// ends, so everything seen through it lies behind that line; a surface on the line inside the
/// span is a wall between two panes. A span around the sensor (more than 180° between its ends)
/// or one over a surface that bulges towards the sensor fails.
fn lies_behind(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, e: usize) -> bool {
    let (c1, c2) = (seq[s - 1], seq[e]);
    let (x1, y1) = (inp.x[c1] as f64, inp.y[c1] as f64);
    let (ex, ey) = (inp.x[c2] as f64 - x1, inp.y[c2] as f64 - y1);
    let cross0 = x1 * ey - y1 * ex;
    let (mut behind, mut run, mut tried) = (0usize, 0usize, 0usize);
    for &c in &seq[s..e] {
        let (px, py) = (inp.x[c] as f64, inp.y[c] as f64);
        let rho = f64::from(inp.rho[c]);
        let den = px * ey - py * ex;
        if rho <= 0.0 || den.abs() < 1e-12 {
            continue;
        }
        tried += 1;
        // the beam's horizontal point p·t meets the line at t (t = 1 at the return)
        let t = cross0 / den;
        if t > 0.0 && rho * (1.0 - t) > 0.5 * (cfg.jump_abs_m + cfg.jump_rel * rho * t) {
            behind += 1;
            run = 0;
        } else {
            run += 1;
            if run >= FRONT_RUN {
                return false;
            }
        }
    }
    behind as f64 >= MIN_BEHIND * tried.max(1) as f64
}

/// Consecutive returns on the line through a span's ends that end it (a window's worth).
const FRONT_RUN: usize = 11;

/// Open span starts kept per ring (beyond it the oldest is dropped).
const MAX_OPEN_STARTS: usize = 16;

/// Median of the values (`buf` is reused).
fn median(buf: &mut Vec<f32>, it: impl Iterator<Item = f32>) -> f64 {
    buf.clear();
    buf.extend(it);
    if buf.is_empty() {
        // as the empty slice's selection would panic; never reached (a start has returns before it)
        return f64::NAN;
    }
    mid_value(buf) as f64
}

/// The value at position `len / 2` of `v` ordered by `total_cmp` (`v` may be reordered; not
/// empty). With AVX-512, up to 16 values without a sign bit (the common case: a column's rings, an
/// intensity sample) are sorted in one register as their bit patterns, which order as the values
/// do; others go through `select_nth_unstable_by`.
fn mid_value(v: &mut [f32]) -> f32 {
    let mid = v.len() / 2;
    #[cfg(target_arch = "x86_64")]
    if v.len() <= 16 && std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; `v` holds at most 16 values.
        if let Some(m) = unsafe { mid_value16(v) } {
            return m;
        }
    }
    *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
}

/// The stages of a bitonic sort of 16 lanes: (partner distance j, the lanes that keep the larger
/// value of their pair: the upper lane in an ascending block, bit k of the lane clear, or the
/// lower lane in a descending one).
#[cfg(target_arch = "x86_64")]
const BITONIC16: [(i32, u16); 10] = {
    let mut out = [(0, 0); 10];
    let (mut n, mut s) = (0, 1);
    while s <= 4 {
        let k = 1 << s;
        let mut t = s;
        while t > 0 {
            t -= 1;
            let j = 1 << t;
            let mut upper = 0u16;
            let mut i = 0;
            while i < 16 {
                if ((i & j) != 0) != (k < 16 && (i & k) != 0) {
                    upper |= 1 << i;
                }
                i += 1;
            }
            out[n] = (j, upper);
            n += 1;
        }
        s += 1;
    }
    out
};

/// [`mid_value`] of up to 16 values by a bitonic sort in one AVX-512 register (10 stages of a
/// permute, a min, a max and a blend); `None` where a value has its sign bit set.
///
/// # Safety
/// The CPU has AVX-512F and `v.len() <= 16`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn mid_value16(v: &[f32]) -> Option<f32> {
    use std::arch::x86_64::*;
    let n = v.len();
    let live: __mmask16 = ((1u32 << n) - 1) as __mmask16;
    // SAFETY: the mask covers the first `n` lanes, all within `v`; the others are not read.
    let x = unsafe { _mm512_maskz_loadu_epi32(live, v.as_ptr().cast()) };
    if _mm512_mask_test_epi32_mask(live, x, _mm512_set1_epi32(i32::MIN)) != 0 {
        return None;
    }
    // the lanes past `n` hold the largest pattern: they sort after every value
    let mut x = _mm512_mask_mov_epi32(_mm512_set1_epi32(-1), live, x);
    let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    for &(j, upper) in &BITONIC16 {
        let partner = _mm512_permutexvar_epi32(_mm512_xor_si512(lane, _mm512_set1_epi32(j)), x);
        let (lo, hi) = (_mm512_min_epu32(x, partner), _mm512_max_epu32(x, partner));
        x = _mm512_mask_blend_epi32(upper, lo, hi);
    }
    let mut out = [0u32; 16];
    // SAFETY: `out` holds 16 values.
    unsafe { _mm512_storeu_si512(out.as_mut_ptr().cast(), x) };
    Some(f32::from_bits(out[n / 2]))
}

/// Median intensity of the `3 · before` returns ahead of a span starting at `s`.
fn before_median(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, buf: &mut Vec<f32>) -> f64 {
    median(buf, seq[s.saturating_sub(3 * cfg.before.max(1))..s].iter().map(|&c| inp.intensity[c]))
}

/// Median intensity of the `3 · after` returns from a span's end `e` on.
fn after_median(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], e: usize, buf: &mut Vec<f32>) -> f64 {
    median(buf, seq[e..(e + 3 * cfg.after.max(1)).min(seq.len())].iter().map(|&c| inp.intensity[c]))
}

/// Filter 2's intensity condition at span level: the median intensity inside the span is below
/// the medians of the `before` returns ahead of it and of the `after` returns behind it (intensity
/// falls at the start and rises at the end). Comparing medians rather than the two samples at each
/// jump keeps the test stable where the intensity already sinks over the returns next to the pane's
/// edge. `before` and `after` are those medians. Also returns the ratio of the dimmer surrounding
/// median to the inside median.
#[allow(clippy::too_many_arguments)]
fn intensity_dips(
    inp: &RingIn<'_>,
    cfg: &Config,
    seq: &[usize],
    s: usize,
    e: usize,
    before: f64,
    after: f64,
    buf: &mut Vec<f32>,
) -> (bool, f64) {
    // the median (not the mean) inside: a short run of bright direct hits on the pane at normal
    // incidence does not lift it; at most `SAMPLE` returns, evenly spaced
    let step = (e - s).div_ceil(SAMPLE).max(1);
    let inside = median(buf, seq[s..e].iter().step_by(step).map(|&c| inp.intensity[c]));
    let ratio = before.min(after) / inside.max(1e-6);
    let scaled = inside * cfg.intensity_ratio;
    (scaled < before - cfg.intensity_step && scaled < after - cfg.intensity_step, ratio)
}

#[allow(clippy::too_many_arguments)]
fn apply_span(
    inp: &RingIn<'_>,
    cfg: &Config,
    seq: &[usize],
    s: usize,
    e: usize,
    q: f64,
    kind: SpanKind,
    is_cand: impl Fn(usize) -> bool,
    f1: impl Fn(usize) -> f64,
) -> SpanPoints {
    let (c1, c2) = (seq[s - 1], seq[e]);
    let (x1, y1) = (inp.x[c1] as f64, inp.y[c1] as f64);
    let (x2, y2) = (inp.x[c2] as f64, inp.y[c2] as f64);
    let (d1, d2) = (inp.range[c1] as f64, inp.range[c2] as f64);
    let width = (x2 - x1).hypot(y2 - y1);
    // The pane line: a least-squares fit through the ends and up to 3 more returns beside each end
    // (on the surface around the pane) when they are collinear within 3 cm, else the segment D1–D2.
    let (mut px0, mut py0, mut ex, mut ey) = (x1, y1, x2 - x1, y2 - y1);
    {
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(8);
        for (range, d) in [(s.saturating_sub(4)..s, d1), (e..(e + 4).min(seq.len()), d2)] {
            for k in range {
                let c = seq[k];
                if ((inp.range[c] as f64) - d).abs() < 0.3 {
                    pts.push((inp.x[c] as f64, inp.y[c] as f64));
                }
            }
        }
        if pts.len() >= 4 {
            if let Some(((mx, my), (ux, uy), rms)) = fit_line(pts.iter()) {
                if rms < 0.03 && width > 0.0 {
                    (px0, py0, ex, ey) = (mx, my, ux * width, uy * width);
                }
            }
        }
    }
    let elen = ex.hypot(ey);
    let ae = px0 * ey - py0 * ex;
    let beam = cfg.correction == Correction::Beam && elen > 0.0;
    let nspan = (e - (s - 1)) as f64;
    let mut rec = SpanPoints {
        span: Span {
            ring: inp.ring,
            first_column: seq[s],
            last_column: seq[e - 1],
            points: e - s,
            d1_m: d1 as f32,
            d2_m: d2 as f32,
            width_m: width as f32,
            candidate_fraction: q as f32,
        },
        fallback: None,
        on_floor: kind.on_floor,
        by_intensity: kind.by_intensity,
        extended: kind.extended,
        cols: Vec::with_capacity(e - s),
        labels: Vec::with_capacity(e - s),
        prob: Vec::with_capacity(e - s),
        corrections: Vec::with_capacity(e - s),
        cue: None,
    };
    for k in s..e {
        if !(cfg.whole_span || is_cand(k)) {
            continue;
        }
        let c = seq[k];
        let raw = inp.range[c] as f64;
        // The beam through the return (horizontal point p) meets the pane line where t·p lies on
        // it: t = (a × e) / (p × e), a the line's point and e its direction. Only where the beam
        // is not within ~3° of the line's direction; elsewhere the range is interpolated along
        // the span's indices.
        let t = if beam {
            let rho = f64::from(inp.rho[c]);
            let pe = inp.x[c] as f64 * ey - inp.y[c] as f64 * ex;
            (rho > 0.0 && pe.abs() > 0.05 * elen * rho).then(|| ae / pe).filter(|&t| t > 0.0)
        } else {
            None
        };
        // (the corrected range, never beyond the raw one, and its ratio to the raw one)
        let (corrected, scale) = match t {
            Some(t) => (raw * t.min(1.0), t.min(1.0)),
            None => {
                let corrected = (d1 + (d2 - d1) * (k - (s - 1)) as f64 / nspan).min(raw);
                (corrected, corrected / raw)
            }
        };
        // a return on the pane line (within half the jump threshold) is the pane itself, seen
        // near normal incidence (or what touches it from behind): GLASS, left where it is
        let on_pane = raw - corrected <= 0.5 * (cfg.jump_abs_m + cfg.jump_rel * corrected);
        if on_pane {
            rec.labels.push(Label::Glass as u8);
        } else {
            rec.labels.push(Label::BehindGlass as u8);
            if raw > 0.0 && corrected > 0.0 {
                rec.corrections.push((c, scale as f32));
            }
        }
        rec.cols.push(c);
        rec.prob.push((0.5 + 0.25 * (q + f1(c))) as f32);
    }
    rec
}

/// What a span gives for its pane's position: the returns of the wall face on both sides of its
/// opening, and the returns on the opening's reveal (its side face, between the wall face and the
/// span's jump).
#[derive(Debug, Clone)]
struct PaneCue {
    /// Wall-face returns (x, y) before and after the span.
    sides: [Vec<(f64, f64)>; 2],
    /// Median intensity of each side's wall-face returns.
    side_intensity: [f64; 2],
    /// Reveal returns (x, y, ln intensity, column).
    reveal: Vec<(f64, f64, f64, usize)>,
}

/// Returns on each side of a span fitted as the wall face around it.
const WALL_RETURNS: usize = 16;

/// Wall returns of each side of a span kept for the wall fit of its pane (evenly spaced).
const SIDE_SAMPLE: usize = 6;

/// Fewest wall returns on each side of a span.
const MIN_WALL_SIDE: usize = 4;

/// Largest RMS distance of a pane's wall returns from their line, m (a few times the range noise).
const WALL_RMS_M: f64 = 0.015;

/// Largest mean distance of one side's wall returns from the pane's wall line, m (about twice the
/// range noise: a pane seen directly on one side, or a frame standing out of the wall, is not
/// the wall face).
const WALL_GAP_M: f64 = 0.01;

/// Deepest reveal considered, m (window and door openings are a wall's thickness deep).
const MAX_REVEAL_M: f64 = 0.3;

/// Fewest reveal returns on each side of the pane's depth for the depth estimate.
const MIN_REVEAL_SIDE: usize = 3;

/// A line in the horizontal plane: a point, its unit direction and RMS distance of the points.
type Line = ((f64, f64), (f64, f64), f64);

/// Least-squares line through points.
fn fit_line<'a>(pts: impl Iterator<Item = &'a (f64, f64)> + Clone) -> Option<Line> {
    let nf = pts.clone().count() as f64;
    if nf < 2.0 {
        return None;
    }
    let (sx, sy) = pts.clone().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / nf, sy / nf);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts.clone() {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let ang = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (ux, uy) = (ang.cos(), ang.sin());
    let ss = pts.map(|p| ((p.0 - mx) * uy - (p.1 - my) * ux).powi(2)).sum::<f64>();
    Some(((mx, my), (ux, uy), (ss / nf).sqrt()))
}

/// Signed distance of `p` from the line.
fn line_dist(l: &Line, p: (f64, f64)) -> f64 {
    let ((mx, my), (ux, uy), _) = *l;
    (p.0 - mx) * uy - (p.1 - my) * ux
}

/// Robust line fit: from `start` (else the least-squares line), up to three times the points
/// within 3 robust σ (at least 1 cm) of the line refitted (until they stay the same). Returns the
/// line and which points are on it.
fn robust_line(pts: &[(f64, f64)], start: Option<Line>) -> Option<(Line, Vec<bool>)> {
    let mut inl = vec![true; pts.len()];
    // (the distances' bit patterns: for values without a sign bit they order as the values do,
    // and an integer comparison is cheaper than `total_cmp`)
    let mut res: Vec<u64> = Vec::with_capacity(pts.len());
    let mut line = match start {
        Some(l) => l,
        None => fit_line(pts.iter())?,
    };
    for it in 0..3 {
        res.clear();
        res.extend(
            pts.iter().zip(&inl).filter(|(_, &k)| k).map(|(p, _)| line_dist(&line, *p).abs().to_bits()),
        );
        if res.is_empty() {
            return None;
        }
        let mid = res.len() / 2;
        let mad = f64::from_bits(*res.select_nth_unstable(mid).1);
        let thr = (3.0 * 1.4826 * mad).max(0.01);
        let mut changed = false;
        for (p, k) in pts.iter().zip(inl.iter_mut()) {
            let on = line_dist(&line, *p).abs() <= thr;
            changed |= on != *k;
            *k = on;
        }
        if it > 0 && !changed {
            break; // the line is already the fit of these points
        }
        line = fit_line(pts.iter().zip(&inl).filter(|(_, &k)| k).map(|(p, _)| p))?;
    }
    Some((line, inl))
}

/// The wall face around the span `seq[s..e]` and its reveal (see [`PaneCue`]): on each side the
/// returns continuing the span's end without a range jump (at most [`WALL_RETURNS`]) are fitted
/// with one line ([`robust_line`]); at least [`MIN_WALL_SIDE`] returns of each side must lie on
/// it. The returns between a span end and the first wall return of its side are the reveal's.
fn pane_cue(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, e: usize) -> Option<PaneCue> {
    let jump = |a: usize, b: usize| {
        let (ra, rb) = (inp.range[a], inp.range[b]);
        rises(cfg, ra, rb) || falls(cfg, ra, rb)
    };
    let side = |ks: &mut dyn Iterator<Item = usize>| -> Vec<usize> {
        let mut v: Vec<usize> = Vec::with_capacity(WALL_RETURNS);
        for k in ks {
            let c = seq[k];
            if v.last().is_some_and(|&p| jump(p, c)) || v.len() == WALL_RETURNS {
                break;
            }
            v.push(c);
        }
        v
    };
    // nearest to the span first
    let sides = [side(&mut (0..s).rev()), side(&mut (e..seq.len()))];
    if sides.iter().any(|v| v.len() < MIN_WALL_SIDE) {
        return None;
    }
    let pts: Vec<(f64, f64)> = sides.iter().flatten().map(|&c| (inp.x[c] as f64, inp.y[c] as f64)).collect();
    let split = sides[0].len();
    // starting from the line through the centroids of the outer halves of the two sides (the
    // returns farthest from the opening, off its reveal)
    let outer = |v: &[(f64, f64)]| {
        let h = &v[v.len() / 2..];
        let nf = h.len() as f64;
        let (sx, sy) = h.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        (sx / nf, sy / nf)
    };
    let (o0, o1) = (outer(&pts[..split]), outer(&pts[split..]));
    let len = (o1.0 - o0.0).hypot(o1.1 - o0.1);
    if len.is_nan() || len <= 1e-6 {
        return None;
    }
    let start = (o0, ((o1.0 - o0.0) / len, (o1.1 - o0.1) / len), 0.0);
    let (_, inl) = robust_line(&pts, Some(start))?;
    let mut cue = PaneCue { sides: [Vec::new(), Vec::new()], side_intensity: [0.0; 2], reveal: Vec::new() };
    let mut lum: [Vec<f32>; 2] = [Vec::new(), Vec::new()];
    for (k, (v, flags)) in [(&sides[0], &inl[..split]), (&sides[1], &inl[split..])].into_iter().enumerate() {
        let mut wall = false;
        for (&c, &on) in v.iter().zip(flags) {
            let p = (inp.x[c] as f64, inp.y[c] as f64);
            if on {
                wall = true;
                cue.sides[k].push(p);
                lum[k].push(inp.intensity[c]);
            } else if !wall {
                cue.reveal.push((p.0, p.1, (inp.intensity[c] as f64).max(0.5).ln(), c));
            }
        }
    }
    if cue.sides.iter().any(|v| v.len() < MIN_WALL_SIDE) {
        return None;
    }
    for k in 0..2 {
        let v = std::mem::take(&mut lum[k]);
        cue.side_intensity[k] = median(&mut lum[k], v.into_iter());
        // the pane's wall fit over many spans needs only a few returns of each side
        let step = cue.sides[k].len().div_ceil(SIDE_SAMPLE);
        if step > 1 {
            cue.sides[k] = cue.sides[k].iter().step_by(step).copied().collect();
        }
    }
    Some(cue)
}

/// The pane's depth behind the wall face from the returns on its opening's reveal, (depth, ln
/// intensity): the part of the reveal behind the pane is seen through it and loses the round-trip
/// transmittance. The returns, ordered by depth, are split in two where the two-level fit of their
/// log intensity is best; the split counts when the deeper part is dimmer by at least
/// `ln(min_ratio)` and significantly so (3 standard errors), with at least [`MIN_REVEAL_SIDE`]
/// returns on each side. Returns the depth half-way between the returns at the split.
fn pane_depth(rev: &mut [(f64, f64)], min_ratio: f64) -> Option<f64> {
    let n = rev.len();
    if n < 2 * MIN_REVEAL_SIDE {
        return None;
    }
    rev.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let (mut s1, mut s2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for (k, r) in rev.iter().enumerate() {
        s1[k + 1] = s1[k] + r.1;
        s2[k + 1] = s2[k] + r.1 * r.1;
    }
    let mut best: Option<(f64, usize)> = None;
    for j in MIN_REVEAL_SIDE..=n - MIN_REVEAL_SIDE {
        let (nf, nb) = (j as f64, (n - j) as f64);
        let (mf, mb) = (s1[j] / nf, (s1[n] - s1[j]) / nb);
        if mf <= mb {
            continue;
        }
        let sse = (s2[j] - s1[j] * mf) + (s2[n] - s2[j] - (s1[n] - s1[j]) * mb);
        if best.is_none_or(|(b, _)| sse < b) {
            best = Some((sse, j));
        }
    }
    let (sse, j) = best?;
    let (nf, nb) = (j as f64, (n - j) as f64);
    let drop = s1[j] / nf - (s1[n] - s1[j]) / nb;
    let se = (sse.max(0.0) / (n - 2) as f64).sqrt() * (1.0 / nf + 1.0 / nb).sqrt();
    if drop < min_ratio.ln() || drop < 3.0 * se {
        return None;
    }
    // a second sheet (double glazing) dims the reveal once more behind it: the first pane is the
    // shallowest such step (binary segmentation of the part in front)
    pane_depth(&mut rev[..j], min_ratio).or(Some(0.5 * (rev[j - 1].0 + rev[j].0)))
}

/// Where [`recessed_corrections`] writes: the labels and probabilities of the frame, the
/// corrected/raw range ratio of each moved return (`scale`), and per block of [`BLOCK`] columns
/// whether one of its returns was given one.
struct Marks<'a> {
    labels: &'a mut [u8],
    prob: &'a mut [f32],
    scale: &'a mut [f32],
    blocks: &'a mut [bool],
}

/// The corrections of the kept spans (`spans`: ring offset and span), written into `m.scale`.
/// Spans that share
/// columns see the same pane (in one vertical wall): the wall returns of all of them are fitted
/// with one line ([`robust_line`], within [`WALL_RMS_M`]); the spans whose two sides both lie on
/// it (within [`WALL_GAP_M`] on average) pool their reveal returns for the pane's depth behind the
/// wall face ([`pane_depth`]), and their returns are moved onto the wall face shifted by that
/// depth: a pane set back in its opening lies behind the span's ends, which are on the wall face
/// or the reveal. Otherwise a span keeps its own correction (onto the line through its ends).
/// The reveal returns of those spans that lie behind the pane's line (seen through the pane, just
/// beyond a span's end) are labelled through glass too, unless they are already, and corrected
/// onto it.
fn recessed_corrections(
    frame: &Frame,
    rho: &[f32],
    spans: &[(usize, SpanPoints)],
    cfg: &Config,
    m: Marks<'_>,
) {
    let cols = frame.columns;
    // union-find over spans sharing a column
    let mut parent: Vec<usize> = (0..spans.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut owner = vec![usize::MAX; cols];
    for (k, (_, sp)) in spans.iter().enumerate().filter(|(_, (_, sp))| sp.cue.is_some()) {
        // (a run of columns of one earlier span joins it once)
        let mut joined = usize::MAX;
        for &c in &sp.cols {
            let o = owner[c];
            if o == usize::MAX {
                owner[c] = k;
            } else if o != joined {
                let (a, b) = (root(&mut parent, o), root(&mut parent, k));
                parent[a.max(b)] = a.min(b);
                joined = o;
            }
        }
    }
    let min_ratio = if cfg.transmission_ratio > 1.0 { cfg.transmission_ratio } else { 1.5 };
    let groups: Vec<usize> = (0..spans.len()).map(|k| root(&mut parent, k)).collect();
    // per group: the pane's line (offset along its normal, unit normal away from the sensor); per
    // span: whether it is corrected onto it
    let mut pane: Vec<Option<(f64, (f64, f64))>> = vec![None; spans.len()];
    let mut on_wall = vec![false; spans.len()];
    for g in 0..spans.len() {
        let members: Vec<(usize, &PaneCue)> = (0..spans.len())
            .filter(|&k| groups[k] == g)
            .filter_map(|k| spans[k].1.cue.as_ref().map(|c| (k, c)))
            .collect();
        if members.is_empty() {
            continue;
        }
        let pts: Vec<(f64, f64)> =
            members.iter().flat_map(|&(_, c)| c.sides.iter().flatten()).copied().collect();
        let Some((first, _)) = robust_line(&pts, None) else { continue };
        // the spans whose two sides agree along the normal of that fit (one side on a pane seen
        // directly, or on a frame standing out of the wall, would not), fitted again
        let mean =
            |l: &Line, v: &[(f64, f64)]| v.iter().map(|&p| line_dist(l, p)).sum::<f64>() / v.len() as f64;
        for &(k, cue) in &members {
            on_wall[k] = (mean(&first, &cue.sides[0]) - mean(&first, &cue.sides[1])).abs() <= WALL_GAP_M;
        }
        let pts: Vec<(f64, f64)> = members
            .iter()
            .filter(|&&(k, _)| on_wall[k])
            .flat_map(|&(_, c)| c.sides.iter().flatten())
            .copied()
            .collect();
        let Some((line, _)) = robust_line(&pts, None) else { continue };
        if line.2 > WALL_RMS_M {
            continue;
        }
        let ((mx, my), (ux, uy), _) = line;
        let mut n = (uy, -ux);
        let off = n.0 * mx + n.1 * my;
        if off.abs() < 0.05 {
            continue; // the wall passes through the sensor
        }
        if off < 0.0 {
            n = (-n.0, -n.1);
        }
        let off = off.abs();
        // A span with one side on this wall and the other on a brighter surface set back from it
        // by more than the noise (within a reveal's depth) ends on the pane itself, seen near
        // normal incidence (specular, brighter than the wall): those returns give the pane's depth
        // directly.
        let mut direct: Vec<f64> = Vec::new();
        let mut direct_spans: Vec<usize> = Vec::new();
        for &(k, cue) in &members {
            let m = [mean(&line, &cue.sides[0]), mean(&line, &cue.sides[1])];
            for j in 0..2 {
                let depth = |p: &(f64, f64)| n.0 * p.0 + n.1 * p.1 - off;
                let other = 1 - j;
                if m[other].abs() <= WALL_GAP_M
                    && (WALL_GAP_M..=MAX_REVEAL_M).contains(&m[j].abs())
                    && cue.sides[j].iter().map(depth).sum::<f64>() > 0.0
                    && cue.side_intensity[j] > cue.side_intensity[other]
                {
                    direct.extend(cue.sides[j].iter().map(depth));
                    direct_spans.push(k);
                }
            }
        }
        if direct.len() >= 2 * MIN_WALL_SIDE {
            let mid = direct.len() / 2;
            let d = *direct.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
            for &k in &direct_spans {
                on_wall[k] = true;
            }
            pane[g] = Some((off + d, n));
            for &(k, cue) in &members {
                on_wall[k] = on_wall[k] || cue.sides.iter().all(|v| mean(&line, v).abs() <= WALL_GAP_M);
            }
            continue;
        }
        let mut rev: Vec<(f64, f64)> = Vec::new();
        for &(k, cue) in &members {
            on_wall[k] = on_wall[k] && cue.sides.iter().all(|v| mean(&line, v).abs() <= WALL_GAP_M);
            if on_wall[k] {
                rev.extend(
                    cue.reveal
                        .iter()
                        .map(|r| (n.0 * r.0 + n.1 * r.1 - off, r.2))
                        .filter(|r| r.0 > 0.0 && r.0 <= MAX_REVEAL_M),
                );
            }
        }
        if let Some(d) = pane_depth(&mut rev, min_ratio) {
            pane[g] = Some((off + d, n));
        }
    }
    // (the corrections of every kept span are written before those of the reveals: the labels
    // of all kept spans are already written, so a reveal return corrected by a span keeps its
    // span's correction either way)
    let Marks { labels, prob, scale, blocks } = m;
    // (the return in column `c` from `o` on)
    let mut set = |o: usize, c: usize, k: f32| {
        debug_assert!(k.is_finite() && scale[o + c].is_nan(), "a return is moved once, by a finite ratio");
        scale[o + c] = k;
        blocks[c / BLOCK] = true;
    };
    let mut added = Vec::new();
    for (k, (o, sp)) in spans.iter().enumerate() {
        match pane[groups[k]].filter(|_| on_wall[k]) {
            Some((off, n)) => {
                let onto = |i: usize| {
                    let den = n.0 * frame.x[i] as f64 + n.1 * frame.y[i] as f64;
                    // beam not within ~3° of the pane's line
                    let scale = if den > 0.05 * f64::from(rho[i]) { off / den } else { f64::NAN };
                    (scale.is_finite() && scale > 0.0).then(|| scale.min(1.0) as f32)
                };
                for &(c, k0) in &sp.corrections {
                    set(*o, c, onto(o + c).unwrap_or(k0));
                }
                // the reveal returns behind the pane's line were seen through it
                let p = sp.prob.iter().copied().fold(0.0f32, f32::max);
                for r in sp.cue.iter().flat_map(|c| &c.reveal) {
                    let i = o + r.3;
                    if n.0 * r.0 + n.1 * r.1 > off {
                        if let Some(k) = onto(i) {
                            added.push((*o, r.3, k, p));
                        }
                    }
                }
            }
            None => {
                for &(c, k0) in &sp.corrections {
                    set(*o, c, k0);
                }
            }
        }
    }
    for (o, c, k, p) in added {
        let i = o + c;
        if labels[i] != Label::BehindGlass as u8 && labels[i] != Label::Glass as u8 {
            labels[i] = Label::BehindGlass as u8;
            prob[i] = p;
            set(o, c, k);
        }
    }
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
        wall_frame_dim(noise, 10.0)
    }

    fn wall_frame_dim(noise: f64, behind_intensity: f32) -> (Frame, Vec<bool>) {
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
                inten[c] = behind_intensity;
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
                assert!(d.glass_prob[c] > 0.5 && d.reconstructed[c]);
            } else {
                assert!(d.glass_prob[c] < 0.5 && d.range[c] == d.raw_range[c]);
            }
        }
    }

    #[test]
    fn a_quiet_far_patch_is_not_glass() {
        // same geometry, no noise, the far wall 1.2× dimmer than the near one (an opening, not
        // the transmission loss of a pane): neither σ nor intensity evidence, the span is rejected
        let (f, _) = wall_frame_dim(0.0, 50.0);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        assert!(d.labels.iter().all(|&l| l == Label::Opaque as u8));
    }

    #[test]
    fn a_quiet_dim_patch_is_glass_by_its_transmission_loss() {
        // no σ evidence, but 6× dimmer than the wall around it: accepted by the intensity ratio,
        // unless that rule is off
        let (f, glass) = wall_frame(0.0);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        for c in 0..f.columns {
            assert_eq!(d.labels[c] == Label::BehindGlass as u8, glass[c], "column {c}");
        }
        let off = Config { threshold_m: 0.05, transmission_ratio: 0.0, ..Config::default() };
        let d = detect(&f, &off).unwrap();
        assert!(d.labels.iter().all(|&l| l == Label::Opaque as u8));
        assert!(detect(&f, &Config { transmission_ratio: 1.0, ..Config::default() }).is_err());
    }

    /// A room seen by rings at `elevations` from 0.9 m above the floor (z = −0.9 in the sensor
    /// frame): a wall at x = 3 with a glass pane for |y| < 1 standing on the floor, a far wall at
    /// x = 8 behind it and, with `object`, a box face at x = 5 for 0.2 < y < 0.5 behind the pane.
    /// Through the pane the beams lose intensity and gain range noise. Returns the frame, which
    /// returns went through the pane, and the true range to the pane (NaN elsewhere).
    fn pane_room(elevations: &[f32], object: bool) -> (Frame, Vec<bool>, Vec<f64>) {
        let cols = 400;
        let az: Vec<f32> = (0..cols).map(|c| -40.0 + 80.0 * c as f32 / cols as f32).collect();
        let n = elevations.len() * cols;
        let (mut range, mut inten) = (vec![0f32; n], vec![0f32; n]);
        let (mut glass, mut pane_range) = (vec![false; n], vec![f64::NAN; n]);
        let mut seed = 11u64;
        for (r, &el) in elevations.iter().enumerate() {
            let (se, ce) = (el as f64).to_radians().sin_cos();
            for c in 0..cols {
                let (sa, ca) = (az[c] as f64).to_radians().sin_cos();
                let (dx, dy) = (ce * ca, ce * sa);
                // distance along the beam to the floor and to the plane x = `x`
                let floor = if se < 0.0 { -0.9 / se } else { f64::INFINITY };
                let plane = |x: f64| x / dx;
                let t3 = plane(3.0);
                let i = r * cols + c;
                let through = (t3 * dy).abs() < 1.0 && t3 < floor;
                let (t, lum) = if !through {
                    (t3.min(floor), 60.0)
                } else {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                    let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    let t5 = plane(5.0);
                    let behind = if object && (0.2..0.5).contains(&(t5 * dy)) { t5 } else { plane(8.0) };
                    glass[i] = true;
                    pane_range[i] = t3;
                    (behind.min(floor) + 0.3 * u, 10.0)
                };
                range[i] = t as f32;
                inten[i] = lum;
            }
        }
        let mut f = Frame::from_ranges(range, az, elevations.to_vec()).unwrap();
        f.intensity = inten;
        (f, glass, pane_range)
    }

    fn check_pane(d: &Output, glass: &[bool], pane_range: &[f64], tol: f64) {
        for i in 0..glass.len() {
            let (r, c) = (i / d.columns, i % d.columns);
            assert_eq!(d.labels[i] == Label::BehindGlass as u8, glass[i], "ring {r} column {c}");
            if glass[i] {
                let err = d.range[i] as f64 - pane_range[i];
                assert!(err.abs() < tol, "ring {r} column {c}: {} vs {}", d.range[i], pane_range[i]);
            }
        }
    }

    #[test]
    fn an_object_seen_through_the_pane_stays_in_its_span() {
        // the box behind the pane makes a fall and a rise inside it: one span from edge to edge
        let (f, glass, pane_range) = pane_room(&[0.0], true);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        assert_eq!(d.spans.len(), 1, "{:?}", d.spans);
        check_pane(&d, &glass, &pane_range, 0.01);
    }

    #[test]
    fn a_jump_over_two_returns_starts_a_span() {
        // the return before the pane's first through-glass one lies half-way (a beam grazing
        // the edge): neither step alone is a jump, both together are
        let (mut f, glass) = wall_frame(0.3);
        let first = glass.iter().position(|&g| g).unwrap();
        let (near, far) = (f.range[first - 1], f.range[first]);
        f.range[first] = 0.5 * (near + far) - 0.1;
        f.compute_xyz();
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        assert_eq!(d.spans.len(), 1);
        assert!(glass
            .iter()
            .zip(&d.labels)
            .skip(first + 1)
            .all(|(&g, &l)| g == (l == Label::BehindGlass as u8)));
    }

    #[test]
    fn the_floor_just_behind_the_pane_is_through_glass() {
        // rings 2° apart from −15° to 5°: the lowest rings cross the pane close to its foot and
        // meet the floor a little behind it, without a range jump; the rings above show the pane
        let el: Vec<f32> = (0..11).map(|k| -15.0 + 2.0 * k as f32).collect();
        let (f, glass, pane_range) = pane_room(&el, false);
        let low = (0..f.columns).filter(|&c| glass[c]).count();
        assert!(low > 0, "ring 0 crosses the pane");
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        // (returns within the margin of the pane stay as they are: a few at the foot)
        let near = |i: usize| (f.range[i] as f64 - pane_range[i]) < 0.06;
        for i in (0..glass.len()).filter(|&i| glass[i] && !near(i)) {
            assert_eq!(
                d.labels[i],
                Label::BehindGlass as u8,
                "ring {} column {}",
                i / f.columns,
                i % f.columns
            );
            assert!((d.range[i] as f64 - pane_range[i]).abs() < 0.01);
        }
        assert!((0..glass.len()).all(|i| glass[i] || d.labels[i] != Label::BehindGlass as u8));
        // those floor returns are found by the column rule alone
        let off =
            detect(&f, &Config { threshold_m: 0.05, column_margin_m: 1e9, ..Config::default() }).unwrap();
        let missed =
            (0..glass.len()).filter(|&i| glass[i] && off.labels[i] != Label::BehindGlass as u8).count();
        assert!(missed > 20, "{missed}");
    }

    /// Rings 2° apart from −8° to 8°, azimuth 0°–50° in 0.1° steps: a wall whose face is the
    /// plane x = 3 (0.1 m thick) with an opening for 0.5 < y < 2 and a pane set back in it at
    /// x = 3.05; the beams through the pane return from a wall at x = 8 (dim, with range noise).
    /// The opening's reveal (its side face y = 2, 3 ≤ x ≤ 3.1) shows beyond the span's far end:
    /// bright in front of the pane, dimmed by the pane's transmittance behind it. Returns the
    /// frame, which returns went through the pane to the far wall, and the true range to the pane.
    fn recessed_pane(elevations: &[f32]) -> (Frame, Vec<bool>, Vec<f64>) {
        let cols = 500;
        let az: Vec<f32> = (0..cols).map(|c| 0.1 * c as f32).collect();
        let n = elevations.len() * cols;
        let (mut range, mut inten) = (vec![0f32; n], vec![0f32; n]);
        let (mut glass, mut pane_range) = (vec![false; n], vec![f64::NAN; n]);
        let mut seed = 5u64;
        for (r, &el) in elevations.iter().enumerate() {
            let ce = (el as f64).to_radians().cos();
            for c in 0..cols {
                let (sa, ca) = (az[c] as f64).to_radians().sin_cos();
                let i = r * cols + c;
                // horizontal distance to the hit, intensity
                let (rho, lum) = if !(0.5..2.0).contains(&(3.0 * sa / ca)) {
                    (3.0 / ca, 40.0)
                } else if 2.0 * ca / sa <= 3.1 {
                    // the reveal: in front of the pane or seen through it
                    let x = 2.0 * ca / sa;
                    (2.0 / sa, if x < 3.05 { 40.0 } else { 15.0 })
                } else {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                    let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    glass[i] = true;
                    pane_range[i] = 3.05 / ca / ce;
                    (8.0 / ca + 0.3 * u, 10.0)
                };
                range[i] = (rho / ce) as f32;
                inten[i] = lum;
            }
        }
        let mut f = Frame::from_ranges(range, az, elevations.to_vec()).unwrap();
        f.intensity = inten;
        (f, glass, pane_range)
    }

    #[test]
    fn a_pane_set_back_in_its_opening_is_found_where_the_reveal_dims() {
        let el: Vec<f32> = (0..9).map(|k| -8.0 + 2.0 * k as f32).collect();
        let (f, glass, pane_range) = recessed_pane(&el);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        assert!(glass.iter().filter(|&&g| g).count() > 1500);
        let mut worst = 0.0f64;
        for i in (0..glass.len()).filter(|&i| glass[i]) {
            let (r, c) = (i / f.columns, i % f.columns);
            assert_eq!(d.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
            worst = worst.max((d.range[i] as f64 - pane_range[i]).abs());
        }
        // the span's ends lie on the wall face (5 cm before the pane) and on the reveal behind
        // it: the line through them misses the pane by up to 5 cm; the reveal's dimming puts the
        // pane within half a reveal sample (≈ 6 mm) of its depth
        assert!(worst < 0.01, "{worst}");
        // without intensity there is no such cue: the correction stays on the line through the
        // span's ends, in front of the pane
        let off =
            detect(&f, &Config { threshold_m: 0.05, intensity: IntensityMode::Ignore, ..Config::default() })
                .unwrap();
        let short = (0..glass.len())
            .filter(|&i| glass[i] && off.labels[i] == Label::BehindGlass as u8)
            .map(|i| pane_range[i] - off.range[i] as f64)
            .fold(0.0f64, f64::max);
        assert!(short > 0.03, "{short}");
    }

    #[test]
    fn the_reveal_behind_a_set_back_pane_is_seen_through_it() {
        let el: Vec<f32> = (0..9).map(|k| -8.0 + 2.0 * k as f32).collect();
        let (f, glass, _) = recessed_pane(&el);
        let d = detect(&f, &Config { threshold_m: 0.05, ..Config::default() }).unwrap();
        // the reveal (y = 2, 3 <= x <= 3.1): the beams to its part behind the pane (x > 3.05)
        // crossed the pane's plane x = 3.05, at the range 3.05 / (cos az cos el)
        let (mut behind, mut front) = (0, 0);
        for i in (0..glass.len()).filter(|&i| !glass[i]) {
            let (r, c) = (i / f.columns, i % f.columns);
            let (x, y) = (f.x[i] as f64, f.y[i] as f64);
            if (y - 2.0).abs() > 1e-3 || x > 3.1 + 1e-3 {
                // the wall face: not through the pane
                assert_ne!(d.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
                continue;
            }
            if x > 3.05 {
                behind += 1;
                assert_eq!(d.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
                let (az, el) = ((f.azimuth_deg[c] as f64).to_radians(), (el[r] as f64).to_radians());
                let pane = 3.05 / (az.cos() * el.cos());
                assert!((d.range[i] as f64 - pane).abs() < 0.01, "ring {r} column {c}: {}", d.range[i]);
            } else {
                front += 1;
                assert_ne!(d.labels[i], Label::BehindGlass as u8, "ring {r} column {c}");
            }
        }
        // a few columns of each ring on either side of the pane's depth
        assert!(behind >= 2 * el.len() && front >= 2 * el.len(), "{behind} {front}");
    }

    #[test]
    fn frames_in_parallel_give_each_frame_its_own_result() {
        // in a pool with more threads than frames a frame's rings run in parallel too, and a
        // thread waiting inside one frame may take up another: each result is still its frame's
        let el: Vec<f32> = (0..16).map(|r| -15.0 + 2.0 * r as f32).collect();
        let frames = [
            pane_room(&el, false).0,
            pane_room(&el, true).0,
            recessed_pane(&el).0,
            wall_frame(0.3).0,
            pane_room(&el[..5], true).0,
        ];
        let cfg = Config { threshold_m: 0.05, ..Config::default() };
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        // (most of them through a pane)
        let with_spans = frames.iter().filter(|f| !detect(f, &cfg).unwrap().spans.is_empty()).count();
        assert!(with_spans >= 3, "{with_spans}");
        for n in 1..=frames.len() {
            let refs: Vec<&Frame> = frames[..n].iter().collect();
            let many = pool.install(|| detect_many(&refs, &cfg)).unwrap();
            for (k, (f, m)) in refs.iter().zip(&many).enumerate() {
                let one = detect(f, &cfg).unwrap();
                assert_eq!(
                    (&one.labels, &one.reconstructed, &one.spans),
                    (&m.labels, &m.reconstructed, &m.spans)
                );
                for (a, b) in [
                    (&one.glass_prob, &m.glass_prob),
                    (&one.range, &m.range),
                    (&one.raw_range, &m.raw_range),
                    (&one.x, &m.x),
                    (&one.y, &m.y),
                    (&one.z, &m.z),
                    (&one.sigma, &m.sigma),
                ] {
                    assert_eq!(bits(a), bits(b), "{n} frames, frame {k}");
                }
            }
        }
    }

    /// Uniform values in [0, 1) from a seed (a 64-bit LCG).
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The surface test gives that of float64 where |Δz| and ½|Δρ| are far apart, within a few
    /// float32 ulps, equal, or within 1e-5 of each other.
    #[test]
    fn flat_surface_test_is_that_of_float64() {
        let mut u = uniform(11);
        let cols = 4000;
        let mut frame = Frame::new(2, cols, 1).unwrap();
        let (mut rho, mut rho_up) = (vec![0f32; cols], vec![0f32; cols]);
        for c in 0..cols {
            let (p, dz) = ((0.5 + 20.0 * u()) as f32, (2.0 * u() - 1.0) as f32);
            let zi = (3.0 * u() - 1.5) as f32;
            frame.z[c] = zi;
            frame.range[c] = if c % 97 == 0 { f32::NAN } else { 1.0 };
            frame.range[cols + c] = 1.0;
            rho[c] = p;
            // ½|Δρ| against |Δz|: far apart, within a few float32 ulps, or equal
            let h = match c % 4 {
                0 => dz.abs() * (0.2 + 1.6 * u() as f32),
                1 => f32::from_bits(dz.abs().to_bits().wrapping_add((u() * 9.0) as u32).wrapping_sub(4)),
                2 => dz.abs(),
                _ => dz.abs() * (1.0 + 1e-5 * (2.0 * u() as f32 - 1.0)),
            };
            rho_up[c] = p + 2.0 * h * if u() < 0.5 { 1.0 } else { -1.0 };
            frame.z[cols + c] = zi + dz;
        }
        let mut up = vec![false; cols];
        flat_above(&frame, 0, &rho, &rho_up, &mut up);
        let (mut flat, mut ties) = (0, 0);
        for c in 0..cols {
            let dz = (frame.z[cols + c] as f64 - frame.z[c] as f64).abs();
            let h = 0.5 * (rho_up[c] as f64 - rho[c] as f64).abs();
            let want = frame.range[c].is_finite() && dz < h;
            assert_eq!(up[c], want, "column {c}: |dz| {dz:e}, h {h:e}");
            flat += usize::from(want);
            ties += usize::from(frame.range[c].is_finite() && (dz - h).abs() <= 1e-6 * h);
        }
        assert!(flat > 1000 && ties > 1000, "{flat} flat, {ties} near ties");
    }

    /// The definition of a full rotation, step by step: the steps wrapped with `rem_euclid`, their
    /// sum, their median magnitude by sorting.
    fn full_rotation_by_definition(az: &[f32], partial: bool) -> bool {
        if partial || az.len() < 8 {
            return false;
        }
        let steps: Vec<f64> = az
            .windows(2)
            .map(|w| {
                let d = (w[1] as f64 - w[0] as f64).rem_euclid(360.0);
                if d > 180.0 {
                    d - 360.0
                } else {
                    d
                }
            })
            .collect();
        let sweep: f64 = steps.iter().sum();
        let mut mags: Vec<f64> = steps.iter().map(|d| d.abs()).collect();
        mags.sort_by(|a, b| a.total_cmp(b));
        let step = mags[mags.len() / 2];
        sweep.abs() + step >= 360.0 - 1.5 * step
    }

    #[test]
    fn full_rotation_is_its_definition() {
        let mut u = uniform(7);
        let (mut full, mut not) = (0, 0);
        for case in 0..600 {
            let cols = 8 + (u() * 1800.0) as usize;
            // a sweep of 300–420° (either direction), from any start, jittered; some azimuths
            // written outside [0°, 360°) or with a step of a whole turn added
            let sweep = (300.0 + 120.0 * u()) * if case % 5 == 0 { -1.0 } else { 1.0 };
            let (start, wide) = (360.0 * u(), case % 3 == 0);
            let az: Vec<f32> = (0..cols)
                .map(|c| {
                    let a = start + sweep * c as f64 / cols as f64 + 0.02 * (u() - 0.5);
                    let a =
                        if wide && u() < 0.1 { a + 720.0 * (u() - 0.5).round() } else { a.rem_euclid(360.0) };
                    a as f32
                })
                .collect();
            let mut frame = Frame::new(1, cols, 1).unwrap();
            frame.azimuth_deg = az.clone();
            frame.partial = case % 17 == 0;
            let want = full_rotation_by_definition(&az, frame.partial);
            assert_eq!(is_full_rotation(&frame), want, "case {case}: {cols} columns, sweep {sweep:.1}°");
            if want {
                full += 1;
            } else {
                not += 1;
            }
        }
        // (both outcomes are tested)
        assert!(full > 100 && not > 100, "{full} full, {not} not");
        // the median at the edge of the steps that fail: 8 steps, 4 (full) or 5 (not) of 10°,
        // the others of 60°
        for (small, want) in [(4, true), (5, false)] {
            let mut az = vec![0f32];
            for k in 0..8 {
                az.push(az[k] + if k < small { 10.0 } else { 60.0 });
            }
            let mut frame = Frame::new(1, 9, 1).unwrap();
            frame.azimuth_deg = az.iter().map(|a| a.rem_euclid(360.0)).collect();
            assert_eq!(full_rotation_by_definition(&frame.azimuth_deg, false), want);
            assert_eq!(is_full_rotation(&frame), want, "{small} steps of 10°");
        }
    }

    /// `mid_value` gives the element a full `total_cmp` sort puts at `len / 2`, on both of its
    /// paths: 1 to 20 values, with duplicates, zeros of both signs, negatives, infinities, NaN.
    #[test]
    fn mid_value_is_the_middle_of_the_sorted_values() {
        let mut seed = 5u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        // (the first 7 without a sign bit)
        let pick = [0.0, 1.0, 2.5, f32::INFINITY, f32::NAN, 1e-30, 7.0, -0.0, -3.0];
        for n in 1..=20 {
            for trial in 0..300 {
                let v: Vec<f32> = (0..n)
                    .map(|_| {
                        let u = next();
                        // every third trial draws from the special values (only positive ones
                        // half the time), the others from 64 positive levels (many duplicates)
                        if trial % 3 == 0 {
                            let k = (u as usize) % if trial % 2 == 0 { 7 } else { pick.len() };
                            pick[k]
                        } else {
                            (u % 64) as f32 * 0.25
                        }
                    })
                    .collect();
                let mut sorted = v.clone();
                sorted.sort_by(|a, b| a.total_cmp(b));
                let want = sorted[n / 2];
                let got = mid_value(&mut v.clone());
                assert_eq!(got.to_bits(), want.to_bits(), "{v:?}");
            }
        }
    }

    /// Each column of rows sorted by the sorting network on [`total_key`]s holds the column's
    /// values in the order of `total_cmp`, bit for bit (signed zeros, infinities, NaN of either
    /// sign, duplicates), for every power of two of rows up to 32 and widths 1–37.
    #[test]
    fn sorted_rows_are_columns_in_total_order() {
        let mut next = uniform(17);
        let pick =
            [0.0, -0.0, 1.0, -1.0, 2.5, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -f32::NAN, 1e-30, -1e-38];
        for rows in [1, 2, 4, 8, 16, 32] {
            for w in 1..=37 {
                let v: Vec<f32> = (0..rows * w)
                    .map(|_| {
                        let u = next();
                        if u < 0.3 {
                            pick[(next() * pick.len() as f64) as usize]
                        } else {
                            ((next() * 64.0).floor() as f32 - 20.0) * 0.25
                        }
                    })
                    .collect();
                let mut keys: Vec<i32> = v.iter().map(|&x| total_key(x)).collect();
                sort_rows(&mut keys, w);
                for l in 0..w {
                    let mut col: Vec<f32> = (0..rows).map(|r| v[r * w + l]).collect();
                    col.sort_by(|a, b| a.total_cmp(b));
                    let got: Vec<u32> = (0..rows).map(|r| total_key_inv(keys[r * w + l]) as u32).collect();
                    let want: Vec<u32> = col.iter().map(|x| x.to_bits()).collect();
                    assert_eq!(got, want, "{rows} rows, width {w}, column {l}");
                }
            }
        }
    }

    /// The events filter 2 finds along the columns (steady blocks passed over, returns mapped to
    /// their index of the sequence) are those of testing every index of the sequence in full, on
    /// linear and closed rings with missing returns (NaN, ±Inf) and range steps of every size;
    /// and the sequence is the ring's returns, rotated, with every return at one index where
    /// events are taken (but the first of a linear ring).
    #[test]
    fn scan_events_are_those_of_every_index_tested_in_full() {
        let mut next = uniform(11);
        let cfg = Config::default();
        let mut found = 0;
        for cols in [3, 5, 17, 40, 200, 1800] {
            for trial in 0..60 {
                let missing = [0.0, 0.02, 0.2, 0.6][trial % 4];
                let mut level = 1.0 + 9.0 * next();
                let range: Vec<f32> = (0..cols)
                    .map(|_| {
                        let u = next();
                        if u < 0.08 {
                            // a step: below, near or far above the jump threshold
                            level = (level + [0.1, 0.21, 0.3, 2.0, -0.25, -3.0][(u * 75.0) as usize % 6])
                                .max(0.0);
                        }
                        let v = next();
                        if v < missing {
                            if v < 0.1 * missing {
                                f32::INFINITY
                            } else {
                                f32::NAN
                            }
                        } else {
                            (level + 0.01 * (next() - 0.5)) as f32
                        }
                    })
                    .collect();
                for edge in [Edge::Truncate, Edge::Wrap] {
                    let valid: Vec<usize> = (0..cols).filter(|&c| range[c].is_finite()).collect();
                    let nv = valid.len();
                    let Some(scan) = Scan::new(&range, edge, &cfg) else {
                        let fall =
                            (0..nv).any(|j| falls(&cfg, range[valid[(j + nv - 1) % nv]], range[valid[j]]));
                        assert!(nv < 3 || (edge == Edge::Wrap && !fall), "{cols} {trial} {edge:?}");
                        continue;
                    };
                    assert_eq!(scan.valid, valid);
                    let seq = scan.seq();
                    for (k, &c) in seq.iter().enumerate() {
                        assert_eq!(c, valid[(scan.rot + k) % nv], "{cols} {trial} {edge:?} k={k}");
                    }
                    let mut inside: Vec<usize> = seq[scan.first_event..=scan.last].to_vec();
                    inside.sort_unstable();
                    let skip = usize::from(edge == Edge::Truncate);
                    assert_eq!(inside, valid[skip..], "{cols} {trial} {edge:?}");
                    let want: Vec<(usize, Event)> = (scan.first_event..=scan.last)
                        .map(|k| (k, scan.event(&range, &cfg, k)))
                        .filter(|&(_, ev)| ev != Event::None)
                        .collect();
                    assert_eq!(scan.events(&range, &cfg), want, "{cols} {trial} {edge:?}");
                    found += want.len();
                }
            }
        }
        assert!(found > 5000, "{found} events");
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
