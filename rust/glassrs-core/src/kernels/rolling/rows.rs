//! The row kernel: windows of up to [`MAX_W`] samples, vectorised along the rows.
//!
//! A row is cut into chunks of [`CH`] outputs. Each chunk takes one anchor (a finite sample near
//! its centre, as float64) and the deviations `d = x − anchor` of the samples its windows read.
//! The window sums `Σd` and `Σd²` come from a sum tree along the row: level `k` holds the sums of
//! `2^k` consecutive values (`L_k[i] = L_{k−1}[i] + L_{k−1}[i + 2^(k−1)]`), and a window of `w`
//! samples adds one level per binary digit of `w` (11 = 8 + 2 + 1: `L3[i] + L1[i + 8] + L0[i + 10]`).
//! No sum is carried from one window to the next, so there is no loop-carried dependency and no
//! rounding accumulates along the row: every loop is a plain elementwise pass over short arrays,
//! which the compiler vectorises for the instruction set the caller enables (AVX-512, AVX2 or
//! none: the same operations in the same order, so the same values on every path). With AVX-512,
//! chunks of windows of 2 ..= 15 samples run the register versions of the same trees
//! (`avx512.rs`), which give the same values too.
//!
//! A chunk without missing samples takes the dense path (every window holds `w` samples). A chunk
//! with a missing sample (or one that reaches past a truncated row's end) takes the masked path:
//! missing samples enter the sums as 0 and a third tree sums the counts (with AVX-512 the chunk's
//! samples are checked first, so it goes straight to the masked register kernel; elsewhere the
//! dense pass runs first and its non-finite sums send the chunk to the masked loops). Windows
//! where `Σd² − (Σd)²/n` could have cancelled (spread tiny against the distance from the anchor)
//! are recomputed exactly with two passes.

// `!(a >= b)` is meant: true where either side is NaN (a missing sample reached the sums).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::lanes::{sample_at, Params};
use super::{Edge, Output, Sample};

/// Longest window the row kernel takes (longer ones go to the lane kernel).
pub(super) const MAX_W: usize = 32;
/// Outputs per chunk.
const CH: usize = 128;
/// One bit per output of a chunk.
pub(super) type Redo = u128;
/// Positions a chunk reads at most, rounded up to a whole number of vectors.
const BUF: usize = (CH + MAX_W - 1).next_multiple_of(8);
/// Tree levels: sums of 1, 2, 4, …, 32 values.
const LEVELS: usize = 6;
/// Variances below `KAPPA · Σd²` (dense) or `KAPPA · n · Σd²` (masked, numerator `nΣd² − (Σd)²`)
/// are recomputed with two passes. The tree's rounding error of the numerator is at most about
/// `16 ε` of that bound (ε = 2⁻⁵³; depth ≤ 5 levels plus the final terms), so the rest keep a
/// relative error below `16 ε / KAPPA` ≈ 5e-10 of the variance in the worst case.
const KAPPA: f64 = 1.0 / (1u64 << 18) as f64;

/// Chunks a batch runs together: each tree level is built over the whole batch in one pass, so a
/// level is read long after it was written (short passes would stall on store forwarding).
const BATCH: usize = 4;

/// Scratch of one worker: the sum trees of a batch and of one chunk, the padded samples.
pub(super) struct Scratch<'a, T> {
    batch: &'a mut Tree,
    one: &'a mut Tree,
    /// Samples of the chunks at a row's ends (edge handling applied).
    pad: [[T; BUF]; BATCH],
}

thread_local! {
    /// The trees of this thread, kept between calls (a frame's call is too short to allocate
    /// and clear them each time).
    static TREES: std::cell::RefCell<Option<Box<(Tree, Tree)>>> = const { std::cell::RefCell::new(None) };
}

/// Run `f` with this thread's scratch.
pub(super) fn with_scratch<T: Sample, R>(f: impl FnOnce(&mut Scratch<'_, T>) -> R) -> R {
    let fresh = || Box::new((Tree::new(BATCH), Tree::new(1)));
    let run = |trees: &mut (Tree, Tree)| {
        let (batch, one) = trees;
        f(&mut Scratch { batch, one, pad: [[T::ZERO; BUF]; BATCH] })
    };
    TREES.with(|cell| match cell.try_borrow_mut() {
        Ok(mut slot) => run(slot.get_or_insert_with(fresh)),
        // not reached (no call nests in another on one thread); a fresh scratch is still correct
        Err(_) => run(&mut fresh()),
    })
}

/// The levels of Σd, Σd² and the counts over `chunks` chunks (chunk `b` at `b · BUF`), and the
/// window sums (chunk `b` at `b · CH`).
struct Tree {
    d: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    n: Vec<Vec<f64>>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    cn: Vec<f64>,
}

impl Tree {
    fn new(chunks: usize) -> Tree {
        let lv = || vec![vec![0.0; chunks * BUF]; LEVELS];
        let s = || vec![0.0; chunks * CH];
        Tree { d: lv(), q: lv(), n: lv(), s1: s(), s2: s(), cn: s() }
    }
}

/// The levels a window of `w` adds: (level, offset) from the highest digit down.
#[inline(always)]
pub(super) fn terms(w: usize) -> ([(usize, usize); LEVELS], usize) {
    let mut t = [(0, 0); LEVELS];
    let (mut k, mut off) = (0, 0);
    for lv in (0..LEVELS).rev() {
        if w >> lv & 1 == 1 {
            t[k] = (lv, off);
            k += 1;
            off += 1 << lv;
        }
    }
    (t, k)
}

/// Build levels `1 ..= top` of `l` from level 0 (valid on its first `len` positions).
#[inline(always)]
fn levels(l: &mut [Vec<f64>], len: usize, top: usize) {
    let mut valid = len;
    for k in 1..=top {
        let h = 1 << (k - 1);
        valid -= h;
        let (lo, hi) = l.split_at_mut(k);
        let prev = &lo[k - 1][..valid + h];
        for (o, (a, b)) in hi[0][..valid].iter_mut().zip(prev.iter().zip(&prev[h..])) {
            *o = a + b;
        }
    }
}

/// `out[i] = Σ_t l[lv_t][base + i + off_t]` for `i < n`, adding the terms in order.
#[inline(always)]
fn window_sums(out: &mut [f64], l: &[Vec<f64>], base: usize, t: &[(usize, usize)], n: usize) {
    let s = |j: usize| &l[t[j].0][base + t[j].1..base + t[j].1 + n];
    let out = &mut out[..n];
    match t.len() {
        1 => out.copy_from_slice(s(0)),
        2 => {
            for (o, (a, b)) in out.iter_mut().zip(s(0).iter().zip(s(1))) {
                *o = a + b;
            }
        }
        _ => {
            for (o, ((a, b), c)) in out.iter_mut().zip(s(0).iter().zip(s(1)).zip(s(2))) {
                *o = a + b + c;
            }
            for j in 3..t.len() {
                for (o, v) in out.iter_mut().zip(s(j)) {
                    *o += v;
                }
            }
        }
    }
}

/// The samples chunk `c0 .. c0 + n` of `row` reads: the row itself inside it, a padded copy
/// (NaN past a truncated row's ends, wrapped around a ring) at its ends.
#[inline(always)]
fn chunk_src<'a, T: Sample>(row: &'a [T], p: &Params, c0: usize, n: usize, pad: &'a mut [T; BUF]) -> &'a [T] {
    let cols = row.len();
    let len = n + p.w - 1;
    let first = c0 as isize - p.before as isize;
    if first >= 0 && first as usize + len <= cols {
        return &row[first as usize..first as usize + len];
    }
    for (i, v) in pad[..len].iter_mut().enumerate() {
        let c = first + i as isize;
        *v = sample_at(row, c, p.edge);
    }
    &pad[..len]
}

/// Outputs `c_lo .. c_hi` of one row (`row`: its samples, `mean` / `std`: those outputs).
/// `AVX512`: the caller runs with AVX-512F/VL (dense chunks of windows of 2 ..= 15 samples then
/// take the register kernel; the same values).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn piece<T: Sample, O: Output, const AVX512: bool>(
    row: &[T],
    p: &Params,
    c_lo: usize,
    c_hi: usize,
    mut mean: Option<&mut [O]>,
    mut std: Option<&mut [O]>,
    scratch: &mut Scratch<'_, T>,
) {
    let Scratch { batch: sc, one, pad } = scratch;
    let (sc, one): (&mut Tree, &mut Tree) = (sc, one);
    let w = p.w;
    let (t, nt) = terms(w);
    let t = &t[..nt];
    let top = t[0].0;
    let wf = w as f64;
    // a dense window holds w samples: results only where w reaches the thresholds
    let (dense_std, dense_mean) = (wf >= p.min_std, wf >= p.min_mean);
    let (inv_n, inv_den) = (1.0 / wf, 1.0 / (wf - p.ddof));
    let fast = AVX512 && (2..=15).contains(&w);
    // a window of one sample has exactly zero spread (Σd² − (Σd)² is exactly 0): nothing to redo
    let kappa = if w == 1 { 0.0 } else { KAPPA };
    let rc = Recips::new(p);
    let cols = row.len();
    let after = w - 1 - p.before;
    let mut c0 = c_lo;
    while c0 < c_hi {
        // chunks of the batch: outputs offs[b] .. offs[b + 1] from c0; with truncated edges the
        // outputs whose windows reach past the row's ends get chunks of their own (masked path)
        let mut offs = [0usize; BATCH + 1];
        let mut edge = [false; BATCH];
        let mut nb = 0;
        while nb < BATCH && c0 + offs[nb] < c_hi {
            let start = c0 + offs[nb];
            let mut n = CH.min(c_hi - start);
            if p.edge == Edge::Truncate {
                for e in [p.before, cols - after] {
                    if start < e && e < start + n {
                        n = e - start;
                    }
                }
                edge[nb] = start < p.before || start + n > cols - after;
            }
            offs[nb + 1] = offs[nb] + n;
            nb += 1;
        }
        let total = offs[nb];
        let mut srcs: [&[T]; BATCH] = [&[]; BATCH];
        let mut anchors = [0f64; BATCH];
        // chunks with a missing sample (register path: they take the masked register kernel)
        let mut holey = [false; BATCH];
        for (b, pad) in pad.iter_mut().enumerate().take(nb) {
            let n = offs[b + 1] - offs[b];
            let src = chunk_src(row, p, c0 + offs[b], n, pad);
            let a = anchor(src);
            let at = b * BUF;
            // dense (speculative: a missing sample turns its windows' sums non-finite, which the
            // conditioning test below flags)
            if fast {
                // missing samples as NaN (the masked register kernel counts the others)
                let mut miss = 0u32;
                for (d, v) in sc.d[0][at..at + src.len()].iter_mut().zip(src) {
                    let m = v.missing();
                    miss += u32::from(m);
                    *d = if m { f64::NAN } else { v.to_f64() - a };
                }
                holey[b] = miss > 0 || edge[b];
            } else {
                for ((d, q), v) in sc.d[0][at..at + src.len()].iter_mut().zip(&mut sc.q[0][at..]).zip(src) {
                    let x = v.to_f64() - a;
                    *d = x;
                    *q = x * x;
                }
            }
            srcs[b] = src;
            anchors[b] = a;
        }
        let mut out_s = std.as_deref_mut().map(|s| &mut s[c0 - c_lo..c0 - c_lo + total]);
        let mut out_m = mean.as_deref_mut().map(|m| &mut m[c0 - c_lo..c0 - c_lo + total]);
        // outputs to redo, per chunk (every output of an edge chunk)
        let mut redo: [Redo; BATCH] = std::array::from_fn(|b| if edge[b] { Redo::MAX } else { 0 });
        if !dense_std {
            // no window can hold enough samples
            if let Some(o) = out_s.as_deref_mut() {
                o.fill(O::NAN);
            }
        }
        if !dense_mean {
            if let Some(o) = out_m.as_deref_mut() {
                o.fill(O::NAN);
            }
        }
        let want_s = out_s.is_some() && dense_std;
        let want_m = out_m.is_some() && dense_mean;
        if fast {
            #[cfg(target_arch = "x86_64")]
            for (b, r) in redo.iter_mut().enumerate().take(nb) {
                let rg = offs[b]..offs[b + 1];
                let d = &sc.d[0][b * BUF..(b + 1) * BUF];
                if holey[b] {
                    // every window may hold fewer than w samples: the thresholds apply per window
                    let s = out_s.as_deref_mut().map(|o| &mut o[rg.clone()]);
                    let m = out_m.as_deref_mut().map(|o| &mut o[rg.clone()]);
                    let c = super::avx512::MaskedConsts {
                        min_std: p.min_std,
                        inv_var: std::array::from_fn(|c| rc.var[c]),
                        inv_mean: std::array::from_fn(|c| rc.mean[c]),
                        kappa: KAPPA,
                    };
                    // SAFETY: `AVX512`: the caller runs with AVX-512F/VL.
                    *r = unsafe { masked_avx512(w, d, rg.len(), anchors[b], &c, s, m) };
                } else {
                    let s = out_s.as_deref_mut().filter(|_| want_s).map(|o| &mut o[rg.clone()]);
                    let m = out_m.as_deref_mut().filter(|_| want_m).map(|o| &mut o[rg.clone()]);
                    let c = super::avx512::Consts { inv_n, inv_den, kappa: KAPPA };
                    // SAFETY: as above.
                    *r = unsafe { dense_avx512(w, d, rg.len(), anchors[b], &c, s, m) };
                }
            }
        } else {
            let span = (nb - 1) * BUF + srcs[nb - 1].len();
            levels(&mut sc.d, span, top);
            levels(&mut sc.q, span, top);
            for b in 0..nb {
                let n = offs[b + 1] - offs[b];
                window_sums(&mut sc.s1[offs[b]..], &sc.d, b * BUF, t, n);
                window_sums(&mut sc.s2[offs[b]..], &sc.q, b * BUF, t, n);
            }
            let (s1, s2) = (&sc.s1[..total], &sc.s2[..total]);
            let mut bad = false;
            if let Some(out) = out_s.as_deref_mut().filter(|_| want_s) {
                let mut nbad = 0u32;
                for (o, (&s1, &s2)) in out.iter_mut().zip(s1.iter().zip(s2)) {
                    let nu = s2 - s1 * (s1 * inv_n);
                    nbad += u32::from(!(nu >= kappa * s2));
                    *o = O::root(nu.max(0.0) * inv_den);
                }
                bad = nbad > 0;
            }
            if let Some(out) = out_m.as_deref_mut().filter(|_| want_m) {
                let mut fin = true;
                for b in 0..nb {
                    let (a, rg) = (anchors[b], offs[b]..offs[b + 1]);
                    for (o, &s1) in out[rg.clone()].iter_mut().zip(&s1[rg]) {
                        fin &= s1.is_finite();
                        *o = O::from_f64(a + s1 * inv_n);
                    }
                }
                bad |= !fin;
            }
            if bad {
                for (b, r) in redo.iter_mut().enumerate().take(nb) {
                    for (i, (&s1, &s2)) in s1[offs[b]..offs[b + 1]].iter().zip(&s2[offs[b]..]).enumerate() {
                        let nu = s2 - s1 * (s1 * inv_n);
                        let flag = (want_s && !(nu >= kappa * s2)) || (want_m && !s1.is_finite());
                        *r |= Redo::from(flag) << i;
                    }
                }
            }
        }
        for (b, src) in srcs.iter().enumerate().take(nb) {
            if redo[b] == 0 {
                continue;
            }
            let rg = offs[b]..offs[b + 1];
            if holey[b] || (!edge[b] && src.iter().all(|v| v.to_f64().is_finite())) {
                // ill-conditioned windows of a dense chunk, or of a chunk the masked register
                // kernel took
                if let Some(out) = out_s.as_deref_mut().filter(|_| want_s) {
                    exact(src, p, redo[b], &mut out[rg]);
                }
            } else {
                let m = out_m.as_deref_mut().map(|o| &mut o[rg.clone()]);
                let s = out_s.as_deref_mut().map(|o| &mut o[rg.clone()]);
                masked::<T, O>(src, p, &rc, rg.len(), anchors[b], t, one, m, s);
            }
        }
        c0 += total;
    }
}

/// `$f::<W, O>(args)` with the window length `$w` (2 ..= 15) as the constant `W`; `Redo::MAX`
/// for any other length.
#[cfg(target_arch = "x86_64")]
macro_rules! by_window {
    ($w:expr, $f:ident $args:tt) => {
        by_window!(@ $w, $f $args, 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
    };
    (@ $w:expr, $f:ident $args:tt, $($k:literal)*) => {
        match $w {
            $($k => $f::<$k, O> $args,)*
            _ => Redo::MAX,
        }
    };
}

/// [`super::avx512::dense`] for a window of `w` (2 ..= 15) samples.
///
/// # Safety
/// AVX-512F/VL are available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dense_avx512<O: Output>(
    w: usize,
    d: &[f64],
    n: usize,
    a: f64,
    c: &super::avx512::Consts,
    s: Option<&mut [O]>,
    m: Option<&mut [O]>,
) -> Redo {
    use super::avx512::dense;
    // SAFETY: the caller guarantees the features.
    unsafe { by_window!(w, dense(d, n, a, c, s, m)) }
}

/// [`super::avx512::masked`] for a window of `w` (2 ..= 15) samples.
///
/// # Safety
/// AVX-512F/VL are available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn masked_avx512<O: Output>(
    w: usize,
    d: &[f64],
    n: usize,
    a: f64,
    c: &super::avx512::MaskedConsts,
    s: Option<&mut [O]>,
    m: Option<&mut [O]>,
) -> Redo {
    use super::avx512::masked;
    // SAFETY: the caller guarantees the features.
    unsafe { by_window!(w, masked(d, n, a, c, s, m)) }
}

/// A finite sample of the chunk, the one nearest its centre (0 when none is finite).
#[inline(always)]
fn anchor<T: Sample>(src: &[T]) -> f64 {
    let mid = src.len() / 2;
    let v = src[mid].to_f64();
    if v.is_finite() {
        return v;
    }
    (1..src.len())
        .flat_map(|k| [mid.checked_sub(k), Some(mid + k)])
        .flatten()
        .filter_map(|i| src.get(i).map(|v| v.to_f64()))
        .find(|v| v.is_finite())
        .unwrap_or(0.0)
}

/// The factors of a window's finite-sample count `c` (0 ..= [`MAX_W`]) in the masked paths:
/// `1 / (c (c − ddof))` for the variance and `1 / c` for the mean, NaN where `c` is below the
/// threshold (a product with them is then NaN: no result). A product with a rounded reciprocal
/// adds at most one rounding (2⁻⁵³ relative) against a division, and needs no divider.
pub(super) struct Recips {
    pub var: [f64; MAX_W + 1],
    pub mean: [f64; MAX_W + 1],
}

impl Recips {
    pub fn new(p: &Params) -> Recips {
        Recips {
            var: std::array::from_fn(|c| {
                let c = c as f64;
                if c >= p.min_std {
                    1.0 / (c * (c - p.ddof))
                } else {
                    f64::NAN
                }
            }),
            mean: std::array::from_fn(|c| {
                let c = c as f64;
                if c >= p.min_mean {
                    1.0 / c
                } else {
                    f64::NAN
                }
            }),
        }
    }
}

/// The masked path of a chunk: missing samples count as absent.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn masked<T: Sample, O: Output>(
    src: &[T],
    p: &Params,
    rc: &Recips,
    n: usize,
    a: f64,
    t: &[(usize, usize)],
    sc: &mut Tree,
    out_m: Option<&mut [O]>,
    out_s: Option<&mut [O]>,
) {
    let len = src.len();
    for (((d, q), c), v) in
        sc.d[0][..len].iter_mut().zip(&mut sc.q[0][..len]).zip(&mut sc.n[0][..len]).zip(src)
    {
        let x = v.to_f64();
        let f = x.is_finite();
        let x = if f { x - a } else { 0.0 };
        *d = x;
        *q = x * x;
        *c = if f { 1.0 } else { 0.0 };
    }
    let top = t[0].0;
    levels(&mut sc.d, len, top);
    levels(&mut sc.q, len, top);
    levels(&mut sc.n, len, top);
    window_sums(&mut sc.s1, &sc.d, 0, t, n);
    window_sums(&mut sc.s2, &sc.q, 0, t, n);
    window_sums(&mut sc.cn, &sc.n, 0, t, n);
    if let Some(out) = out_s {
        let mut bad = 0u32;
        for (o, ((&s1, &s2), &c)) in out.iter_mut().zip(sc.s1.iter().zip(&sc.s2).zip(&sc.cn)) {
            // a single sample has exactly zero spread
            let nu = if c > 1.5 { c * s2 - s1 * s1 } else { 0.0 };
            let ok = c >= p.min_std;
            bad += u32::from(ok & (c > 1.5) & !(nu >= KAPPA * c * s2));
            *o = O::root(nu.max(0.0) * rc.var[c as usize]);
        }
        if bad > 0 {
            let mut redo: Redo = 0;
            for (i, ((&s1, &s2), &c)) in sc.s1.iter().zip(&sc.s2).zip(&sc.cn).take(n).enumerate() {
                let flag = c > 1.5 && c >= p.min_std && !(c * s2 - s1 * s1 >= KAPPA * c * s2);
                redo |= Redo::from(flag) << i;
            }
            exact(src, p, redo, out);
        }
    }
    if let Some(out) = out_m {
        for (o, (&s1, &c)) in out.iter_mut().zip(sc.s1.iter().zip(&sc.cn)) {
            *o = O::from_f64(a + s1 * rc.mean[c as usize]);
        }
    }
}

/// Recompute with two passes the windows `i` whose bit is set in `redo` (their one-pass
/// variance may have cancelled).
#[cold]
#[inline(never)]
fn exact<T: Sample, O: Output>(src: &[T], p: &Params, redo: Redo, out: &mut [O]) {
    let w = p.w;
    for (i, o) in out.iter_mut().enumerate().filter(|(i, _)| redo >> i & 1 == 1) {
        let vals = src[i..i + w].iter().map(|v| v.to_f64()).filter(|v| v.is_finite());
        let k = vals.clone().count() as f64;
        *o = if k >= p.min_std {
            let mu = vals.clone().sum::<f64>() / k;
            let ss: f64 = vals.map(|v| (v - mu) * (v - mu)).sum();
            O::std_of(ss, k - p.ddof)
        } else {
            O::NAN
        };
    }
}
