//! The row kernel's dense chunks with AVX-512, for windows of 2 ..= 15 samples.
//!
//! The same sum tree as the portable loops of the row kernel, with the levels kept in registers:
//! one pass over a chunk's deviations, 8 outputs per step, the shifted operands of a level made by
//! `valignq` from the level's vectors at this step and the next. Every sum adds the same operands
//! in the same order as the portable loops, and the variance, mean and roots are formed with the
//! same operations, so both give the same values.

use std::arch::x86_64::*;

/// `[lo[s..8], hi[0..s]]`: the 8 values `s` positions after the start of `lo` (`s ≤ 8`).
#[inline]
#[target_feature(enable = "avx512f")]
fn sh(lo: __m512d, hi: __m512d, s: usize) -> __m512d {
    let (a, b) = (_mm512_castpd_si512(lo), _mm512_castpd_si512(hi));
    _mm512_castsi512_pd(match s {
        0 => a,
        1 => _mm512_alignr_epi64::<1>(b, a),
        2 => _mm512_alignr_epi64::<2>(b, a),
        3 => _mm512_alignr_epi64::<3>(b, a),
        4 => _mm512_alignr_epi64::<4>(b, a),
        5 => _mm512_alignr_epi64::<5>(b, a),
        6 => _mm512_alignr_epi64::<6>(b, a),
        7 => _mm512_alignr_epi64::<7>(b, a),
        _ => b,
    })
}

/// One sum tree (of the deviations or of their squares): level `k` at steps `j ..`.
#[derive(Clone, Copy)]
struct Tree {
    l0: [__m512d; 4],
    l1: [__m512d; 3],
    l2: [__m512d; 2],
    l3: __m512d,
}

impl Tree {
    /// The tree at step 0, from level 0 at steps 0, 1, 2 (`x[0..3]`; `x[3]` is not read): `step`
    /// brings in step 3.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn start(x: [__m512d; 4]) -> Tree {
        let l1 = |i: usize| _mm512_add_pd(x[i], sh(x[i], x[i + 1], 1));
        let l1 = [l1(0), l1(1), l1(1)];
        let l2 = [_mm512_add_pd(l1[0], sh(l1[0], l1[1], 2)); 2];
        Tree { l0: [x[0], x[0], x[1], x[2]], l1: [l1[0], l1[0], l1[1]], l2: [l2[0], l2[0]], l3: l2[0] }
    }

    /// Level `k` at step `j + m` (`m` within what the tree keeps for that level).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn get(&self, k: usize, m: usize) -> __m512d {
        match k {
            0 => self.l0[m.min(3)],
            1 => self.l1[m.min(2)],
            2 => self.l2[m.min(1)],
            _ => self.l3,
        }
    }

    /// The window sums of step `j`: the terms (level, offset) added in order.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn window(&self, t: &[(usize, usize)]) -> __m512d {
        let term = |(k, off): (usize, usize)| sh(self.get(k, off / 8), self.get(k, off / 8 + 1), off % 8);
        let mut s = term(t[0]);
        for &x in &t[1..] {
            s = _mm512_add_pd(s, term(x));
        }
        s
    }

    /// Move on one step, with level 0 at step `j + 4` (after the move: `j + 3`) being `next`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn step(&mut self, next: __m512d) {
        self.l0 = [self.l0[1], self.l0[2], self.l0[3], next];
        self.l1 = [self.l1[1], self.l1[2], _mm512_add_pd(self.l0[2], sh(self.l0[2], self.l0[3], 1))];
        self.l2 = [self.l2[1], _mm512_add_pd(self.l1[1], sh(self.l1[1], self.l1[2], 2))];
        self.l3 = _mm512_add_pd(self.l2[0], sh(self.l2[0], self.l2[1], 4));
    }
}

/// What the kernel needs of the call.
pub(super) struct Consts {
    pub inv_n: f64,
    pub inv_den: f64,
    pub kappa: f64,
}

/// Output types with AVX-512 stores of 8 results.
pub trait Store: Sized {
    /// `out[..]` lanes in `mask` = `sqrt(var)` (the same rounding as [`Output::root`]).
    ///
    /// # Safety
    /// AVX-512F/VL are available; `out` is valid for writes of the lanes in `mask`.
    unsafe fn store_root(out: *mut Self, mask: __mmask8, var: __m512d);
    /// `out[..]` lanes in `mask` = `v` (rounded as [`Output::from_f64`]).
    ///
    /// # Safety
    /// As for `store_root`.
    unsafe fn store(out: *mut Self, mask: __mmask8, v: __m512d);
}

impl Store for f32 {
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn store_root(out: *mut f32, mask: __mmask8, var: __m512d) {
        let r = _mm256_sqrt_ps(_mm512_cvtpd_ps(var));
        // SAFETY: the caller passes a pointer valid for the lanes in `mask`.
        unsafe { _mm256_mask_storeu_ps(out, mask, r) }
    }
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn store(out: *mut f32, mask: __mmask8, v: __m512d) {
        // SAFETY: as above.
        unsafe { _mm256_mask_storeu_ps(out, mask, _mm512_cvtpd_ps(v)) }
    }
}

impl Store for f64 {
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn store_root(out: *mut f64, mask: __mmask8, var: __m512d) {
        // SAFETY: as for f32.
        unsafe { _mm512_mask_storeu_pd(out, mask, _mm512_sqrt_pd(var)) }
    }
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn store(out: *mut f64, mask: __mmask8, v: __m512d) {
        // SAFETY: as for f32.
        unsafe { _mm512_mask_storeu_pd(out, mask, v) }
    }
}

/// The 8-output steps of a chunk of `n` outputs, after checking what [`dense`] and [`masked`]
/// rely on for their unchecked loads and stores: `n ≤ 128`, `d` holding `8 · (steps + 3)` values,
/// the outputs at least `n` long.
fn chunk_steps<O>(d: &[f64], n: usize, std: Option<&[O]>, mean: Option<&[O]>) -> usize {
    let steps = n.div_ceil(8);
    assert!(
        n <= 128
            && d.len() >= 8 * (steps + 3)
            && std.is_none_or(|s| s.len() >= n)
            && mean.is_none_or(|m| m.len() >= n)
    );
    steps
}

/// The `n ≤ 128` outputs of a dense chunk with windows of `W` samples: `d` holds the deviations
/// from the anchor `a` of the samples the windows read, and more up to `8 · (⌈n/8⌉ + 3)` values
/// (those only enter outputs past `n`). Returns the outputs to redo (bit `i`): a variance that
/// may have cancelled or a non-finite sum (a missing sample).
#[target_feature(enable = "avx512f,avx512vl")]
pub(super) fn dense<const W: usize, O: super::Output>(
    d: &[f64],
    n: usize,
    a: f64,
    c: &Consts,
    std: Option<&mut [O]>,
    mean: Option<&mut [O]>,
) -> super::rows::Redo {
    let steps = chunk_steps(d, n, std.as_deref(), mean.as_deref());
    let (t, nt) = super::rows::terms(W);
    let t = &t[..nt];
    let av = _mm512_set1_pd(a);
    // SAFETY: `d` holds 8 · (steps + 3) values (checked above); each load is a whole vector in it.
    let load = |j: usize| unsafe { _mm512_loadu_pd(d.as_ptr().add(8 * j)) };
    let sq = |v: __m512d| _mm512_mul_pd(v, v);
    // the trees at step 0 with level 0 up to step 2; `step` brings in step 3
    let x = [load(0), load(1), load(2), load(2)];
    let (mut s1t, mut s2t) = (Tree::start(x), Tree::start(x.map(sq)));
    let (inv_n, inv_den) = (_mm512_set1_pd(c.inv_n), _mm512_set1_pd(c.inv_den));
    let (kappa, zero) = (_mm512_set1_pd(c.kappa), _mm512_setzero_pd());
    let (std_p, mean_p) = (std.map(|s| s.as_mut_ptr()), mean.map(|m| m.as_mut_ptr()));
    let mut redo: super::rows::Redo = 0;
    // the results of step j (its window sums), stored: the step's long chain (variance, root)
    // overlaps the next step's sums
    let mut emit = |j: usize, s1: __m512d, s2: __m512d| {
        let valid: __mmask8 = if n - 8 * j >= 8 { 0xff } else { (1u8 << (n - 8 * j)) - 1 };
        let mut bad: __mmask8 = 0;
        if let Some(p) = std_p {
            let nu = _mm512_sub_pd(s2, _mm512_mul_pd(s1, _mm512_mul_pd(s1, inv_n)));
            bad = _mm512_cmp_pd_mask::<_CMP_NGE_UQ>(nu, _mm512_mul_pd(kappa, s2));
            let var = _mm512_mul_pd(_mm512_max_pd(nu, zero), inv_den);
            // SAFETY: the output holds n values and the mask covers outputs 8j .. min(8j + 8, n);
            // this function runs with AVX-512F/VL.
            unsafe { O::store_root(p.add(8 * j), valid, var) };
        }
        if let Some(p) = mean_p {
            let m = _mm512_add_pd(av, _mm512_mul_pd(s1, inv_n));
            bad |= _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(_mm512_sub_pd(s1, s1), zero);
            // SAFETY: as above.
            unsafe { O::store(p.add(8 * j), valid, m) };
        }
        redo |= super::rows::Redo::from(bad & valid) << (8 * j);
    };
    let mut sums = |j: usize| {
        let next = load(j + 3);
        s1t.step(next);
        s2t.step(sq(next));
        (s1t.window(t), s2t.window(t))
    };
    let mut prev = sums(0);
    for j in 1..steps {
        let cur = sums(j);
        emit(j - 1, prev.0, prev.1);
        prev = cur;
    }
    emit(steps - 1, prev.0, prev.1);
    redo
}

/// What the masked kernel needs of the call: the thresholds on the finite samples of a window.
pub(super) struct MaskedConsts {
    pub min_std: f64,
    /// [`super::rows::Recips`] of the counts 0 ..= 15.
    pub inv_var: [f64; 16],
    pub inv_mean: [f64; 16],
    pub kappa: f64,
}

/// `t[c]` for each lane's count `c` (an integer in 0 ..= 15), from the table's two halves.
#[inline]
#[target_feature(enable = "avx512f")]
fn lookup(lo: __m512d, hi: __m512d, c: __m512d) -> __m512d {
    // c + 2^52 holds the integer c in its low mantissa bits
    let idx = _mm512_castpd_si512(_mm512_add_pd(c, _mm512_set1_pd(4503599627370496.0)));
    _mm512_permutex2var_pd(lo, idx, hi)
}

/// The `n ≤ 128` outputs of a chunk with missing samples, windows of `W` samples: `d` holds the
/// deviations from the anchor `a` of the samples the windows read, NaN for a missing one (as
/// [`dense`] needs them, and more up to `8 · (⌈n/8⌉ + 3)` values). A NaN enters the sums as 0 and
/// the count as 0, any other value as itself and 1 (as in the portable masked loops). Three trees
/// (Σd, Σd², the count) in registers; the variance `(cΣd² − (Σd)²) · 1/(c(c − ddof))` and the mean
/// `a + Σd · 1/c` (factors from tables of the counts, NaN below the thresholds) are formed with the
/// same operations as the portable masked loops, so both give the same values. Returns the
/// standard deviations to redo (bit `i`): a variance that may have cancelled.
#[target_feature(enable = "avx512f,avx512vl")]
pub(super) fn masked<const W: usize, O: super::Output>(
    d: &[f64],
    n: usize,
    a: f64,
    c: &MaskedConsts,
    std: Option<&mut [O]>,
    mean: Option<&mut [O]>,
) -> super::rows::Redo {
    let steps = chunk_steps(d, n, std.as_deref(), mean.as_deref());
    let (t, nt) = super::rows::terms(W);
    let t = &t[..nt];
    let av = _mm512_set1_pd(a);
    let one = _mm512_set1_pd(1.0);
    // the deviations of step j with NaN as 0, and the counts
    let load = |j: usize| {
        // SAFETY: `d` holds 8 · (steps + 3) values (checked above).
        let v = unsafe { _mm512_loadu_pd(d.as_ptr().add(8 * j)) };
        let f = _mm512_cmp_pd_mask::<_CMP_ORD_Q>(v, v);
        (_mm512_maskz_mov_pd(f, v), _mm512_maskz_mov_pd(f, one))
    };
    let sq = |v: __m512d| _mm512_mul_pd(v, v);
    let l = [load(0), load(1), load(2)];
    let x = [l[0].0, l[1].0, l[2].0, l[2].0];
    let xc = [l[0].1, l[1].1, l[2].1, l[2].1];
    let (mut s1t, mut s2t, mut cnt_t) = (Tree::start(x), Tree::start(x.map(sq)), Tree::start(xc));
    let (min_std, kappa, zero) = (_mm512_set1_pd(c.min_std), _mm512_set1_pd(c.kappa), _mm512_setzero_pd());
    let one_half = _mm512_set1_pd(1.5);
    // SAFETY: each table holds 16 values.
    let table = |t: &[f64; 16]| unsafe { [_mm512_loadu_pd(t.as_ptr()), _mm512_loadu_pd(t.as_ptr().add(8))] };
    let (inv_var, inv_mean) = (table(&c.inv_var), table(&c.inv_mean));
    let (std_p, mean_p) = (std.map(|s| s.as_mut_ptr()), mean.map(|m| m.as_mut_ptr()));
    let mut redo: super::rows::Redo = 0;
    let mut emit = |j: usize, s1: __m512d, s2: __m512d, k: __m512d| {
        let valid: __mmask8 = if n - 8 * j >= 8 { 0xff } else { (1u8 << (n - 8 * j)) - 1 };
        if let Some(p) = std_p {
            // a single sample has exactly zero spread
            let multi = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(k, one_half);
            let nu = _mm512_sub_pd(_mm512_mul_pd(k, s2), _mm512_mul_pd(s1, s1));
            let nu = _mm512_mask_blend_pd(multi, zero, nu);
            let ok = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(k, min_std);
            let cond = _mm512_cmp_pd_mask::<_CMP_NGE_UQ>(nu, _mm512_mul_pd(_mm512_mul_pd(kappa, k), s2));
            let var = _mm512_mul_pd(_mm512_max_pd(nu, zero), lookup(inv_var[0], inv_var[1], k));
            // SAFETY: the output holds n values and the mask covers outputs 8j .. min(8j + 8, n).
            unsafe { O::store_root(p.add(8 * j), valid, var) };
            redo |= super::rows::Redo::from(multi & ok & cond & valid) << (8 * j);
        }
        if let Some(p) = mean_p {
            let m = _mm512_add_pd(av, _mm512_mul_pd(s1, lookup(inv_mean[0], inv_mean[1], k)));
            // SAFETY: as above.
            unsafe { O::store(p.add(8 * j), valid, m) };
        }
    };
    let mut sums = |j: usize| {
        let (next, next_c) = load(j + 3);
        s1t.step(next);
        s2t.step(sq(next));
        cnt_t.step(next_c);
        (s1t.window(t), s2t.window(t), cnt_t.window(t))
    };
    let mut prev = sums(0);
    for j in 1..steps {
        let cur = sums(j);
        emit(j - 1, prev.0, prev.1, prev.2);
        prev = cur;
    }
    emit(steps - 1, prev.0, prev.1, prev.2);
    redo
}
