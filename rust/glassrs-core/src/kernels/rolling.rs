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
//! - **Kernel.** Rows are cut into segments and 16 segments run at once, one per vector lane
//!   (the inputs transposed 16 × 16 into lane layout and the results back), with float64 running
//!   sums of the deviations `d` from an anchor (a finite sample of the window) and of `d²`,
//!   restarted from a direct sum with a fresh anchor every 32 outputs, so rounding does not
//!   accumulate along a row. It is portable Rust: [`built_for_the_cpu!`] builds it for the CPU's
//!   widest vectors ([`crate::kernels::isa`]; `GLASSRS_ISA=portable` forces the baseline build),
//!   the same operations in every build, so the same values on every CPU.
//! - **Accuracy.** Windows whose one-pass variance `Σd² − (Σd)²/n` could have cancelled (spread
//!   below about 2⁻⁹ of the distance from the anchor) are recomputed exactly with two passes. The
//!   result matches a two-pass float64 reference to about 1e-12 relative on ordinary data (at
//!   worst about 1e-9), also on data offset by +1000 (where float32 running sums lose the third
//!   digit). float32 output is the float32 root of the float64 variance rounded to float32. The
//!   means carry the running sums' rounding: an absolute error of a few ulps of the largest
//!   deviation from the anchor since the last restart (a value of 9e18 among values near 0 leaves
//!   an error of about 1 on the next windows' means, within 32 outputs).
//! - **Cost.** O(n) per row for windows up to 32 samples, O(n · (1 + w / 32)) beyond. Inputs under
//!   16,384 values run on the calling thread; larger ones (a VLP-16 frame's 28,800 values among
//!   them) split groups of segments into one run per thread of the rayon pool, the calling thread
//!   taking the first.

mod lanes;

use lanes::{group, GroupArgs};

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
pub trait Sample: Copy + Send + Sync + 'static {
    /// Filler of unused lane positions.
    const ZERO: Self;
    /// A missing sample.
    const NAN: Self;
    fn to_f64(self) -> f64;
    /// Whether the sample is missing (non-finite), from its bits (vectorises).
    fn missing(self) -> bool;
    /// The kernel on one group of segments, in the build for the CPU of this input type and `O`.
    #[doc(hidden)]
    fn lane_group<O: Output>(a: GroupArgs<'_, Self, O>);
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
    fn lane_group<O: Output>(a: GroupArgs<'_, Self, O>) {
        O::lane_group_f32(a)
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
    fn lane_group<O: Output>(a: GroupArgs<'_, Self, O>) {
        O::lane_group_f64(a)
    }
}

/// An output type: float64, or float32 (rounded once from the float64 statistics).
pub trait Output: Copy + Send + Sync + Default + 'static {
    const NAN: Self;
    fn from_f64(v: f64) -> Self;
    /// `sqrt(num / den)`.
    fn std_of(num: f64, den: f64) -> Self;
    /// `sqrt(var)` (NaN stays NaN).
    fn root(var: f64) -> Self;
    /// `sqrt(var)` of 16 lanes (NaN stays NaN).
    fn std16(var: &[f64; 16], out: &mut [Self; 16]);
    /// [`Sample::lane_group`] from float32 input.
    #[doc(hidden)]
    fn lane_group_f32(a: GroupArgs<'_, f32, Self>);
    /// [`Sample::lane_group`] from float64 input.
    #[doc(hidden)]
    fn lane_group_f64(a: GroupArgs<'_, f64, Self>);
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
    fn lane_group_f32(a: GroupArgs<'_, f32, Self>) {
        group_f32_f64(a)
    }
    fn lane_group_f64(a: GroupArgs<'_, f64, Self>) {
        group_f64_f64(a)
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
    fn lane_group_f32(a: GroupArgs<'_, f32, Self>) {
        group_f32_f32(a)
    }
    fn lane_group_f64(a: GroupArgs<'_, f64, Self>) {
        group_f64_f32(a)
    }
}

// The kernel on one group, built for the CPU, once per pair of input and output types.
built_for_the_cpu! {
    /// [`lanes::group`] from float32 to float32.
    fn group_f32_f32(a: GroupArgs<'_, f32, f32>) -> () => group
}
built_for_the_cpu! {
    /// [`lanes::group`] from float32 to float64.
    fn group_f32_f64(a: GroupArgs<'_, f32, f64>) -> () => group
}
built_for_the_cpu! {
    /// [`lanes::group`] from float64 to float32.
    fn group_f64_f32(a: GroupArgs<'_, f64, f32>) -> () => group
}
built_for_the_cpu! {
    /// [`lanes::group`] from float64 to float64.
    fn group_f64_f64(a: GroupArgs<'_, f64, f64>) -> () => group
}

/// Rolling mean and/or standard deviation of every row of `data` (`rows × cols`, row-major).
/// Writes into `mean` and `std` (each `rows × cols`, when given). See the module docs for missing
/// values, edges and accuracy.
pub fn rolling<T: Sample, O: Output>(
    data: &[T],
    rows: usize,
    cols: usize,
    win: &Window,
    mut mean: Option<&mut [O]>,
    mut std: Option<&mut [O]>,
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
    in_runs(tasks, n, |run_tasks| {
        let mut sc = lanes::Scratch::default();
        for (segs, base, mean, std) in run_tasks {
            T::lane_group(GroupArgs { data, cols, p: &p, segs, base, mean, std, sc: &mut sc });
        }
    });
    Ok(())
}

/// Inputs of at least this many values (a VLP-16 frame's 28,800 among them) are split over the
/// thread pool.
const PAR_MIN: usize = 1 << 14;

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

/// The first `k` values of an optional output; the rest stays in `o`.
fn take<'a, O>(o: &mut Option<&'a mut [O]>, k: usize) -> Option<&'a mut [O]> {
    o.take().map(|s| {
        let (head, rest) = s.split_at_mut(k);
        *o = Some(rest);
        head
    })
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
    use crate::kernels::{isa, Isa};

    /// The tests of this module again in a process of their own for every instruction set this
    /// CPU runs below its widest (`GLASSRS_ISA` caps the build [`built_for_the_cpu!`] picks, read
    /// once per process): the portable build, and AVX2 on an AVX-512 CPU, pass the same tests.
    #[test]
    fn every_build_this_cpu_runs_passes_the_same_tests() {
        if std::env::var_os("GLASSRS_ISA").is_some() {
            return; // a child run (or one capped by the user): the other tests check this build
        }
        let exe = std::env::current_exe().unwrap();
        for set in [Isa::Portable, Isa::Avx2, Isa::Avx512] {
            if !set.supported() || set == isa() {
                continue;
            }
            let out = std::process::Command::new(&exe)
                .args(["kernels::rolling::tests::", "--test-threads", "1"])
                .env("GLASSRS_ISA", set.name())
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success(), "GLASSRS_ISA={}:\n{text}", set.name());
            assert!(text.contains("passed"), "GLASSRS_ISA={}: no test ran\n{text}", set.name());
        }
    }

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
    /// float32 rounding (float32 out).
    fn run_kernel(data: &[f64], rows: usize, cols: usize, win: &Window) -> (Vec<f64>, Vec<f64>, Vec<f32>) {
        let (mut m, mut s) = (vec![0.0f64; data.len()], vec![0.0f64; data.len()]);
        rolling(data, rows, cols, win, Some(&mut m), Some(&mut s)).unwrap();
        let d32: Vec<f32> = data.iter().map(|&v| v as f32).collect();
        let mut s32 = vec![0.0f32; data.len()];
        rolling(&d32, rows, cols, win, None, Some(&mut s32)).unwrap();
        (m, s, s32)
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
            let (m, s, _) = run_kernel(&data, rows, cols, &win);
            let what = format!("{:?} {cols}", isa());
            assert_matches_reference(&data, rows, cols, &win, &m, &s, 1e-12 * (offset + 10.0), &what);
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
            let (m, s, _) = pool.install(|| run_kernel(&data, rows, cols, &win));
            let what = format!("{:?} 4 threads", isa());
            assert_matches_reference(&data, rows, cols, &win, &m, &s, 1e-12 * 1010.0, &what);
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
        for win in [Window::default(), Window { before: 40, after: 3, ..Window::default() }] {
            let (_, s, _) = run_kernel(&data, 2, cols, &win);
            for r in 0..2 {
                let (_, rs) = reference(&data[r * cols..(r + 1) * cols], &win);
                for c in 0..cols {
                    let (a, b) = (s[r * cols + c], rs[c]);
                    assert!((a - b).abs() <= 1e-9 * b, "{:?} {r},{c}: {a} vs {b}", isa());
                }
            }
        }
    }

    /// Every window length from 1 to 40 samples (across the restart block of 32), both edges,
    /// dense rows, rows with missing samples, offset data and ill-conditioned stretches: the
    /// kernel matches the two-pass reference.
    #[test]
    fn every_window_length_matches_reference() {
        let mut seed = 11;
        let cols = 301;
        for w in 1..=40 {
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
                let (pm, ps, _) = run_kernel(&data, rows, cols, &win);
                let what = format!("w {w} {edge:?}");
                assert_matches_reference(&data, rows, cols, &win, &pm, &ps, 1e-12 * (offset + 510.0), &what);
            }
        }
    }

    /// Missing samples as real frames have them (20 % scattered, runs longer than the window,
    /// all-NaN rows, NaN at a row's ends, both edges, f32 and f64): the kernel matches the
    /// two-pass reference.
    #[test]
    fn missing_sample_patterns_match_reference() {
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
            let d32: Vec<f32> = data.iter().map(|&v| v as f32).collect();
            let r32: Vec<f64> = d32.iter().map(|&v| v as f64).collect();
            let (m, s, s32) = run_kernel(&data, rows, cols, &win);
            let what = format!("{:?}", isa());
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
