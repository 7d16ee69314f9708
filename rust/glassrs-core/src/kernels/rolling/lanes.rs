//! The kernel: 16 row segments at once, one per vector lane.
//!
//! Each row is cut into segments (one per row for a frame; several per row when there are fewer
//! than 16 rows). A group of 16 segments is transposed into lane layout (`x[position][lane]`, with
//! the window's halo and the edge handling applied), the window sums run down the positions with
//! all 16 lanes in vectors, and the results are transposed back into the rows.
//!
//! Sums are float64 over deviations from a per-lane anchor (a finite sample of the window),
//! restarted from a direct sum every [`BLOCK`] outputs with a fresh anchor, so rounding does not
//! accumulate beyond a block. Windows where the one-pass sums could have cancelled (spread tiny
//! against the distance from the anchor) are recomputed exactly with two passes.

use std::mem::MaybeUninit;

use super::{Edge, Output, Sample, Window};

/// Segments per group: the SIMD lanes.
pub(super) const LANES: usize = 16;
/// Outputs per restart block (a multiple of 16).
const BLOCK: usize = 32;
/// Longest segment: a group's lane buffer stays in L2.
const SEG_MAX: usize = 2048;
/// One-pass variances below `KAPPA · count · max Σd²` (the largest sum of squared deviations of
/// the block so far, which bounds the running sums' rounding) are recomputed with two passes
/// (bound on the relative error of the rest: about `BLOCK · ε / KAPPA` ≈ 1e-9 in the worst case).
const KAPPA: f64 = 1.0 / (1u64 << 18) as f64;

/// A piece of a row: outputs `c0 .. c0 + len` of row `row`.
#[derive(Clone, Copy, Debug)]
pub struct Seg {
    pub row: usize,
    pub c0: usize,
    pub len: usize,
}

/// Cut `rows × cols` into segments, in row-major order (consecutive segments tile the flat array).
pub(super) fn segments(rows: usize, cols: usize, w: usize) -> Vec<Seg> {
    let mut pieces = cols.div_ceil(SEG_MAX);
    if rows < LANES {
        // fill the lanes with pieces of rows, none shorter than 64 samples or 4 windows
        let min_len = (4 * w).max(64);
        pieces = pieces.max(LANES.div_ceil(rows).min((cols / min_len).max(1)));
    }
    let len = cols.div_ceil(pieces).max(1);
    (0..rows)
        .flat_map(|row| (0..cols).step_by(len).map(move |c0| Seg { row, c0, len: len.min(cols - c0) }))
        .collect()
}

/// Lane buffers of one worker (reused across groups).
pub struct Scratch<T, O> {
    /// Lane-layout inputs; positions below the current span are written by [`fill`] before use.
    x: Vec<MaybeUninit<[T; LANES]>>,
    /// Results of a block in lane layout (std, mean), and one tile back in row layout.
    st: Tiles<O>,
    mt: Tiles<O>,
    rows: [[O; 16]; LANES],
    /// Prefix counts of 16-position chunks holding a missing sample.
    holes: Vec<u32>,
}

impl<T, O: Output> Default for Scratch<T, O> {
    fn default() -> Self {
        let st = [[[O::NAN; LANES]; 16]; BLOCK / 16];
        Scratch { x: vec![], st, mt: st, rows: [[O::NAN; 16]; LANES], holes: vec![] }
    }
}

/// The window and thresholds of a call, as the kernel uses them.
pub struct Params {
    pub before: usize,
    pub w: usize,
    pub edge: Edge,
    /// fewest finite samples for a mean / for a std
    pub min_mean: f64,
    pub min_std: f64,
    pub ddof: f64,
}

impl Params {
    /// The window with truncated edges clamped to the row (samples beyond it are missing anyway).
    pub fn new(win: &Window, cols: usize) -> Params {
        let (before, after) = match win.edge {
            Edge::Truncate => (win.before.min(cols - 1), win.after.min(cols - 1)),
            Edge::Wrap => (win.before, win.after),
        };
        Params {
            before,
            w: before + 1 + after,
            edge: win.edge,
            min_mean: win.min_count as f64,
            min_std: win.min_count.max(win.ddof + 1) as f64,
            ddof: win.ddof as f64,
        }
    }
}

type Tiles<O> = [[[O; LANES]; 16]; BLOCK / 16];

/// One group of at most 16 segments of `data` (rows of `cols`), the kernel's unit of work: `base`
/// is the flat index of the group's first output, `mean` / `std` the group's part of the outputs,
/// `sc` the worker's buffers.
pub struct GroupArgs<'a, T, O> {
    pub(super) data: &'a [T],
    pub(super) cols: usize,
    pub(super) p: &'a Params,
    pub(super) segs: &'a [Seg],
    pub(super) base: usize,
    pub(super) mean: Option<&'a mut [O]>,
    pub(super) std: Option<&'a mut [O]>,
    pub(super) sc: &'a mut Scratch<T, O>,
}

/// The kernel on one group ([`GroupArgs`]).
#[inline(always)]
pub(super) fn group<T: Sample, O: Output>(a: GroupArgs<'_, T, O>) {
    let GroupArgs { data, cols, p, segs, base, mut mean, mut std, sc } = a;
    let len = segs.iter().map(|s| s.len).max().unwrap_or(0);
    let span = fill::<T, O>(data, cols, p, segs, len, sc);
    // SAFETY: `fill` wrote every position below `span`; MaybeUninit<U> has U's layout.
    let x: &[[T; LANES]] = unsafe { std::slice::from_raw_parts(sc.x.as_ptr().cast(), span) };
    let mut anchor = [0f64; LANES];
    let mut k0 = 0;
    while k0 < len {
        let kn = BLOCK.min(len - k0);
        // the block reads positions k0 .. k0 + kn + w − 1
        let (c_lo, c_hi) = (k0 / 16, (k0 + kn + p.w - 1).div_ceil(16));
        let dense = sc.holes[c_hi] == sc.holes[c_lo];
        let (sw, mw) = (std.is_some(), mean.is_some());
        let (st, mt) = (&mut sc.st, &mut sc.mt);
        if dense {
            block::<T, O, true>(x, p, k0, kn, &mut anchor, (st, sw), (mt, mw));
        } else {
            block::<T, O, false>(x, p, k0, kn, &mut anchor, (st, sw), (mt, mw));
        }
        for (out, tiles) in [(std.as_deref_mut(), &sc.st), (mean.as_deref_mut(), &sc.mt)] {
            let Some(out) = out else { continue };
            for (t, tile) in tiles.iter().enumerate().take(kn.div_ceil(16)) {
                transpose16(tile, &mut sc.rows);
                let k = k0 + 16 * t;
                for (s, row) in segs.iter().zip(&sc.rows).filter(|(s, _)| k < s.len) {
                    let at = s.row * cols + s.c0 + k - base;
                    if s.len - k >= 16 {
                        out[at..at + 16].copy_from_slice(row);
                    } else {
                        out[at..at + s.len - k].copy_from_slice(&row[..s.len - k]);
                    }
                }
            }
        }
        k0 += kn;
    }
}

/// Deviation from the anchor and presence (0, 0 for a missing sample).
#[inline(always)]
fn dev<T: Sample, const DENSE: bool>(v: T, a: f64) -> (f64, f64) {
    let v = v.to_f64();
    if DENSE || v.is_finite() {
        (v - a, 1.0)
    } else {
        (0.0, 0.0)
    }
}

/// `1 / c` for small whole numbers `c` (window counts): a float32 quotient refined by two Newton
/// steps to float64 precision (cheaper than a float64 division).
#[inline(always)]
fn recip(c: f64) -> f64 {
    let y = (1.0f32 / c as f32) as f64;
    let y = y * (2.0 - c * y);
    y * (2.0 - c * y)
}

/// Outputs `k0 .. k0 + kn` of every lane: direct sums for the first window, running sums after
/// it; results into `st` / `mt` (tile, position, lane) when their flag is set. `DENSE`: no
/// missing sample in the block's reach.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn block<T: Sample, O: Output, const DENSE: bool>(
    x: &[[T; LANES]],
    p: &Params,
    k0: usize,
    kn: usize,
    anchor: &mut [f64; LANES],
    (st, want_std): (&mut Tiles<O>, bool),
    (mt, want_mean): (&mut Tiles<O>, bool),
) {
    let w = p.w;
    let win = &x[k0..k0 + kn + w - 1];
    // anchor: a finite sample of the first window (its centre when none is missing); kept from the
    // block before in lanes without one
    if DENSE {
        for l in 0..LANES {
            anchor[l] = win[p.before][l].to_f64();
        }
    } else {
        for v in &win[..w] {
            for l in 0..LANES {
                let v = v[l].to_f64();
                if v.is_finite() {
                    anchor[l] = v;
                }
            }
        }
    }
    let a = *anchor;
    let (mut s1, mut s2, mut cn) = ([0f64; LANES], [0f64; LANES], [0f64; LANES]);
    for v in &win[..w] {
        for l in 0..LANES {
            let (d, f) = dev::<T, DENSE>(v[l], a[l]);
            s1[l] += d;
            s2[l] += d * d;
            cn[l] += f;
        }
    }
    let wf = w as f64;
    let (inv_full, inv_w) = (1.0 / (wf * (wf - p.ddof)), 1.0 / wf);
    let mut bad = [0f64; LANES];
    // the largest Σd² of the block so far: the running sums' rounding error is relative to it
    let mut s2max = s2;
    for k in 0..kn {
        if k > 0 {
            let (new, old) = (&win[k + w - 1], &win[k - 1]);
            for l in 0..LANES {
                let (dn, f_n) = dev::<T, DENSE>(new[l], a[l]);
                let (d_o, f_o) = dev::<T, DENSE>(old[l], a[l]);
                s1[l] += dn - d_o;
                s2[l] += dn * dn - d_o * d_o;
                cn[l] += f_n - f_o;
                s2max[l] = s2max[l].max(s2[l]);
            }
        }
        let (t, r) = (k / 16, k % 16);
        if want_std {
            let mut var = [0f64; LANES];
            for l in 0..LANES {
                let c = if DENSE { wf } else { cn[l] };
                // a single sample has exactly zero spread (the running sums may still hold the
                // rounding of samples that left the window)
                let nu = if c > 1.5 { (c * s2[l] - s1[l] * s1[l]).max(0.0) } else { 0.0 };
                let ok = c >= p.min_std;
                let v = nu * if DENSE { inv_full } else { recip(c * (c - p.ddof)) };
                var[l] = if ok { v } else { f64::NAN };
                bad[l] += if ok & (c > 1.5) & (nu < KAPPA * c * s2max[l]) { 1.0 } else { 0.0 };
            }
            O::std16(&var, &mut st[t][r]);
        }
        if want_mean {
            for l in 0..LANES {
                let c = if DENSE { wf } else { cn[l] };
                let m = a[l] + s1[l] * if DENSE { inv_w } else { recip(c) };
                mt[t][r][l] = if c >= p.min_mean { O::from_f64(m) } else { O::NAN };
            }
        }
    }
    if want_std && bad.iter().any(|&b| b > 0.0) {
        // Where the spread is tiny against the distance from the anchor, the one-pass sums may have
        // cancelled: recompute the lane's windows exactly (two passes).
        for l in (0..LANES).filter(|&l| bad[l] > 0.0) {
            for k in 0..kn {
                let vals = win[k..k + w].iter().map(|v| v[l].to_f64()).filter(|v| v.is_finite());
                let c = vals.clone().count() as f64;
                if c >= p.min_std {
                    let mu = vals.clone().sum::<f64>() / c;
                    let ss: f64 = vals.map(|v| (v - mu) * (v - mu)).sum();
                    st[k / 16][k % 16][l] = O::std_of(ss, c - p.ddof);
                }
            }
        }
    }
}

/// Transpose the group's inputs into lane layout: position `i` of lane `l` is sample
/// `c0 − before + i` of segment `l`'s row (NaN outside a truncated row, wrapped around with
/// [`Edge::Wrap`]); positions past a segment's reach and unused lanes hold 0 (their results are
/// discarded). Records which 16-position chunks hold a missing sample; returns the span written.
#[inline(always)]
fn fill<T: Sample, O>(
    data: &[T],
    cols: usize,
    p: &Params,
    segs: &[Seg],
    len: usize,
    sc: &mut Scratch<T, O>,
) -> usize {
    let span = (len + p.w - 1).next_multiple_of(16);
    if sc.x.len() < span {
        sc.x.resize(span, MaybeUninit::uninit());
    }
    sc.holes.clear();
    sc.holes.push(0);
    let mut holes = 0;
    for j in (0..span).step_by(16) {
        let mut tile = [[T::ZERO; 16]; LANES];
        for (l, s) in segs.iter().enumerate() {
            let row = &data[s.row * cols..(s.row + 1) * cols];
            let first = s.c0 as isize - p.before as isize + j as isize;
            let reach = s.len + p.w - 1;
            if first >= 0 && first as usize + 16 <= cols && j + 16 <= reach {
                tile[l].copy_from_slice(&row[first as usize..first as usize + 16]);
            } else {
                for (i, v) in tile[l].iter_mut().enumerate().take(reach.saturating_sub(j)) {
                    let c = first + i as isize;
                    *v = sample_at(row, c, p.edge);
                }
            }
        }
        let mut finite = true;
        for row in &tile {
            for v in row {
                finite &= v.to_f64().is_finite();
            }
        }
        holes += u32::from(!finite);
        sc.holes.push(holes);
        let mut t = [[T::ZERO; LANES]; 16];
        transpose16(&tile, &mut t);
        for (d, v) in sc.x[j..j + 16].iter_mut().zip(t) {
            d.write(v);
        }
    }
    span
}

/// `t[j][i] = m[i][j]` (between row layout and lane layout).
#[inline(always)]
fn transpose16<T: Copy>(m: &[[T; 16]; 16], t: &mut [[T; 16]; 16]) {
    for (i, row) in m.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            t[j][i] = v;
        }
    }
}

/// The sample of `row` at column `c`, which may lie outside it: the ring continued across the
/// seam (`Edge::Wrap`) or missing (`Edge::Truncate`).
#[inline(always)]
pub(super) fn sample_at<T: Sample>(row: &[T], c: isize, edge: Edge) -> T {
    let cols = row.len() as isize;
    if (0..cols).contains(&c) {
        row[c as usize]
    } else if edge == Edge::Wrap && cols > 0 {
        row[c.rem_euclid(cols) as usize]
    } else {
        T::NAN
    }
}
