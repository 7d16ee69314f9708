//! The corrections: the pane line from the wall face around a span and its reveal, and the moves
//! across rings (the median pane distance of a column, the floor behind a pane's foot).

use super::*;

/// Columns marked together for [`settle_columns`](super::settle_columns), which takes each run of
/// marked blocks as one: speed only (the moves do not depend on it; 16 float32 values fill a
/// 512-bit vector).
pub(super) const BLOCK: usize = 16;

/// What [`settle_columns`](super::settle_columns) reads besides its [`Marks`]: the frame, ρ, the
/// horizontal-surface test, the floor margin and the fewest rings of a column's median.
pub(super) struct Columns<'a> {
    pub(super) frame: &'a Frame,
    pub(super) rho: &'a [f32],
    pub(super) horiz: &'a [bool],
    pub(super) margin: f64,
    /// `min_column_rings` of the config.
    pub(super) min_rings: usize,
}

#[inline(always)]
pub(super) fn settle_columns_body(c: &Columns<'_>, mut m: Marks<'_>) -> Vec<Range<usize>> {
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
pub(super) fn settle_run(c: &Columns<'_>, run: Range<usize>, m: &mut Marks<'_>) {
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
    sort_columns(&mut keys, w);
    let pane: Vec<f32> = count
        .iter()
        .enumerate()
        .map(|(l, &n)| {
            let n = n as usize;
            if n >= c.min_rings {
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
pub(super) struct Row<'a> {
    pub(super) rv: &'a [f32],
    pub(super) p: &'a [f32],
    pub(super) h: &'a [bool],
}

/// One ring of [`settle_run`]: the ratios `k` given by the spans made those of the moves, and
/// the walk down the columns (`donor`, `walking`: its state per column).
/// (A function of its own: its slices, arguments, do not alias, so the loop vectorises without
/// checks; every slice as long as `pane`, every step a selection, no branch.)
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn walk_row(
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

#[inline(always)]
pub(super) fn apply_moves_body(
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

/// What a span gives for its pane's position: the returns of the wall face on both sides of its
/// opening, and the returns on the opening's reveal (its side face, between the wall face and the
/// span's jump).
#[derive(Debug, Clone)]
pub(super) struct PaneCue {
    /// Wall-face returns (x, y) before and after the span.
    pub(super) sides: [Vec<(f64, f64)>; 2],
    /// Median intensity of each side's wall-face returns.
    pub(super) side_intensity: [f64; 2],
    /// Reveal returns (x, y, ln intensity, column).
    pub(super) reveal: Vec<(f64, f64, f64, usize)>,
}

/// Most returns on each side of a span fitted as the wall face around it (about 1.5° of a VLP-16
/// ring at 10 Hz: the wall next to an opening, not the room's next wall).
pub(super) const WALL_RETURNS: usize = 16;

/// Wall returns of each side of a span kept for the wall fit of its pane (evenly spaced): the
/// pane's fit pools many spans, so a few of each keep every ring's weight alike.
pub(super) const SIDE_SAMPLE: usize = 6;

/// Fewest wall returns on each side of a span (fewer give no line to trust).
pub(super) const MIN_WALL_SIDE: usize = 4;

/// Fewest reveal returns on each side of the pane's depth for the depth estimate (a two-level fit
/// needs a few on each level).
pub(super) const MIN_REVEAL_SIDE: usize = 3;

/// The median absolute deviation times this is the standard deviation of normal noise.
const MAD_TO_SIGMA: f64 = 1.4826;

/// Smallest inlier band of the robust line fit, m (the range noise of a direct hit).
const MIN_INLIER_M: f64 = 0.01;

/// Dimming of the reveal behind a pane that marks its depth when `transmission_ratio` is 0
/// (disabled): the default ratio.
const REVEAL_RATIO: f64 = 1.5;

/// A wall line passing closer than this to the sensor (m) gives no pane line: the beams run
/// along it.
const MIN_WALL_OFFSET_M: f64 = 0.05;

/// A line in the horizontal plane: a point, its unit direction and RMS distance of the points.
pub(super) type Line = ((f64, f64), (f64, f64), f64);

/// Least-squares line through points.
pub(super) fn fit_line<'a>(pts: impl Iterator<Item = &'a (f64, f64)> + Clone) -> Option<Line> {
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
pub(super) fn line_dist(l: &Line, p: (f64, f64)) -> f64 {
    let ((mx, my), (ux, uy), _) = *l;
    (p.0 - mx) * uy - (p.1 - my) * ux
}

/// Robust line fit: from `start` (else the least-squares line), up to three times the points
/// within 3 robust σ (at least 1 cm) of the line refitted (until they stay the same). Returns the
/// line and which points are on it.
pub(super) fn robust_line(pts: &[(f64, f64)], start: Option<Line>) -> Option<(Line, Vec<bool>)> {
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
        let thr = (3.0 * MAD_TO_SIGMA * mad).max(MIN_INLIER_M);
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
pub(super) fn pane_cue(inp: &RingIn<'_>, cfg: &Config, seq: &[usize], s: usize, e: usize) -> Option<PaneCue> {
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
pub(super) fn pane_depth(rev: &mut [(f64, f64)], min_ratio: f64) -> Option<f64> {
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
pub(super) struct Marks<'a> {
    pub(super) labels: &'a mut [u8],
    pub(super) prob: &'a mut [f32],
    pub(super) scale: &'a mut [f32],
    pub(super) blocks: &'a mut [bool],
}

/// The corrections of the kept spans (`spans`: ring offset and span), written into `m.scale`.
/// Spans that share
/// columns see the same pane (in one vertical wall): the wall returns of all of them are fitted
/// with one line ([`robust_line`], within `wall_rms_m`); the spans whose two sides both lie on
/// it (within `wall_gap_m` on average) pool their reveal returns for the pane's depth behind the
/// wall face ([`pane_depth`]), and their returns are moved onto the wall face shifted by that
/// depth: a pane set back in its opening lies behind the span's ends, which are on the wall face
/// or the reveal. Otherwise a span keeps its own correction (onto the line through its ends).
/// The reveal returns of those spans that lie behind the pane's line (seen through the pane, just
/// beyond a span's end) are labelled through glass too, unless they are already, and corrected
/// onto it.
pub(super) fn recessed_corrections(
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
    let min_ratio = if cfg.transmission_ratio > 1.0 { cfg.transmission_ratio } else { REVEAL_RATIO };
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
            on_wall[k] = (mean(&first, &cue.sides[0]) - mean(&first, &cue.sides[1])).abs() <= cfg.wall_gap_m;
        }
        let pts: Vec<(f64, f64)> = members
            .iter()
            .filter(|&&(k, _)| on_wall[k])
            .flat_map(|&(_, c)| c.sides.iter().flatten())
            .copied()
            .collect();
        let Some((line, _)) = robust_line(&pts, None) else { continue };
        if line.2 > cfg.wall_rms_m {
            continue;
        }
        let ((mx, my), (ux, uy), _) = line;
        let mut n = (uy, -ux);
        let off = n.0 * mx + n.1 * my;
        if off.abs() < MIN_WALL_OFFSET_M {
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
                if m[other].abs() <= cfg.wall_gap_m
                    && (cfg.wall_gap_m..=cfg.max_reveal_m).contains(&m[j].abs())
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
                on_wall[k] = on_wall[k] || cue.sides.iter().all(|v| mean(&line, v).abs() <= cfg.wall_gap_m);
            }
            continue;
        }
        let mut rev: Vec<(f64, f64)> = Vec::new();
        for &(k, cue) in &members {
            on_wall[k] = on_wall[k] && cue.sides.iter().all(|v| mean(&line, v).abs() <= cfg.wall_gap_m);
            if on_wall[k] {
                rev.extend(
                    cue.reveal
                        .iter()
                        .map(|r| (n.0 * r.0 + n.1 * r.1 - off, r.2))
                        .filter(|r| r.0 > 0.0 && r.0 <= cfg.max_reveal_m),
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
                    let scale = if den > GRAZING_SIN * f64::from(rho[i]) { off / den } else { f64::NAN };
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
