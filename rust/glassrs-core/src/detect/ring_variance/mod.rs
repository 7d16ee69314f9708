//! Ring-variance glass filter with range correction (Tibebu et al. 2021).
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
//!    `intensity_step`); `min_behind_fraction` (80 %) of its returns must lie behind the line
//!    through its ends and no run of `front_run` (11) on it. A span is accepted when at least
//!    `min_candidate_fraction` of its interior points (those more than `after` / `before` samples
//!    from its ends, whose windows do not straddle the jumps) are candidates and its surroundings
//!    are √`transmission_ratio` times brighter, or when they are `transmission_ratio` times
//!    brighter (the pane's transmission loss). At each fall the earliest open start whose span
//!    passes is taken, then the longest span that still passes over the next falls and the earlier
//!    open starts (objects seen through the pane, and direct returns from it, make falls and rises
//!    inside one pane); a fall that closes no span leaves the starts open. Spans accepted on
//!    intensity alone, lying mostly on horizontal surfaces or extended are kept only where spans of
//!    `min_support_rings` (2) other rings cover `floor_support` (70 %) of their columns (an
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
//!    In a column where `min_column_rings` (3) rings were corrected, each is moved to their median horizontal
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
//!
//! Every number that changes a result is a [`Config`] field (its default in brackets above) or a
//! named constant with its reason. The code: `config` (the parameters), `filter` (filter 1, the
//! edges, the ring prologue), `spans` (filter 2: the scan, events, judging, the confirmation
//! across rings), `correction` (pane lines, the wall face and reveal, the moves across rings),
//! `calibrate` (Eq. 1–3); this file runs the steps over a frame.

#![allow(clippy::needless_range_loop)]

mod calibrate;
mod config;
mod correction;
mod filter;
mod spans;
#[cfg(test)]
mod tests;

use std::mem::MaybeUninit;
use std::ops::Range;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::kernels::medians::{median, sort_columns, total_key, total_key_inv};
use crate::kernels::rolling::{self as stats, Edge, Window};
use crate::labels::Label;

pub use calibrate::{calibrate, Calibration};
pub use config::{Config, Correction, EdgeMode, IntensityMode};
use correction::*;
use filter::*;
pub use filter::{is_full_rotation, range_sigma};
use spans::*;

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
    /// Labels, glass probability (see the module docs), corrected and raw ranges, corrected
    /// coordinates and the reconstructed flags: what every detector gives.
    pub detection: crate::detect::Detection,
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
        o.detection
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
        detection: crate::detect::Detection {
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
        },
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

/// Fewest horizontal returns below the sensor for a floor height (their median): fewer are too
/// few to tell the floor from a table top or a step.
const MIN_FLOOR_RETURNS: usize = 20;

/// Rings taken together by the first parallel loop of [`detect`] (σ of several rings in one call
/// of the rolling statistics): speed only (the results do not depend on it).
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
    // (the band in float32, as the heights are compared)
    let band = cfg.floor_band_m as f32;
    // Per group of rings, in parallel: σ (filter 1) and the default labels (every return opaque
    // with p = f/2, no return NONE with 0), ρ, the horizontal-surface test and no ratio of a move
    // (NaN); the heights of the horizontal returns below the sensor.
    let below = {
        let d = &mut det;
        let gl = RING_GROUP * cols;
        let mut labels = unwritten(&mut d.detection.labels, n).chunks_mut(gl);
        let mut prob = unwritten(&mut d.detection.glass_prob, n).chunks_mut(gl);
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
        det.detection.labels.set_len(n);
        det.detection.glass_prob.set_len(n);
        det.sigma.set_len(n);
    }
    // the floor height: the median height of the horizontal returns below the sensor
    let mut below: Vec<f32> = below.concat();
    let floor = (rings >= 2 && below.len() >= MIN_FLOOR_RETURNS).then(|| {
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
            // returns within `floor_band_m` of the floor's height count as horizontal too, so the
            // floor's edge at the foot of a wall is included
            if let Some(floor) = floor {
                for ((h, rv), zi) in horiz.iter_mut().zip(&range[o..o + cols]).zip(&z[o..o + cols]) {
                    *h |= rv.is_finite() & ((zi - floor).abs() < band);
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
    let Output { detection, spans, .. } = &mut det;
    let crate::detect::Detection {
        labels,
        glass_prob,
        range: out_range,
        raw_range,
        x,
        y,
        z,
        reconstructed,
        ..
    } = detection;
    let confirm = || confirm_spans(frame, cfg, rho, per_ring, labels, glass_prob, spans, scale);
    let mut copy = || copy_frame(frame, [out_range, raw_range, x, y, z], reconstructed);
    let (mut blocks, ()) = if parallel { rayon::join(confirm, copy) } else { (confirm(), copy()) };
    let runs = settle_columns(
        &Columns { frame, rho, horiz, margin: cfg.column_margin_m, min_rings: cfg.min_column_rings },
        Marks {
            labels: &mut det.detection.labels,
            prob: &mut det.detection.glass_prob,
            scale,
            blocks: &mut blocks,
        },
    );
    // the moves applied to the outputs' copies, per group of rings in parallel, over the runs of
    // columns only
    let scale: &[f32] = scale;
    let gl = RING_GROUP * cols;
    let d = &mut det;
    d.detection
        .range
        .par_chunks_mut(gl)
        .zip(d.detection.x.par_chunks_mut(gl))
        .zip(d.detection.y.par_chunks_mut(gl))
        .zip(d.detection.z.par_chunks_mut(gl))
        .zip(d.detection.reconstructed.par_chunks_mut(gl))
        .enumerate()
        .with_min_len(min_len)
        .for_each(|(g, ((((range, x), y), z), rec))| {
            apply_moves(scale, cols, &runs, g * gl, [range, x, y, z], rec)
        });
    Ok(det)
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

/// Run the filter on many frames in parallel.
pub fn detect_many(frames: &[&Frame], cfg: &Config) -> Result<Vec<Output>> {
    // the rings of a frame in parallel too only where there are fewer frames than threads
    let parallel = frames.len() < rayon::current_num_threads();
    frames.par_iter().map(|f| detect_one(f, cfg, parallel)).collect()
}

built_for_the_cpu! {
    /// The moves of the through-glass returns onto their panes, column by column: on entry
    /// `m.scale` holds the corrected/raw range ratio each span gave its returns (NaN for the
    /// others), on return the ratio by which each return is moved (NaN for those not moved).
    ///
    /// 1. A pane is vertical: in one column its horizontal distance is the same on every ring.
    ///    Where at least `min_column_rings` rings corrected a return in a column, each is moved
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

built_for_the_cpu! {
    /// The group of rings from `r0` on: σ (filter 1), default labels (every return opaque with
    /// p = f/2, no return NONE with 0), ρ, whether each return lies on a horizontal surface by its
    /// neighbours in the column, and no ratio of a move (NaN); returns the heights of those below
    /// the sensor.
    fn ring_prologue(c: &Prologue<'_>, r0: usize, a: RingGroup<'_>) -> Result<Vec<f32>> => ring_prologue_body
}
