//! 16 × 16 transposes (the lane kernel's layout change): a portable version and AVX2 ones.

/// A value the lane kernel moves between row layout and lane layout.
pub trait Transpose: Copy {
    /// `t[j][i] = m[i][j]`. `simd`: the caller runs with AVX2 enabled.
    #[inline(always)]
    fn transpose16(m: &[[Self; 16]; 16], t: &mut [[Self; 16]; 16], _simd: bool) {
        portable(m, t)
    }
}

#[inline(always)]
fn portable<T: Copy>(m: &[[T; 16]; 16], t: &mut [[T; 16]; 16]) {
    for (i, row) in m.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            t[j][i] = v;
        }
    }
}

impl Transpose for f32 {
    #[inline(always)]
    fn transpose16(m: &[[f32; 16]; 16], t: &mut [[f32; 16]; 16], simd: bool) {
        #[cfg(target_arch = "x86_64")]
        if simd {
            // SAFETY: the caller runs with AVX2 enabled (checked at run time).
            return unsafe { x86::transpose_f32(m, t) };
        }
        let _ = simd;
        portable(m, t)
    }
}

impl Transpose for f64 {
    #[inline(always)]
    fn transpose16(m: &[[f64; 16]; 16], t: &mut [[f64; 16]; 16], simd: bool) {
        #[cfg(target_arch = "x86_64")]
        if simd {
            // SAFETY: as for f32.
            return unsafe { x86::transpose_f64(m, t) };
        }
        let _ = simd;
        portable(m, t)
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// 8 × 8 float32 block `(bi, bj)` of `m` into block `(bj, bi)` of `out`: pairs interleaved,
    /// then quads, then 128-bit halves (24 shuffles).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn block_f32(m: &[[f32; 16]; 16], out: &mut [[f32; 16]; 16], bi: usize, bj: usize) {
        let r: [__m256; 8] = std::array::from_fn(|i| _mm256_loadu_ps(m[8 * bi + i][8 * bj..].as_ptr()));
        // u[g][c]: 128-bit half q holds rows 4g..4g+3 at column 4q + c
        let u: [[__m256; 4]; 2] = std::array::from_fn(|g| {
            let t0 = _mm256_unpacklo_ps(r[4 * g], r[4 * g + 1]);
            let t1 = _mm256_unpackhi_ps(r[4 * g], r[4 * g + 1]);
            let t2 = _mm256_unpacklo_ps(r[4 * g + 2], r[4 * g + 3]);
            let t3 = _mm256_unpackhi_ps(r[4 * g + 2], r[4 * g + 3]);
            [
                _mm256_shuffle_ps::<0x44>(t0, t2),
                _mm256_shuffle_ps::<0xEE>(t0, t2),
                _mm256_shuffle_ps::<0x44>(t1, t3),
                _mm256_shuffle_ps::<0xEE>(t1, t3),
            ]
        });
        for c in 0..4 {
            let lo = _mm256_permute2f128_ps::<0x20>(u[0][c], u[1][c]);
            let hi = _mm256_permute2f128_ps::<0x31>(u[0][c], u[1][c]);
            _mm256_storeu_ps(out[8 * bj + c][8 * bi..].as_mut_ptr(), lo);
            _mm256_storeu_ps(out[8 * bj + 4 + c][8 * bi..].as_mut_ptr(), hi);
        }
    }

    /// 16 × 16 float32 as four 8 × 8 blocks.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn transpose_f32(m: &[[f32; 16]; 16], out: &mut [[f32; 16]; 16]) {
        for bi in 0..2 {
            for bj in 0..2 {
                block_f32(m, out, bi, bj);
            }
        }
    }

    /// 16 × 16 float64 as sixteen 4 × 4 blocks (8 shuffles each).
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn transpose_f64(m: &[[f64; 16]; 16], out: &mut [[f64; 16]; 16]) {
        for bi in 0..4 {
            for bj in 0..4 {
                let r: [__m256d; 4] =
                    std::array::from_fn(|i| _mm256_loadu_pd(m[4 * bi + i][4 * bj..].as_ptr()));
                let t0 = _mm256_unpacklo_pd(r[0], r[1]);
                let t1 = _mm256_unpackhi_pd(r[0], r[1]);
                let t2 = _mm256_unpacklo_pd(r[2], r[3]);
                let t3 = _mm256_unpackhi_pd(r[2], r[3]);
                let mut put =
                    |c: usize, v: __m256d| _mm256_storeu_pd(out[4 * bj + c][4 * bi..].as_mut_ptr(), v);
                put(0, _mm256_permute2f128_pd::<0x20>(t0, t2));
                put(2, _mm256_permute2f128_pd::<0x31>(t0, t2));
                put(1, _mm256_permute2f128_pd::<0x20>(t1, t3));
                put(3, _mm256_permute2f128_pd::<0x31>(t1, t3));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_transposes_match_the_portable_one() {
        let m32: [[f32; 16]; 16] = std::array::from_fn(|i| std::array::from_fn(|j| (16 * i + j) as f32));
        let m64: [[f64; 16]; 16] = std::array::from_fn(|i| std::array::from_fn(|j| (16 * i + j) as f64));
        let (mut t32, mut t64) = ([[0f32; 16]; 16], [[0f64; 16]; 16]);
        f32::transpose16(&m32, &mut t32, false);
        f64::transpose16(&m64, &mut t64, false);
        assert!((0..256).all(
            |k| t32[k % 16][k / 16] == m32[k / 16][k % 16] && t64[k % 16][k / 16] == m64[k / 16][k % 16]
        ));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let (mut s32, mut s64) = ([[0f32; 16]; 16], [[0f64; 16]; 16]);
            f32::transpose16(&m32, &mut s32, true);
            f64::transpose16(&m64, &mut s64, true);
            assert_eq!((s32, s64), (t32, t64));
        }
    }
}
