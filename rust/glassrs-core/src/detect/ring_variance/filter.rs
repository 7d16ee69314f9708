//! Filter 1 and the ring prologue: the frame's edge handling, the rolling σ of range, the default
//! labels and probabilities, the horizontal distances and the horizontal-surface test.

use super::*;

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
pub(super) fn sweeps_full_turn_body(az: &[f32]) -> bool {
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
pub(super) fn az_step(a0: f32, a1: f32, near: bool) -> f64 {
    let d = a1 as f64 - a0 as f64;
    let r = if near || d.abs() < 360.0 { d } else { d % 360.0 };
    let d = if r < 0.0 { r + 360.0 } else { r };
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

pub(super) fn resolve_edge(frame: &Frame, mode: EdgeMode) -> Edge {
    match mode {
        EdgeMode::Truncate => Edge::Truncate,
        EdgeMode::Wrap => Edge::Wrap,
        EdgeMode::Auto if is_full_rotation(frame) => Edge::Wrap,
        EdgeMode::Auto => Edge::Truncate,
    }
}

pub(super) fn edge_for(frame: &Frame, mode: EdgeMode, win_len: usize) -> Edge {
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

pub(super) fn has_intensity(frame: &Frame) -> bool {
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

/// What [`ring_prologue`] needs of the call: the frame, σ's window, 1/threshold.
pub(super) struct Prologue<'a> {
    pub(super) frame: &'a Frame,
    pub(super) win: &'a Window,
    pub(super) inv_thr: f64,
}

#[inline(always)]
pub(super) fn ring_prologue_body(c: &Prologue<'_>, r0: usize, a: RingGroup<'_>) -> Result<Vec<f32>> {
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
pub(super) fn ring_rho(x: &[f32], y: &[f32], rho: &mut [f32]) {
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
pub(super) fn flat_above(frame: &Frame, r: usize, rho: &[f32], rho_up: &[f32], up: &mut [bool]) {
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

/// Filter 1's share f = z²/(1 + z²) with z = σ/threshold (`inv_thr` = 1/threshold); 0 without σ.
#[inline(always)]
pub(super) fn filter1(s: f64, inv_thr: f64) -> f64 {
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
pub(super) fn candidate(sigma: f32, thr: f64) -> bool {
    let s = f64::from(sigma);
    s.is_finite() & (s > thr)
}
