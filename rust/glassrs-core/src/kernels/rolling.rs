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
//! - **Kernels.** Two kernels, picked per call; both give results within the accuracy below.
//!   - *Row kernel* (windows of 2 ..= 15 samples on CPUs with AVX-512F/VL, with or without
//!     missing samples): rows are cut into chunks of 128 outputs, each with its own anchor (a
//!     finite sample near the chunk's centre). The float64 window sums of the deviations `d`
//!     from the anchor and of `d²` come from a sum tree along the row (level `k` holds sums of
//!     `2^k` neighbours; a window adds one level per binary digit of its length: 11 = 8 + 2 + 1),
//!     kept in AVX-512 registers, 8 outputs per step, with no sum carried from one window to the
//!     next. Chunks without a missing sample take the dense register kernel (every window holds
//!     `w` samples). Chunks with one, and the outputs whose truncated windows reach past a row's
//!     ends, take the masked register kernel: a missing sample enters as `d = 0` and a third tree
//!     sums the 0/1 counts, so each window has its finite count `c`, `Σd` and `Σd²` over its
//!     finite samples; variance `(cΣd² − (Σd)²) · 1/(c(c − ddof))` and mean `a + Σd · 1/c`, the
//!     factors from tables per count that are NaN below min_count (or not above ddof). The
//!     portable loops of the same trees give the same values as both register kernels (tests
//!     check that bit for bit); the library's calls take them nowhere (without AVX-512, or for
//!     other windows, calls take the lane kernel), the tests pin them.
//!   - *Lane kernel* (every other call): rows are cut into segments and 16 segments run at once,
//!     one per SIMD lane (16 × 16 transposes; AVX-512 or AVX2 chosen at run time, a portable path
//!     elsewhere), with float64 running sums of deviations from an anchor restarted from a direct
//!     sum with a fresh anchor every 32 outputs, so rounding does not accumulate along a row.
//! - **Accuracy.** In both kernels, windows whose one-pass variance `Σd² − (Σd)²/n` could have
//!   cancelled (spread below about 2⁻⁹ of the distance from the anchor) are recomputed exactly
//!   with two passes. The result matches a two-pass float64 reference to about 1e-12 relative on
//!   ordinary data (the row kernel about 1e-15), also on data offset by +1000 (where float32
//!   running sums lose the third digit). float32 output is the float32 root of the float64
//!   variance rounded to float32.
//! - **Cost.** Row kernel: O(n · log w) per row, branch-free; a masked chunk (three trees) costs
//!   about 1.4 times a dense one. Lane kernel: O(n) per row for
//!   windows up to 32 samples, O(n · (1 + w / 32)) beyond. Inputs under 16,384 values run on
//!   the calling thread; larger ones (a VLP-16 frame's 28,800 values among them) split pieces
//!   of rows (row kernel) or groups of segments (lane kernel) into one run per thread of the
//!   rayon pool, the calling thread taking the first.

#[cfg(target_arch = "x86_64")]
mod avx512;
mod lanes;
mod rows;
mod simd;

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
pub trait Sample: simd::Transpose + Send + Sync {
    /// Filler of unused lane positions.
    const ZERO: Self;
    /// A missing sample.
    const NAN: Self;
    fn to_f64(self) -> f64;
    /// Whether the sample is missing (non-finite), from its bits (vectorises).
    fn missing(self) -> bool;
}
impl Sample for f32 {
    const ZERO: Self = 0.0;
    const NAN: Self = f32::NAN;
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn missing(self) -> bool {
        self.to_bits() & 0x7f80_0000 == 0x7f80_0000
    }
}
impl Sample for f64 {
    const ZERO: Self = 0.0;
    const NAN: Self = f64::NAN;
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn missing(self) -> bool {
        self.to_bits() & 0x7ff0_0000_0000_0000 == 0x7ff0_0000_0000_0000
    }
}

#[cfg(target_arch = "x86_64")]
use avx512::Store as ArchStore;
/// Stores of the AVX-512 kernel (none elsewhere).
#[cfg(not(target_arch = "x86_64"))]
pub trait ArchStore {}
#[cfg(not(target_arch = "x86_64"))]
impl ArchStore for f32 {}
#[cfg(not(target_arch = "x86_64"))]
impl ArchStore for f64 {}

/// An output type: float64, or float32 (rounded once from the float64 statistics).
pub trait Output: simd::Transpose + ArchStore + Send + Sync + Default {
    const NAN: Self;
    fn from_f64(v: f64) -> Self;
    /// `sqrt(num / den)`.
    fn std_of(num: f64, den: f64) -> Self;
    /// `sqrt(var)` (NaN stays NaN).
    fn root(var: f64) -> Self;
    /// `sqrt(var)` of 16 lanes (NaN stays NaN).
    fn std16(var: &[f64; 16], out: &mut [Self; 16]);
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
    fn root(var: f64) -> Self {
        var.sqrt()
    }
    /// A float32 reciprocal root refined by one float64 Newton step (relative error ≈ 1e-14,
    /// far below the float64 sums' own) where all 16 values lie in [1e-30, 1e30]; the exact root
    /// otherwise.
    #[inline(always)]
    fn std16(var: &[f64; 16], out: &mut [f64; 16]) {
        if var.iter().fold(true, |ok, &v| ok & (1e-30..=1e30).contains(&v)) {
            for (o, &v) in out.iter_mut().zip(var) {
                let y = (1.0 / (v as f32).sqrt()) as f64;
                *o = v * (y * (1.5 - 0.5 * v * y * y));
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
        ((num / den) as f32).sqrt()
    }
    #[inline(always)]
    fn root(var: f64) -> Self {
        (var as f32).sqrt()
    }
    /// The float32 root of the variance rounded to float32 (correctly rounded root).
    #[inline(always)]
    fn std16(var: &[f64; 16], out: &mut [f32; 16]) {
        for (o, &v) in out.iter_mut().zip(var) {
            *o = (v as f32).sqrt();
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
    rolling_with(data, rows, cols, win, mean, std, Isa::detect(), Kernel::Auto)
}

/// Which kernel a call runs (the library always picks; tests pin one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(test), allow(dead_code))]
enum Kernel {
    /// The row kernel where its AVX-512 register kernels apply (windows of 2 ..= 15 samples);
    /// the lane kernel otherwise.
    Auto,
    /// The row kernel for windows up to [`rows::MAX_W`] samples (the lane kernel beyond).
    Rows,
    /// The lane kernel for every window.
    Lanes,
}

/// Outputs per task of the row kernel.
const PIECE: usize = 1 << 13;

/// Inputs of at least this many values (a VLP-16 frame's 28,800 among them) are split over the
/// thread pool.
const PAR_MIN: usize = 1 << 14;

/// Every row with the row kernel: pieces of rows (in flat order, so each covers a contiguous range
/// of the outputs), over the thread pool from [`PAR_MIN`] values on ([`in_runs`]).
fn rows_all<T: Sample, O: Output>(
    data: &[T],
    rows: usize,
    cols: usize,
    p: &lanes::Params,
    mut mean: Option<&mut [O]>,
    mut std: Option<&mut [O]>,
    isa: Isa,
) {
    let mut tasks = vec![];
    for r in 0..rows {
        for c0 in (0..cols).step_by(PIECE) {
            let c1 = (c0 + PIECE).min(cols);
            tasks.push((r, c0, c1, take(&mut mean, c1 - c0), take(&mut std, c1 - c0)));
        }
    }
    let run = |sc: &mut rows::Scratch<'_, T>, (r, c0, c1, m, s): RowTask<'_, O>| {
        row_piece(Piece { row: &data[r * cols..(r + 1) * cols], p, c0, c1, mean: m, std: s }, sc, isa)
    };
    in_runs(tasks, rows * cols, |run_tasks| {
        rows::with_scratch(|sc| run_tasks.into_iter().for_each(|t| run(sc, t)))
    });
}

/// Run `tasks` with `work`: on the calling thread for inputs under [`PAR_MIN`] values (handing a
/// few thousand samples to the pool costs more than it saves), else as one run of consecutive
/// tasks per thread of the pool, the first on the calling thread (it works while the pool's
/// threads wake up).
fn in_runs<J: Send>(tasks: Vec<J>, values: usize, work: impl Fn(Vec<J>) + Sync) {
    let threads = rayon::current_num_threads();
    if tasks.len() == 1 || values < PAR_MIN || threads == 1 {
        work(tasks);
        return;
    }
    let per = tasks.len().div_ceil(threads);
    let mut tasks = tasks.into_iter();
    let first: Vec<J> = tasks.by_ref().take(per).collect();
    let work = &work;
    rayon::in_place_scope(|s| {
        loop {
            let run: Vec<J> = tasks.by_ref().take(per).collect();
            if run.is_empty() {
                break;
            }
            s.spawn(move |_| work(run));
        }
        work(first);
    });
}

/// A row, its columns `c0 .. c1`, its parts of the outputs.
type RowTask<'a, O> = (usize, usize, usize, Option<&'a mut [O]>, Option<&'a mut [O]>);

/// A piece of a row: the row, the call's window, its columns `c0 .. c1`, its parts of the outputs.
struct Piece<'a, T, O> {
    row: &'a [T],
    p: &'a lanes::Params,
    c0: usize,
    c1: usize,
    mean: Option<&'a mut [O]>,
    std: Option<&'a mut [O]>,
}

impl<T: Sample, O: Output> Piece<'_, T, O> {
    /// The row kernel on this piece (`AVX512`: its register kernels).
    #[inline(always)]
    fn run<const AVX512: bool>(self, sc: &mut rows::Scratch<'_, T>) {
        rows::piece::<T, O, AVX512>(self.row, self.p, self.c0, self.c1, self.mean, self.std, sc)
    }
}

/// A piece of a row with the widest instruction set of the CPU (picked at run time).
fn row_piece<T: Sample, O: Output>(t: Piece<'_, T, O>, sc: &mut rows::Scratch<'_, T>, isa: Isa) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::detect` found the features the function is compiled for.
        Isa::Avx512 => unsafe { row_piece_avx512(t, sc) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx2 => unsafe { row_piece_avx2(t, sc) },
        _ => t.run::<false>(sc),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn row_piece_avx512<T: Sample, O: Output>(t: Piece<'_, T, O>, sc: &mut rows::Scratch<'_, T>) {
    t.run::<true>(sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn row_piece_avx2<T: Sample, O: Output>(t: Piece<'_, T, O>, sc: &mut rows::Scratch<'_, T>) {
    t.run::<false>(sc)
}

#[allow(clippy::too_many_arguments)]
fn rolling_with<T: Sample, O: Output>(
    data: &[T],
    rows: usize,
    cols: usize,
    win: &Window,
    mut mean: Option<&mut [O]>,
    mut std: Option<&mut [O]>,
    isa: Isa,
    kernel: Kernel,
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
    let p = lanes::Params::new(win, cols);
    let use_rows = match kernel {
        Kernel::Auto => isa == Isa::Avx512 && (2..=15).contains(&p.w),
        Kernel::Rows => p.w <= rows::MAX_W,
        Kernel::Lanes => false,
    };
    if use_rows {
        rows_all(data, rows, cols, &p, mean, std, isa);
        return Ok(());
    }
    let segs = lanes::segments(rows, cols, p.w);
    // groups of 16 consecutive segments; each covers a contiguous range of the flat outputs
    let mut tasks = vec![];
    for g in segs.chunks(lanes::LANES) {
        let (first, last) = (g[0], g[g.len() - 1]);
        let (lo, hi) = (first.row * cols + first.c0, last.row * cols + last.c0 + last.len);
        let m = take(&mut mean, hi - lo);
        let s = take(&mut std, hi - lo);
        tasks.push((g, lo, m, s));
    }
    let run = |sc: &mut lanes::Scratch<T, O>, (g, lo, m, s): Task<'_, O>| {
        group(data, cols, &p, g, lo, m, s, sc, isa)
    };
    in_runs(tasks, n, |run_tasks| {
        let mut sc = lanes::Scratch::default();
        for t in run_tasks {
            run(&mut sc, t);
        }
    });
    Ok(())
}

/// A group of segments, the flat index of its first output, its parts of the outputs.
type Task<'a, O> = (&'a [lanes::Seg], usize, Option<&'a mut [O]>, Option<&'a mut [O]>);

/// The first `k` values of an optional output; the rest stays in `o`.
fn take<'a, O>(o: &mut Option<&'a mut [O]>, k: usize) -> Option<&'a mut [O]> {
    o.take().map(|s| {
        let (head, rest) = s.split_at_mut(k);
        *o = Some(rest);
        head
    })
}

/// One group of segments, with the widest instruction set of the CPU (picked at run time).
#[allow(clippy::too_many_arguments)]
fn group<T: Sample, O: Output>(
    data: &[T],
    cols: usize,
    p: &lanes::Params,
    segs: &[lanes::Seg],
    base: usize,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut lanes::Scratch<T, O>,
    isa: Isa,
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::detect` found the features the function is compiled for.
        Isa::Avx512 => unsafe { group_avx512(data, cols, p, segs, base, mean, std, sc) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx2 => unsafe { group_avx2(data, cols, p, segs, base, mean, std, sc) },
        _ => lanes::group::<T, O, false>(data, cols, p, segs, base, mean, std, sc),
    }
}

/// The instruction set a call runs with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    Avx512,
    Avx2,
    Portable,
}

impl Isa {
    /// The widest the CPU supports.
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
#[allow(clippy::too_many_arguments)]
fn group_avx512<T: Sample, O: Output>(
    data: &[T],
    cols: usize,
    p: &lanes::Params,
    segs: &[lanes::Seg],
    base: usize,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut lanes::Scratch<T, O>,
) {
    lanes::group::<T, O, true>(data, cols, p, segs, base, mean, std, sc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
fn group_avx2<T: Sample, O: Output>(
    data: &[T],
    cols: usize,
    p: &lanes::Params,
    segs: &[lanes::Seg],
    base: usize,
    mean: Option<&mut [O]>,
    std: Option<&mut [O]>,
    sc: &mut lanes::Scratch<T, O>,
) {
    lanes::group::<T, O, true>(data, cols, p, segs, base, mean, std, sc)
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

    /// Mean and standard deviation (float64 out) of `data`, and the standard deviation of its
    /// float32 rounding (float32 out), with one instruction set and kernel.
    fn run_kernel(
        data: &[f64],
        rows: usize,
        cols: usize,
        win: &Window,
        isa: Isa,
        kernel: Kernel,
    ) -> (Vec<f64>, Vec<f64>, Vec<f32>) {
        let (mut m, mut s) = (vec![0.0f64; data.len()], vec![0.0f64; data.len()]);
        rolling_with(data, rows, cols, win, Some(&mut m), Some(&mut s), isa, kernel).unwrap();
        let d32: Vec<f32> = data.iter().map(|&v| v as f32).collect();
        let mut s32 = vec![0.0f32; data.len()];
        rolling_with(&d32, rows, cols, win, None, Some(&mut s32), isa, kernel).unwrap();
        (m, s, s32)
    }

    /// The row kernel's SIMD path gives its portable path's values bit for bit.
    fn assert_row_kernel_simd_is_portable(data: &[f64], rows: usize, cols: usize, win: &Window) {
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        let (pm, ps, ps32) = run_kernel(data, rows, cols, win, Isa::Portable, Kernel::Rows);
        let (vm, vs, vs32) = run_kernel(data, rows, cols, win, Isa::detect(), Kernel::Rows);
        for i in 0..data.len() {
            assert!(same(pm[i], vm[i]) && same(ps[i], vs[i]), "{win:?} at {i}: {} {}", ps[i], vs[i]);
            assert!(same(ps32[i] as f64, vs32[i] as f64), "{win:?} f32 at {i}");
        }
    }

    /// Mean `m` and standard deviation `s` of `data` against the two-pass reference: NaN in the
    /// same places, the deviation within 1e-9 relative plus `abs_tol`, the mean within 1e-12
    /// relative.
    #[allow(clippy::too_many_arguments)]
    fn assert_matches_reference(
        data: &[f64],
        rows: usize,
        cols: usize,
        win: &Window,
        m: &[f64],
        s: &[f64],
        abs_tol: f64,
        what: &str,
    ) {
        for r in 0..rows {
            let (rm, rs) = reference(&data[r * cols..(r + 1) * cols], win);
            for c in 0..cols {
                let (a, b) = (s[r * cols + c], rs[c]);
                assert!(a.is_nan() == b.is_nan(), "{what} {win:?} nan at {r},{c}: {a} {b}");
                if b.is_finite() {
                    let tol = 1e-9 * b + abs_tol;
                    assert!((a - b).abs() <= tol, "{what} {win:?} std at {r},{c}: {a} vs {b}");
                    let (a, b) = (m[r * cols + c], rm[c]);
                    assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{what} mean {a} vs {b}");
                }
            }
        }
    }

    /// Every kernel with the CPU's widest instruction set and the portable path.
    fn cases() -> [(Isa, Kernel); 4] {
        let isa = Isa::detect();
        [
            (Isa::Portable, Kernel::Rows),
            (Isa::Portable, Kernel::Lanes),
            (isa, Kernel::Auto),
            (isa, Kernel::Rows),
        ]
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
            for (isa, kernel) in cases() {
                let mut m = vec![0.0f64; data.len()];
                let mut s = vec![0.0f64; data.len()];
                rolling_with(&data, rows, cols, &win, Some(&mut m), Some(&mut s), isa, kernel).unwrap();
                let what = format!("{isa:?} {kernel:?} {cols}");
                assert_matches_reference(&data, rows, cols, &win, &m, &s, 1e-12 * (offset + 10.0), &what);
            }
        }
    }

    /// A frame large enough to split its rows over the thread pool (16 × 1800, 10 % missing) gives,
    /// in a pool of 4 threads, what the two-pass reference gives.
    #[test]
    fn split_over_threads_matches_two_pass_reference() {
        let (rows, cols) = (16, 1800);
        assert!(rows * cols >= PAR_MIN);
        let mut seed = 11;
        let data: Vec<f64> = (0..rows * cols)
            .map(|_| if lcg(&mut seed) < 0.1 { f64::NAN } else { 1000.0 + 10.0 * lcg(&mut seed) })
            .collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        for win in [Window::default(), Window { before: 10, after: 0, min_count: 11, ..Window::default() }] {
            for (isa, kernel) in cases() {
                let mut m = vec![0.0f64; data.len()];
                let mut s = vec![0.0f64; data.len()];
                pool.install(|| {
                    rolling_with(&data, rows, cols, &win, Some(&mut m), Some(&mut s), isa, kernel).unwrap()
                });
                let what = format!("{isa:?} {kernel:?} 4 threads");
                assert_matches_reference(&data, rows, cols, &win, &m, &s, 1e-12 * 1010.0, &what);
            }
        }
    }

    /// Tiny spreads far from the anchor (a step of 500 then noise of 1e-6; a ramp with a 1e-7
    /// wobble): the one-pass sums would cancel, the two-pass recomputation keeps 1e-9 relative.
    #[test]
    fn tiny_spreads_after_jumps_stay_exact() {
        let mut seed = 3;
        let cols = 700;
        let data: Vec<f64> = (0..2 * cols)
            .map(|i| {
                let c = i % cols;
                let base = if i < cols {
                    if (c / 50) % 2 == 0 {
                        1.0
                    } else {
                        500.0
                    }
                } else {
                    0.25 * c as f64
                };
                base + 1e-6 * lcg(&mut seed)
            })
            .collect();
        for (isa, kernel) in cases() {
            for win in [Window::default(), Window { before: 40, after: 3, ..Window::default() }] {
                let mut s = vec![0.0f64; data.len()];
                rolling_with(&data, 2, cols, &win, None, Some(&mut s), isa, kernel).unwrap();
                for r in 0..2 {
                    let (_, rs) = reference(&data[r * cols..(r + 1) * cols], &win);
                    for c in 0..cols {
                        let (a, b) = (s[r * cols + c], rs[c]);
                        assert!((a - b).abs() <= 1e-9 * b, "{isa:?} {r},{c}: {a} vs {b}");
                    }
                }
            }
        }
    }

    /// The row kernel on every window length it takes (and one beyond), both edges, dense rows,
    /// rows with missing samples, offset data and ill-conditioned stretches: the SIMD path gives
    /// the same values as the portable one, and both match the two-pass reference.
    #[test]
    fn row_kernel_paths_agree_and_match_reference() {
        let mut seed = 11;
        let cols = 301;
        for w in 1..=rows::MAX_W + 1 {
            for (edge, holes, offset) in [
                (Edge::Truncate, 0.0, 0.0),
                (Edge::Wrap, 0.0, 1000.0),
                (Edge::Truncate, 0.05, 20.0),
                (Edge::Wrap, 0.05, 0.0),
            ] {
                let rows = 2;
                let data: Vec<f64> = (0..rows * cols)
                    .map(|i| {
                        let c = i % cols;
                        if lcg(&mut seed) < holes {
                            f64::NAN
                        } else if (100..160).contains(&c) {
                            // a step of 500 with a spread of 1e-6: one-pass sums would cancel
                            offset + if c < 130 { 0.0 } else { 500.0 } + 1e-6 * lcg(&mut seed)
                        } else {
                            offset + 10.0 * lcg(&mut seed)
                        }
                    })
                    .collect();
                let before = w / 3;
                let win = Window { before, after: w - 1 - before, min_count: 1 + w / 4, ddof: w % 2, edge };
                assert_row_kernel_simd_is_portable(&data, rows, cols, &win);
                let (pm, ps, _) = run_kernel(&data, rows, cols, &win, Isa::Portable, Kernel::Rows);
                let what = format!("w {w} {edge:?}");
                assert_matches_reference(&data, rows, cols, &win, &pm, &ps, 1e-12 * (offset + 510.0), &what);
            }
        }
    }

    /// Missing samples as real frames have them (20 % scattered, runs longer than the window,
    /// all-NaN rows, NaN at a row's ends, both edges, f32 and f64): every kernel matches the
    /// two-pass reference, and the row kernel's SIMD path gives the portable one's values.
    #[test]
    fn missing_sample_patterns_match_reference_on_every_path() {
        let mut seed = 23;
        let (rows, cols) = (5, 517);
        for &(before, after, min_count, ddof, edge, offset) in &[
            (5, 5, 1, 0, Edge::Truncate, 0.0),
            (5, 5, 1, 0, Edge::Wrap, 1000.0),
            (10, 0, 3, 1, Edge::Truncate, 20.0),
            (2, 4, 2, 0, Edge::Wrap, 0.0),
            (7, 7, 1, 1, Edge::Truncate, 1000.0),
            (0, 1, 1, 0, Edge::Truncate, 0.0),
        ] {
            let mut data: Vec<f64> = (0..rows * cols)
                .map(|_| if lcg(&mut seed) < 0.2 { f64::NAN } else { offset + 10.0 * lcg(&mut seed) })
                .collect();
            // row 1: runs of 2 ..= 60 missing samples (longer than any window here)
            for c in 0..cols {
                if (c / 20) % 3 == 1 || (300..360).contains(&c) {
                    data[cols + c] = f64::NAN;
                }
            }
            // row 2: all missing; row 3: missing at both ends; row 4: a constant stretch
            data[2 * cols..3 * cols].fill(f64::NAN);
            data[3 * cols..3 * cols + 9].fill(f64::NAN);
            data[4 * cols - 13..4 * cols].fill(f64::NAN);
            data[4 * cols + 200..4 * cols + 300].fill(offset + 3.0);
            let win = Window { before, after, min_count, ddof, edge };
            assert_row_kernel_simd_is_portable(&data, rows, cols, &win);
            let d32: Vec<f32> = data.iter().map(|&v| v as f32).collect();
            let r32: Vec<f64> = d32.iter().map(|&v| v as f64).collect();
            for (isa, kernel) in cases() {
                let (m, s, s32) = run_kernel(&data, rows, cols, &win, isa, kernel);
                let what = format!("{isa:?} {kernel:?}");
                assert_matches_reference(&data, rows, cols, &win, &m, &s, 1e-12 * (offset + 10.0), &what);
                // float32 out: the float32 root of the float64 variance
                for r in 0..rows {
                    let (_, rs32) = reference(&r32[r * cols..(r + 1) * cols], &win);
                    for c in 0..cols {
                        let (a, b) = (s32[r * cols + c] as f64, rs32[c]);
                        if s[r * cols + c].is_finite() {
                            assert!((a - b).abs() <= 1e-6 * b + 1e-9 * (offset + 10.0), "f32 {a} vs {b}");
                        }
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
