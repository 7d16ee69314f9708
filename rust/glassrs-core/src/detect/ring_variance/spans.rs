//! Filter 2: the span scan along each ring (range events), the judging of a span (intensity,
//! geometry, σ evidence), its through-glass points, and the spans' confirmation across rings.

use super::*;

/// The accepted spans of `per_ring` confirmed across rings (labels and probabilities written into
/// `labels` and `prob`, the spans kept added to `spans`), and the corrected/raw range ratios of
/// their through-glass returns written into `scale` ([`recessed_corrections`]). Returns, per block
/// of [`BLOCK`] columns, whether any of its returns was given a ratio.
#[allow(clippy::too_many_arguments)]
pub(super) fn confirm_spans(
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
    // `floor_support` of its columns: a pane is vertical and also shows on the rings whose beams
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
                let own = usize::from(sp.supports());
                !(sp.on_floor || sp.by_intensity || sp.extended)
                    || rings <= cfg.min_support_rings
                    || sp
                        .cols
                        .iter()
                        .filter(|&&c| usize::from(support[c]) >= own + cfg.min_support_rings)
                        .count() as f64
                        >= cfg.floor_support * sp.cols.len() as f64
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

pub(super) struct RingIn<'a> {
    pub(super) ring: usize,
    pub(super) range: &'a [f32],
    pub(super) intensity: &'a [f32],
    pub(super) x: &'a [f32],
    pub(super) y: &'a [f32],
    /// Horizontal distance of each return, m.
    pub(super) rho: &'a [f32],
    pub(super) sigma: &'a [f32],
    pub(super) horiz: &'a [bool],
}

/// How a span was accepted.
#[derive(Clone, Copy)]
pub(super) struct SpanKind {
    pub(super) on_floor: bool,
    pub(super) by_intensity: bool,
    pub(super) extended: bool,
}

/// The through-glass returns of one accepted span, applied once the span is confirmed.
pub(super) struct SpanPoints {
    pub(super) span: Span,
    /// For an extended span: the span as it was first closed, kept when the extension is not
    /// confirmed.
    pub(super) fallback: Option<Box<SpanPoints>>,
    /// Most of the span's returns lie on a horizontal surface.
    pub(super) on_floor: bool,
    /// Accepted on the intensity ratio alone.
    pub(super) by_intensity: bool,
    /// Extended beyond the first fall that closed it, or to an earlier start.
    pub(super) extended: bool,
    pub(super) cols: Vec<usize>,
    /// GLASS (on the pane line) or BEHIND_GLASS, per column of `cols`
    pub(super) labels: Vec<u8>,
    pub(super) prob: Vec<f32>,
    /// (column, corrected/raw range ratio) of the BEHIND_GLASS returns
    pub(super) corrections: Vec<(usize, f32)>,
    /// The wall around the span and the returns on its opening's reveal, when found.
    pub(super) cue: Option<PaneCue>,
}

impl SpanPoints {
    /// Whether the span confirms spans of other rings in its columns.
    pub(super) fn supports(&self) -> bool {
        !(self.on_floor || self.extended)
    }
}

pub(super) struct RingOut {
    /// The accepted spans, before their confirmation across rings.
    pub(super) points: Vec<SpanPoints>,
}

pub(super) fn ring_filter(inp: RingIn<'_>, cfg: &Config, edge: Edge, use_int: bool) -> RingOut {
    let thr = cfg.threshold_m;
    let inv_thr = 1.0 / thr;
    // (filter 1 and the default labels are set by `detect`)
    let mut out = RingOut { points: Vec::new() };
    let f1 = |c: usize| -> f64 { filter1(inp.sigma[c].into(), inv_thr) };
    let Some(scan) = Scan::new(inp.range, edge, cfg) else { return out };
    let (seq, first_event, nv) = (scan.seq(), scan.first_event, scan.valid.len());
    let is_cand = |k: usize| candidate(inp.sigma[seq[k]], thr);
    // open starts with their `before` median, computed once per start when first needed
    let mut starts: Vec<(usize, Option<f64>)> = Vec::with_capacity(cfg.max_open_starts);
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
                if starts.len() == cfg.max_open_starts {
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
                for &f in fall_at[next..].iter().take(cfg.max_extensions) {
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
pub(super) fn rises(cfg: &Config, rp: f32, rc: f32) -> bool {
    let (rp, rc) = (rp as f64, rc as f64);
    rc - rp > cfg.jump_abs_m + cfg.jump_rel * rp
}

/// Range falls from `rp` to `rc` (a span's end D2): it rises from `rc` to `rp`.
#[inline(always)]
pub(super) fn falls(cfg: &Config, rp: f32, rc: f32) -> bool {
    rises(cfg, rc, rp)
}

/// The sequence of a ring's returns that filter 2 scans: linear (the returns themselves), or for
/// a closed ring rotated to start at the first return after a fall, with that return repeated at
/// the end, and `ctx` returns of context on both sides (events are taken only inside). Either way
/// `seq[k]` is `valid[(rot + k) mod nv]`, and the indices where events are taken
/// (`first_event ..= last`) hold every return once, but the first of a linear ring.
pub(super) struct Scan {
    /// The columns with a return, in order.
    pub(super) valid: Vec<usize>,
    /// The rotated sequence of a closed ring.
    pub(super) rotated: Option<Vec<usize>>,
    pub(super) rot: usize,
    pub(super) first_event: usize,
    pub(super) last: usize,
}

impl Scan {
    /// The scan of a ring (ranges `range`); None where it has fewer than 3 returns, or, closed,
    /// no fall.
    pub(super) fn new(range: &[f32], edge: Edge, cfg: &Config) -> Option<Scan> {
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

    pub(super) fn seq(&self) -> &[usize] {
        self.rotated.as_deref().unwrap_or(&self.valid)
    }

    /// The index of the sequence where the events of return `valid[j]` are taken (None: none).
    pub(super) fn event_index(&self, j: usize) -> Option<usize> {
        let nv = self.valid.len();
        let k = self.first_event + (j + 2 * nv - self.rot - self.first_event) % nv;
        (k <= self.last).then_some(k)
    }

    /// The event at index `k` of the sequence (`k ≥ 1`). A jump may be spread over two returns
    /// (a beam grazing the pane's edge or the floor at its foot returns a range in between): a
    /// rise or fall over two steps counts when neither step alone does; the return in between
    /// then belongs to the span.
    pub(super) fn event(&self, range: &[f32], cfg: &Config, k: usize) -> Event {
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
    pub(super) fn events(&self, range: &[f32], cfg: &Config) -> Vec<(usize, Event)> {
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
pub(super) fn finite_columns(range: &[f32]) -> Vec<usize> {
    let mut valid = Vec::with_capacity(range.len());
    // (compacted without a branch per column: every column index is written, the count advances
    // past those with a return)
    let spare = valid.spare_capacity_mut();
    let mut nv = 0;
    for (c, r) in range.iter().enumerate() {
        spare[nv].write(c);
        nv += usize::from(r.is_finite());
    }
    // SAFETY: the first `nv` spare values were written.
    unsafe { valid.set_len(nv) };
    valid
}

/// A range jump between consecutive returns of a ring, or over two steps where neither alone is
/// one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Event {
    /// The span would start at this index of the sequence.
    Rise(usize),
    /// The span would end before the return at the current index (D2).
    Fall,
    None,
}

/// Columns of a ring tested at once for a range step (see [`Scan::events`]): speed only (the events
/// do not depend on it).
pub(super) const STEADY_BLOCK: usize = 16;

/// What filter 2 judges a span with.
pub(super) struct JudgeCtx<'a> {
    pub(super) inp: &'a RingIn<'a>,
    pub(super) cfg: &'a Config,
    pub(super) seq: &'a [usize],
    pub(super) use_int: bool,
}

impl JudgeCtx<'_> {
    /// Filter 2 on the span `seq[s..k]` (rise before `s`, fall before `k`): `Some((evidence,
    /// accepted on intensity alone))` when accepted. The medians of the intensity around it are
    /// computed once, when first needed.
    pub(super) fn span(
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

/// Most returns of a span sampled for its median intensity (evenly spaced): enough for a stable
/// median, a bounded cost on long spans.
pub(super) const SAMPLE: usize = 64;

/// Whether the span's returns (`seq[s..e]`) lie behind the line through its ends D1
/// (`seq[s - 1]`) and D2 (`seq[e]`) in the horizontal plane: the beam meets the line ahead of the
/// return by more than half the jump threshold for at least `min_behind_fraction` of them, and no run
/// of `front_run` or more consecutive returns lies on (or before) the line. A pane lies between its
/// ends, so everything seen through it lies behind that line; a surface on the line inside the
/// span is a wall between two panes. A span around the sensor (more than 180° between its ends)
/// or one over a surface that bulges towards the sensor fails.
pub(super) fn lies_behind(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, e: usize) -> bool {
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
            if run >= cfg.front_run {
                return false;
            }
        }
    }
    behind as f64 >= cfg.min_behind_fraction * tried.max(1) as f64
}

/// Median intensity of the `3 · before` returns ahead of a span starting at `s`.
pub(super) fn before_median(
    inp: &RingIn<'_>,
    cfg: &Config,
    seq: &[usize],
    s: usize,
    buf: &mut Vec<f32>,
) -> f64 {
    median(buf, seq[s.saturating_sub(3 * cfg.before.max(1))..s].iter().map(|&c| inp.intensity[c]))
}

/// Median intensity of the `3 · after` returns from a span's end `e` on.
pub(super) fn after_median(
    inp: &RingIn<'_>,
    cfg: &Config,
    seq: &[usize],
    e: usize,
    buf: &mut Vec<f32>,
) -> f64 {
    median(buf, seq[e..(e + 3 * cfg.after.max(1)).min(seq.len())].iter().map(|&c| inp.intensity[c]))
}

/// Filter 2's intensity condition at span level: the median intensity inside the span is below
/// the medians of the `before` returns ahead of it and of the `after` returns behind it (intensity
/// falls at the start and rises at the end). Comparing medians rather than the two samples at each
/// jump keeps the test stable where the intensity already sinks over the returns next to the pane's
/// edge. `before` and `after` are those medians. Also returns the ratio of the dimmer surrounding
/// median to the inside median.
#[allow(clippy::too_many_arguments)]
pub(super) fn intensity_dips(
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

/// Returns beside each end of a span (besides the end itself) that join the least-squares fit of
/// the pane line when they are collinear: enough to average the range noise, few enough to stay on
/// the surface around the pane.
const END_FIT_RETURNS: usize = 3;

/// Returns within this range of their end's (m) count as the surface around the pane for the fit;
/// farther ones lie on another surface.
const END_FIT_REACH_M: f64 = 0.3;

/// Largest RMS distance from the fitted pane line, m (a few times the range noise); else the
/// straight segment between the ends is used.
const END_FIT_RMS_M: f64 = 0.03;

/// A beam whose horizontal direction lies within about 3° of the pane line (sine of the angle
/// below this) meets the line too obliquely for the beam correction: its range is interpolated
/// along the span instead.
pub(super) const GRAZING_SIN: f64 = 0.05;

#[allow(clippy::too_many_arguments)]
pub(super) fn apply_span(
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
        let n = END_FIT_RETURNS + 1;
        for (range, d) in [(s.saturating_sub(n)..s, d1), (e..(e + n).min(seq.len()), d2)] {
            for k in range {
                let c = seq[k];
                if ((inp.range[c] as f64) - d).abs() < END_FIT_REACH_M {
                    pts.push((inp.x[c] as f64, inp.y[c] as f64));
                }
            }
        }
        if pts.len() >= 4 {
            if let Some(((mx, my), (ux, uy), rms)) = fit_line(pts.iter()) {
                if rms < END_FIT_RMS_M && width > 0.0 {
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
            (rho > 0.0 && pe.abs() > GRAZING_SIN * elen * rho).then(|| ae / pe).filter(|&t| t > 0.0)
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
