//! Sliding-window statistics along rings: rolling mean and standard deviation, jumps.
//!
//! The data are `rows × cols` values in row-major order (a frame's rings × columns, or any 1-D
//! or 2-D array); every statistic runs along a row. The window of column `c` holds the columns
//! `c − before ..= c + after` ([`Window`]).
//!
//! - **Missing values.** A non-finite value (NaN = no return, ±Inf) is missing: the statistics of
//!   a window are those of its finite samples. When fewer than `min_count` finite samples (or not
//!   more than `ddof`) are in a window, the result is NaN.
//! - **Edges.** [`Edge::Truncate`]: the window is cut at the ends of the row (fewer samples there;
//!   a window longer than the row covers the whole row). [`Edge::Wrap`]: the row is a closed ring
//!   (a full 360° rotation): the window continues across the seam; the window must then not be
//!   longer than the row.
//! - **Accuracy.** float64 sums over data shifted by a local anchor (the first finite value of
//!   each block of columns). Windows of up to 64 samples (the usual case) are summed directly per
//!   block of 128 columns, by doubling (sums of 1, 2, 4, … samples), so no rounding accumulates;
//!   longer windows use running sums restarted every 64 columns. Windows whose spread is below
//!   1e-3 of their distance from the anchor (where one-pass sums would cancel) are recomputed
//!   exactly with two passes. The result matches a two-pass float64 reference to about 1e-12
//!   relative, also on data offset by +1000 (where float32 running sums lose the third digit).
//! - **Cost.** Windows up to 64: O(log w) vector passes per sample, input read in place, results
//!   written in place; longer windows: O(n) per row independent of the window length (running sums
//!   vectorised over 8 blocks of a row at once). AVX-512 / AVX2 chosen at run time. Inputs of a
//!   frame's size (under 65,536 values) run on the calling thread; larger ones split rows over rayon.

#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::error::{Error, Result};

/// How a window behaves at the ends of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// Cut the window at the row's ends.
    Truncate,
    /// The row is a closed ring: the window wraps around.
    Wrap,
}

impl Edge {
    /// Parse `"truncate"` or `"wrap"`.
    pub fn parse(s: &str) -> Result<Edge> {
        match s {
            "truncate" => Ok(Edge::Truncate),
            "wrap" => Ok(Edge::Wrap),
            _ => Err(Error::input("edge", "\"truncate\" or \"wrap\"", format!("{s:?}"))),
        }
    }
}

/// A sliding window: `before` samples before the centre, `after` after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// Samples before the centre (H of the paper).
    pub before: usize,
    /// Samples after the centre (J of the paper).
    pub after: usize,
    /// Fewest finite samples a window needs for a result (else NaN); at least 1.
    pub min_count: usize,
    /// Delta degrees of freedom of the standard deviation: divisor `count − ddof` (0: population,
    /// as the paper's Eq. 5; 1: sample).
    pub ddof: usize,
    /// Edge handling.
    pub edge: Edge,
}

impl Default for Window {
    /// The paper's window: 5 + 1 + 5 = 11 samples, min_count 1, ddof 0, truncated edges.
    fn default() -> Self {
        Window { before: 5, after: 5, min_count: 1, ddof: 0, edge: Edge::Truncate }
    }
}

impl Window {
    /// Samples in a full window: `before + 1 + after`.
    pub fn len(&self) -> usize {
        self.before + 1 + self.after
    }

    /// Never true (a window holds at least its centre); present for clippy's `len` convention.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Check the window against a row length.
    pub fn validate(&self, cols: usize) -> Result<()> {
        if self.min_count == 0 {
            return Err(Error::input("min_count", "at least 1", 0));
        }
        if self.before > 1 << 20 || self.after > 1 << 20 {
            return Err(Error::input("before/after", "at most 2^20 samples", self.before.max(self.after)));
        }
        if self.edge == Edge::Wrap && self.len() > cols {
            return Err(Error::input(
                "window",
                format!("at most the row length {cols} with edge=\"wrap\" (before + 1 + after)"),
                format!("{} samples", self.len()),
            ));
        }
        Ok(())
    }
}

/// An input sample type (read as float64).
pub trait Sample: Copy + Send + Sync {
    fn to_f64(self) -> f64;
}
impl Sample for f32 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}
impl Sample for f64 {
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

/// An output type: float64, or float32 (rounded once from the float64 statistics).
pub trait Output: Copy + Send + Sync + Default {
    const NAN: Self;
    fn from_f64(v: f64) -> Self;
    /// `sqrt(num / den)`, float32 outputs divide and take the root in float32.
    fn std_of(num: f64, den: f64) -> Self;
    /// `sqrt(var)`; float32 outputs take the root in float32.
    fn std_from_var(var: f64) -> Self;
    /// `out[i] = sqrt(var[i])` (NaN stays NaN).
    #[inline(always)]
    fn std_block(var: &[f64], out: &mut [Self]) {
        for (o, &v) in out.iter_mut().zip(var) {
            *o = Self::std_from_var(v);
        }
    }
}
impl Output for f64 {
    const NAN: Self = f64::NAN;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn std_of(num: f64, den: f64) -> Self {
        (num / den).sqrt()
    }
    #[inline(always)]
    fn std_from_var(var: f64) -> Self {
        var.sqrt()
    }
    /// A float32 reciprocal root refined by one float64 Newton step (relative error ≈ 1e-14,
    /// far below the float64 sums' own) where every value of the block lies in [1e-30, 1e30];
    /// the exact root otherwise.
    #[inline(always)]
    fn std_block(var: &[f64], out: &mut [Self]) {
        if var.iter().fold(true, |ok, &v| ok & (1e-30..=1e30).contains(&v)) {
            for (o, &v) in out.iter_mut().zip(var) {
                let y = 1.0 / (v as f32).sqrt();
                let y = y as f64;
                let y = y * (1.5 - 0.5 * v * y * y);
                *o = v * y;
            }
        } else {
            for (o, &v) in out.iter_mut().zip(var) {
                *o = v.sqrt();
            }
        }
    }
}
impl Output for f32 {
    const NAN: Self = f32::NAN;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn std_of(num: f64, den: f64) -> Self {
        (num as f32 / den as f32).sqrt()
    }
    #[inline(always)]
    fn std_from_var(var: f64) -> Self {
        (var as f32).sqrt()
    }
}

const LANES: usize = 8;
const MAX_BLOCK: usize = 64;

/// Scratch buffers of one worker (reused across rows).
struct Scratch<O> {
    x: Vec<f64>,
    v: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    cn: Vec<f64>,
    anchors: Vec<f64>,
    out: Vec<O>,
    mean: Vec<O>,
}

impl<O> Default for Scratch<O> {
    fn default() -> Self {
        Scratch {
            x: vec![],
            v: vec![],
            s1: vec![],
            s2: vec![],
            cn: vec![],
            anchors: vec![],
            out: vec![],
            mean: vec![],
        }
    }
}

/// Rolling mean and/or standard deviation of every row of `data` (`rows × cols`, row-major).
/// Writes into `mean` and `std` (each `rows × cols`, when given). See the module docs for missing
/// values, edges and accuracy.
pub fn rolling<T: Sample, O: Output>(
    data: &[T],
    rows: usize,
    cols: usize,
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
) -> Result<()> {
    let n = rows.checked_mul(cols).ok_or_else(|| Error::input("shape", "rows*cols to fit", "overflow"))?;
    if data.len() != n {
        return Err(Error::input("data", format!("{rows}×{cols} = {n} values"), data.len()));
    }
    for (name, o) in [("mean", &mean), ("std", &std)] {
        if let Some(o) = o {
            if o.len() != n {
                return Err(Error::input(name, format!("{n} values"), o.len()));
            }
        }
    }
    if n == 0 {
        return Ok(());
    }
    win.validate(cols)?;
    // Rows per task: about 16k values, so one VLP-16 frame splits over two workers.
    let rows_per_task = (16_384 / cols).max(1);
    let data_chunks = data.chunks(rows_per_task * cols);
    let mean_chunks: Vec<Option<&mut [O]>> = match mean {
        Some(m) => m.chunks_mut(rows_per_task * cols).map(Some).collect(),
        None => (0..data_chunks.len()).map(|_| None).collect(),
    };
    let std_chunks: Vec<Option<&mut [O]>> = match std {
        Some(m) => m.chunks_mut(rows_per_task * cols).map(Some).collect(),
        None => (0..data_chunks.len()).map(|_| None).collect(),
    };
    let tasks: Vec<_> = data_chunks.zip(mean_chunks).zip(std_chunks).map(|((d, m), s)| (d, m, s)).collect();
    let fast = win.len() <= FAST_MAX_W;
    let run = |scratch: &mut (Scratch<O>, FastScratch),
               (d, mut m, mut s): (&[T], Option<&mut [O]>, Option<&mut [O]>)| {
        for (r, row) in d.chunks(cols).enumerate() {
            let mr = m.as_deref_mut().map(|m| &mut m[r * cols..(r + 1) * cols]);
            let sr = s.as_deref_mut().map(|s| &mut s[r * cols..(r + 1) * cols]);
            if fast {
                row_fast(row, win, mr, sr, &mut scratch.1);
            } else {
                row_stats(row, win, mr, sr, &mut scratch.0);
            }
        }
    };
    // Small inputs (one frame) run on the calling thread: handing ~30k samples to the pool costs
    // more than it saves.
    if tasks.len() == 1 || n < 1 << 16 || rayon::current_num_threads() == 1 {
        let mut scratch = (Scratch::<O>::default(), FastScratch::default());
        for t in tasks {
            run(&mut scratch, t);
        }
    } else {
        tasks.into_par_iter().for_each_init(Default::default, run);
    }
    Ok(())
}

/// Rolling standard deviation, float64 out.
pub fn rolling_std<T: Sample>(data: &[T], rows: usize, cols: usize, win: &Window) -> Result<Vec<f64>> {
    let mut out = vec![0.0; data.len()];
    rolling(data, rows, cols, win, None, Some(&mut out))?;
    Ok(out)
}

/// Rolling mean, float64 out.
pub fn rolling_mean<T: Sample>(data: &[T], rows: usize, cols: usize, win: &Window) -> Result<Vec<f64>> {
    let mut out = vec![0.0; data.len()];
    rolling(data, rows, cols, win, Some(&mut out), None)?;
    Ok(out)
}

/// One row: blocks of at most 64 columns, 8 blocks at a time in the SIMD lanes; the widest
/// instruction set of the CPU is picked at run time.
fn row_stats<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut Scratch<O>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { row_stats_avx512(row, win, mean, std, sc) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: as above.
            unsafe { row_stats_avx2(row, win, mean, std, sc) };
            return;
        }
    }
    row_stats_body(row, win, mean, std, sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn row_stats_avx512<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut Scratch<O>,
) {
    row_stats_body(row, win, mean, std, sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn row_stats_avx2<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut Scratch<O>,
) {
    row_stats_body(row, win, mean, std, sc)
}

#[inline(always)]
fn row_stats_body<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut Scratch<O>,
) {
    let n = row.len();
    let w = win.len();
    // The row is cut into `lanes` blocks of `blk` columns (at most 64: the working set stays in
    // L1); lane l holds the window inputs of block l, lane-interleaved (slot i of lane l at
    // `i*lanes + l`, column `l*blk + i − before`), so every step below is a contiguous vector loop.
    let lanes = LANES * n.div_ceil(LANES * MAX_BLOCK).max(1);
    let blk = n.div_ceil(lanes).max(1);
    let span = blk + w;
    prepare(row, win, lanes, blk, span, sc);
    let minc = win.min_count.max(win.ddof + 1) as f64;
    let minm = win.min_count as f64;
    let ddof = win.ddof as f64;
    let (want_mean, want_std) = (mean.is_some(), std.is_some());
    let m = blk * lanes;
    sc.out.clear();
    sc.out.resize(if want_std { m } else { 0 }, O::NAN);
    sc.mean.clear();
    sc.mean.resize(if want_mean { m } else { 0 }, O::NAN);
    for b in [&mut sc.s1, &mut sc.s2, &mut sc.cn] {
        b.clear();
        b.resize(lanes, 0.0);
    }
    let (s1, s2, cn) = (&mut sc.s1[..lanes], &mut sc.s2[..lanes], &mut sc.cn[..lanes]);
    let (x, v, anchors) = (&sc.x[..], &sc.v[..], &sc.anchors[..lanes]);
    for i in 0..w {
        let (xa, va) = (&x[i * lanes..(i + 1) * lanes], &v[i * lanes..(i + 1) * lanes]);
        for l in 0..lanes {
            s1[l] += xa[l];
            s2[l] += xa[l] * xa[l];
            cn[l] += va[l];
        }
    }
    let mut flagged = 0usize;
    for i in 0..blk {
        let (xo, vo) = (&x[i * lanes..(i + 1) * lanes], &v[i * lanes..(i + 1) * lanes]);
        let (xi, vi) = (&x[(i + w) * lanes..(i + w + 1) * lanes], &v[(i + w) * lanes..(i + w + 1) * lanes]);
        if want_std {
            let out = &mut sc.out[i * lanes..(i + 1) * lanes];
            for l in 0..lanes {
                let c = cn[l];
                let nu = (c * s2[l] - s1[l] * s1[l]).max(0.0);
                let ok = c >= minc;
                let val = O::std_of(nu, c * (c - ddof));
                out[l] = if ok { val } else { O::NAN };
                // (a single sample has exactly zero spread: never flagged)
                flagged += usize::from(ok & (c > 1.5) & (nu * 1e6 < s1[l] * s1[l]));
            }
        }
        if want_mean {
            let out = &mut sc.mean[i * lanes..(i + 1) * lanes];
            for l in 0..lanes {
                let c = cn[l];
                let val = O::from_f64(anchors[l] + s1[l] / c);
                out[l] = if c >= minm { val } else { O::NAN };
            }
        }
        for l in 0..lanes {
            let d = xi[l] - xo[l];
            s1[l] += d;
            s2[l] += d * (xi[l] + xo[l]);
            cn[l] += vi[l] - vo[l];
        }
    }
    if flagged > 0 {
        // Where the window's spread is tiny against its distance from the anchor, the one-pass
        // sums cancel: recompute those windows exactly (two passes).
        for i in 0..blk {
            for l in (0..lanes).take_while(|&l| l * blk + i < n) {
                let slots = (i..i + w).map(|k| k * lanes + l).filter(|&k| v[k] != 0.0);
                let c = slots.clone().count() as f64;
                if c < minc {
                    continue;
                }
                let sum = slots.clone().map(|k| x[k]).sum::<f64>();
                let mu = sum / c;
                let ss: f64 = slots.map(|k| (x[k] - mu) * (x[k] - mu)).sum();
                if ss * c * 1e6 < sum * sum * c || ss == 0.0 {
                    sc.out[i * lanes + l] = O::std_of(ss, c - ddof);
                }
            }
        }
    }
    if let Some(so) = std {
        scatter(&sc.out, lanes, blk, so);
    }
    if let Some(mo) = mean {
        scatter(&sc.mean, lanes, blk, mo);
    }
}

/// Lane-interleaved, anchored inputs: `x[i*lanes + l]` = value − anchor of lane l (0 if missing
/// or outside a truncated row), `v` = 1 where present.
#[inline(always)]
fn prepare<T: Sample, O>(
    row: &[T],
    win: &Window,
    lanes: usize,
    blk: usize,
    span: usize,
    sc: &mut Scratch<O>,
) {
    let n = row.len();
    sc.x.clear();
    sc.x.resize(span * lanes, 0.0);
    sc.v.clear();
    sc.v.resize(span * lanes, 0.0);
    sc.anchors.clear();
    sc.anchors.resize(lanes, 0.0);
    let (xs, vs) = (&mut sc.x[..], &mut sc.v[..]);
    for l in 0..lanes {
        let start = l * blk;
        if start >= n {
            break;
        }
        let first = start as isize - win.before as isize;
        let lo = (-first).max(0) as usize;
        let hi = ((n as isize - first).max(0) as usize).min(span);
        let inside = &row[(first + lo as isize) as usize..(first + hi as isize) as usize];
        let anchor = inside.iter().map(|v| v.to_f64()).find(|v| v.is_finite()).unwrap_or(0.0);
        sc.anchors[l] = anchor;
        assert!((lo + inside.len()) * lanes <= xs.len() && xs.len() == vs.len());
        let (xp, vp) = (xs.as_mut_ptr(), vs.as_mut_ptr());
        for (k, a) in inside.iter().enumerate() {
            let a = a.to_f64();
            let ok = a.is_finite();
            let i = (lo + k) * lanes + l;
            // SAFETY: i < (lo + inside.len()) * lanes <= len, asserted above.
            unsafe {
                *xp.add(i) = if ok { a - anchor } else { 0.0 };
                *vp.add(i) = if ok { 1.0 } else { 0.0 };
            }
        }
        if win.edge == Edge::Wrap {
            for i in (0..lo).chain(hi..span) {
                let a = row[(first + i as isize).rem_euclid(n as isize) as usize].to_f64();
                let ok = a.is_finite();
                xs[i * lanes + l] = if ok { a - anchor } else { 0.0 };
                vs[i * lanes + l] = if ok { 1.0 } else { 0.0 };
            }
        }
    }
}

/// Lane-interleaved block results → the row.
#[inline(always)]
fn scatter<O: Output>(src: &[O], lanes: usize, blk: usize, dst: &mut [O]) {
    for (l, d) in dst.chunks_mut(blk).enumerate() {
        assert!(d.len() <= blk && blk * lanes <= src.len() && l < lanes);
        let sp = src.as_ptr();
        for (i, o) in d.iter_mut().enumerate() {
            // SAFETY: i * lanes + l < blk * lanes <= src.len(), asserted above.
            *o = unsafe { *sp.add(i * lanes + l) };
        }
    }
}

/// Windows up to this length take the blocked direct-sum kernel ([`row_fast`]); longer ones the
/// lane-interleaved running-sum kernel.
const FAST_MAX_W: usize = 64;
/// Output columns per block of the direct-sum kernel (one anchor per block).
const FAST_BLK: usize = 128;

/// Span of a block of the direct-sum kernel: [`FAST_BLK`] outputs plus a window, padded so that
/// the doubling passes read in bounds.
const FAST_CAP: usize = 2 * (FAST_BLK + FAST_MAX_W);

/// Scratch of the direct-sum kernel: per block, the anchored inputs `y`, their squares `q`, the
/// presence flags `f`, and the doubling buffers.
struct FastScratch {
    y: [f64; FAST_CAP],
    q: [f64; FAST_CAP],
    f: [f64; FAST_CAP],
    t: [[f64; FAST_CAP]; 3],
    u: [[f64; FAST_CAP]; 3],
    acc: [[f64; FAST_BLK]; 3],
    var: [f64; FAST_BLK],
}

impl Default for FastScratch {
    fn default() -> Self {
        FastScratch {
            y: [0.0; FAST_CAP],
            q: [0.0; FAST_CAP],
            f: [0.0; FAST_CAP],
            t: [[0.0; FAST_CAP]; 3],
            u: [[0.0; FAST_CAP]; 3],
            acc: [[0.0; FAST_BLK]; 3],
            var: [0.0; FAST_BLK],
        }
    }
}

/// `acc_j[i] = Σ_{k<w} a_j[i+k]` for `i < m` and the first `NQ` quantities (`a_j` holds
/// `m + w − 1` values, `w ≤ FAST_MAX_W`, `m ≤ FAST_BLK`) by doubling: partial sums of 1, 2, 4, …
/// samples, added where `w` has a bit set: O(log w) vector passes, no running sum (no latency
/// chain, no accumulated rounding).
#[inline(always)]
fn window_sums<const NQ: usize>(
    a: [&[f64; FAST_CAP]; NQ],
    w: usize,
    m: usize,
    t: &mut [[f64; FAST_CAP]; 3],
    u: &mut [[f64; FAST_CAP]; 3],
    acc: &mut [[f64; FAST_BLK]; 3],
) {
    // lengths rounded up to whole vectors (no scalar tails): the extra slots hold finite stale
    // values that reach no result (result i reads slots i .. i + w − 1 only)
    let len = (m + w - 1).next_multiple_of(8);
    let m = m.next_multiple_of(8);
    for j in 0..NQ {
        t[j][..len].copy_from_slice(&a[j][..len]);
    }
    let (mut p, mut off, mut valid) = (1usize, 0usize, len);
    let mut first = true;
    let (mut t, mut u) = (t, u);
    loop {
        if w & p != 0 {
            for j in 0..NQ {
                let (o, src) = (&mut acc[j][..m], &t[j][off..off + m]);
                if first {
                    o.copy_from_slice(src);
                } else {
                    for i in 0..m {
                        o[i] += src[i];
                    }
                }
            }
            first = false;
            off += p;
        }
        if 2 * p > w {
            break;
        }
        // t ← sums of 2p samples
        let nv = valid - p;
        for j in 0..NQ {
            let (lo, hi, o) = (&t[j][..nv], &t[j][p..p + nv], &mut u[j][..nv]);
            for i in 0..nv {
                o[i] = lo[i] + hi[i];
            }
        }
        std::mem::swap(&mut t, &mut u);
        valid = nv;
        p *= 2;
    }
}

fn row_fast<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut FastScratch,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { row_fast_avx512(row, win, mean, std, sc) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: as above.
            unsafe { row_fast_avx2(row, win, mean, std, sc) };
            return;
        }
    }
    row_fast_body(row, win, mean, std, sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn row_fast_avx512<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut FastScratch,
) {
    row_fast_body(row, win, mean, std, sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn row_fast_avx2<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut FastScratch,
) {
    row_fast_body(row, win, mean, std, sc)
}

/// One row, blocks of [`FAST_BLK`] output columns: anchored float64 inputs of the block's span
/// (read in place from the row), window sums by doubling, results written straight to the row.
#[inline(always)]
fn row_fast_body<T: Sample, O: Output>(
    row: &[T],
    win: &Window,
    mut mean: Option<&mut [O]>,
    mut std: Option<&mut [O]>,
    sc: &mut FastScratch,
) {
    let n = row.len();
    let w = win.len();
    let minc = win.min_count.max(win.ddof + 1) as f64;
    let minm = win.min_count as f64;
    let ddof = win.ddof as f64;
    let wf = w as f64;
    let (inv_full, inv_den_full) = (1.0 / wf, 1.0 / (wf * (wf - ddof)));
    let mut b0 = 0;
    while b0 < n {
        let bl = FAST_BLK.min(n - b0);
        let span = bl + w - 1;
        let first = b0 as isize - win.before as isize;
        // span slots [lo, hi) lie inside the row
        let lo = (-first).max(0) as usize;
        let hi = ((n as isize - first).max(0) as usize).min(span).max(lo);
        let inside = &row[(first + lo as isize) as usize..(first + hi as isize) as usize];
        let wrap = win.edge == Edge::Wrap;
        let at = |i: usize| -> f64 {
            if (lo..hi).contains(&i) {
                inside[i - lo].to_f64()
            } else if wrap {
                row[(first + i as isize).rem_euclid(n as isize) as usize].to_f64()
            } else {
                f64::NAN
            }
        };
        let anchor = inside
            .iter()
            .map(|v| v.to_f64())
            .find(|v| v.is_finite())
            .unwrap_or_else(|| (0..span).map(at).find(|v| v.is_finite()).unwrap_or(0.0));
        let (y, q, f) = (&mut sc.y, &mut sc.q, &mut sc.f);
        let mut dense = lo == 0 && hi == span;
        for i in (0..lo).chain(hi..span) {
            let a = at(i);
            let ok = a.is_finite();
            y[i] = if ok { a - anchor } else { 0.0 };
            f[i] = if ok { 1.0 } else { 0.0 };
        }
        let mut all_ok = true;
        for ((yo, fo), a) in y[lo..hi].iter_mut().zip(&mut f[lo..hi]).zip(inside) {
            let a = a.to_f64();
            let ok = a.is_finite();
            all_ok &= ok;
            *yo = if ok { a - anchor } else { 0.0 };
            *fo = if ok { 1.0 } else { 0.0 };
        }
        dense &= all_ok;
        for i in 0..span {
            q[i] = y[i] * y[i];
        }
        if dense {
            window_sums([&*y, &*q], w, bl, &mut sc.t, &mut sc.u, &mut sc.acc);
            sc.acc[2][..bl].fill(wf);
        } else {
            window_sums([&*y, &*q, &*f], w, bl, &mut sc.t, &mut sc.u, &mut sc.acc);
        }
        let (y, f) = (&sc.y, &sc.f);
        let [a0, a1, a2] = &sc.acc;
        let (s1, s2, cn) = (&a0[..bl], &a1[..bl], &a2[..bl]);
        let full = dense || cn.iter().all(|&c| c == wf);
        let mut flagged = false;
        if let Some(so) = std.as_deref_mut() {
            let so = &mut so[b0..b0 + bl];
            if full {
                let var = &mut sc.var[..bl];
                for i in 0..bl {
                    let nu = (wf * s2[i] - s1[i] * s1[i]).max(0.0);
                    var[i] = nu * inv_den_full;
                    flagged |= nu * 1e6 < s1[i] * s1[i];
                }
                O::std_block(var, so);
                flagged &= wf > 1.5 && wf >= minc;
                if wf < minc {
                    so.fill(O::NAN);
                }
            } else {
                let var = &mut sc.var[..bl];
                for i in 0..bl {
                    let c = cn[i];
                    let nu = (c * s2[i] - s1[i] * s1[i]).max(0.0);
                    let ok = c >= minc;
                    let val = nu / (c * (c - ddof));
                    var[i] = if ok { val } else { f64::NAN };
                    flagged |= ok & (c > 1.5) & (nu * 1e6 < s1[i] * s1[i]);
                }
                O::std_block(var, so);
            }
            if flagged {
                // Where the window's spread is tiny against its distance from the anchor, the
                // one-pass sums cancel: recompute those windows exactly (two passes).
                for i in 0..bl {
                    let slots = (i..i + w).filter(|&k| f[k] != 0.0);
                    let c = slots.clone().count() as f64;
                    if c < minc {
                        continue;
                    }
                    let sum = slots.clone().map(|k| y[k]).sum::<f64>();
                    let mu = sum / c;
                    let ss: f64 = slots.map(|k| (y[k] - mu) * (y[k] - mu)).sum();
                    if ss * c * 1e6 < sum * sum * c || ss == 0.0 {
                        so[i] = O::std_of(ss, c - ddof);
                    }
                }
            }
        }
        if let Some(mo) = mean.as_deref_mut() {
            let mo = &mut mo[b0..b0 + bl];
            if full && wf >= minm {
                for i in 0..bl {
                    mo[i] = O::from_f64(anchor + s1[i] * inv_full);
                }
            } else {
                for i in 0..bl {
                    let c = cn[i];
                    let val = O::from_f64(anchor + s1[i] / c);
                    mo[i] = if c >= minm { val } else { O::NAN };
                }
            }
        }
        b0 += bl;
    }
}

/// Signed step of each sample from the previous finite sample of its row (`x[c] − x[p]`), NaN
/// where `x[c]` is missing or no finite sample precedes it (with [`Edge::Wrap`] the search
/// continues across the seam). Range and intensity jumps of the glass filter are such steps.
pub fn step_from_previous<T: Sample>(data: &[T], rows: usize, cols: usize, edge: Edge) -> Result<Vec<f64>> {
    if data.len() != rows * cols {
        return Err(Error::input("data", format!("{rows}×{cols} values"), data.len()));
    }
    let mut out = vec![f64::NAN; data.len()];
    for (row, o) in data.chunks(cols.max(1)).zip(out.chunks_mut(cols.max(1))) {
        let mut prev = match edge {
            Edge::Wrap => row.iter().rev().map(|v| v.to_f64()).find(|v| v.is_finite()),
            Edge::Truncate => None,
        };
        for (c, v) in row.iter().enumerate() {
            let v = v.to_f64();
            if v.is_finite() {
                if let Some(p) = prev {
                    o[c] = v - p;
                }
                prev = Some(v);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(row: &[f64], win: &Window) -> (Vec<f64>, Vec<f64>) {
        let n = row.len() as isize;
        let mut m = vec![f64::NAN; row.len()];
        let mut s = vec![f64::NAN; row.len()];
        for c in 0..n {
            let mut vals = vec![];
            for k in -(win.before as isize)..=(win.after as isize) {
                let p = c + k;
                let p = match win.edge {
                    Edge::Truncate if p < 0 || p >= n => continue,
                    Edge::Truncate => p,
                    Edge::Wrap => p.rem_euclid(n),
                };
                let v = row[p as usize];
                if v.is_finite() {
                    vals.push(v);
                }
            }
            let k = vals.len();
            if k >= win.min_count {
                let mu = vals.iter().sum::<f64>() / k as f64;
                m[c as usize] = mu;
                if k > win.ddof {
                    let ss: f64 = vals.iter().map(|v| (v - mu) * (v - mu)).sum();
                    s[c as usize] = (ss / (k - win.ddof) as f64).sqrt();
                }
            }
        }
        (m, s)
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn matches_two_pass_reference() {
        let mut seed = 7;
        for &(cols, before, after, edge, offset) in &[
            (1800, 5, 5, Edge::Truncate, 0.0),
            (1800, 5, 5, Edge::Wrap, 1000.0),
            (37, 3, 9, Edge::Wrap, 0.0),
            (5, 10, 10, Edge::Truncate, 0.0),
            (3000, 0, 0, Edge::Truncate, 50.0),
            (600, 20, 2, Edge::Truncate, 1000.0),
        ] {
            let rows = 3;
            let data: Vec<f64> = (0..rows * cols)
                .map(|_| {
                    let u = lcg(&mut seed);
                    if u < 0.1 {
                        f64::NAN
                    } else {
                        offset + 10.0 * lcg(&mut seed)
                    }
                })
                .collect();
            let win = Window { before, after, min_count: 2, ddof: 0, edge };
            let mut m = vec![0.0f64; data.len()];
            let mut s = vec![0.0f64; data.len()];
            rolling(&data, rows, cols, &win, Some(&mut m), Some(&mut s)).unwrap();
            for r in 0..rows {
                let (rm, rs) = reference(&data[r * cols..(r + 1) * cols], &win);
                for c in 0..cols {
                    let (a, b) = (s[r * cols + c], rs[c]);
                    assert!(a.is_nan() == b.is_nan(), "nan mismatch at {r},{c}: {a} {b}");
                    if b.is_finite() {
                        assert!((a - b).abs() <= 1e-9 * b.abs() + 1e-9, "std {cols} {r},{c}: {a} vs {b}");
                        let (a, b) = (m[r * cols + c], rm[c]);
                        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "mean {a} vs {b}");
                    }
                }
            }
        }
    }

    #[test]
    fn constant_rows_give_exact_zero_and_all_nan_rows_nan() {
        let data = vec![1234.5f32; 100];
        let s = rolling_std(&data, 1, 100, &Window::default()).unwrap();
        assert!(s.iter().all(|&v| v == 0.0));
        let data = vec![f32::NAN; 50];
        let s = rolling_std(&data, 2, 25, &Window::default()).unwrap();
        assert!(s.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn bad_windows_are_input_errors() {
        let data = vec![1.0f32; 10];
        let win = Window { edge: Edge::Wrap, ..Window::default() };
        assert!(matches!(rolling_std(&data, 1, 10, &win), Err(Error::Input(_))));
        let win = Window { min_count: 0, ..Window::default() };
        assert!(matches!(rolling_std(&data, 1, 10, &win), Err(Error::Input(_))));
        assert!(matches!(rolling_std(&data, 3, 10, &Window::default()), Err(Error::Input(_))));
        assert!(Edge::parse("mirror").is_err());
    }

    #[test]
    fn steps_skip_missing_samples() {
        let d = [1.0, f64::NAN, 4.0, 2.0];
        let s = step_from_previous(&d, 1, 4, Edge::Truncate).unwrap();
        assert!(s[0].is_nan() && s[1].is_nan() && s[2] == 3.0 && s[3] == -2.0);
        let s = step_from_previous(&d, 1, 4, Edge::Wrap).unwrap();
        assert_eq!(s[0], -1.0);
    }
}
