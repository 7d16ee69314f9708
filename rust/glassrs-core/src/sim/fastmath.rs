//! Elementary functions for the per-echo hot path, inline and branch-light where libm would be a
//! call: `exp` to about 1e-8 relative, and rounding without the libm call baseline x86-64 makes.

/// 1.5·2⁵²: adding and subtracting it rounds an f64 of magnitude below 2⁵¹ to the nearest
/// integer (ties to even) in the current rounding mode.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// e^x with a relative error below 1e-8 for |x| < 700 (std's `exp` outside, and for NaN).
///
/// x = k·ln 2 + r with k an integer and |r| ≤ ln 2 / 2; e^r by its Taylor series to degree 8
/// (remainder below r⁹/9! ≈ 2·10⁻¹⁰) in Estrin's scheme (short chains of dependent operations),
/// 2^k written into the exponent bits.
#[inline]
pub fn exp(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= 700.0 {
        return x.exp();
    }
    let k = (x * std::f64::consts::LOG2_E + ROUND_MAGIC) - ROUND_MAGIC;
    let r = x - k * std::f64::consts::LN_2;
    // Σ rⁱ/i!, i = 0..8, as (1 + r) + r²(1/2 + r/6) + r⁴((1/24 + r/120) + r²(1/720 + r/5040)) + r⁸/8!
    let r2 = r * r;
    let r4 = r2 * r2;
    let lo = (1.0 + r) + r2 * (0.5 + r * (1.0 / 6.0));
    let hi = (1.0 / 24.0 + r * (1.0 / 120.0)) + r2 * (1.0 / 720.0 + r * (1.0 / 5040.0));
    let p = lo + r4 * (hi + r4 * (1.0 / 40320.0));
    // |k| ≤ 1010: a normal power of two
    let two_k = f64::from_bits(((k as i64 + 1023) as u64) << 52);
    p * two_k
}

/// `x.round()` (half away from zero) without the libm call baseline x86-64 makes for it.
#[inline]
pub fn round(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        // exact: |x| + 0.5 < 2^52 keeps the integer part; NaN takes the other branch
        ((x.abs() + 0.5) as i64 as f64).copysign(x)
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_libm() {
        let mut worst = 0.0f64;
        for i in -70_000..=70_000 {
            let x = i as f64 * 0.01 + 0.003_7;
            let want = x.exp();
            worst = worst.max(((exp(x) - want) / want).abs());
        }
        assert!(worst < 1e-8, "relative error {worst}");
        assert_eq!(exp(0.0), 1.0);
        assert!((exp(1.0) / std::f64::consts::E - 1.0).abs() < 1e-9);
        assert_eq!(exp(-800.0), 0.0);
        assert_eq!(exp(800.0), f64::INFINITY);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn round_half_away_from_zero() {
        for (x, want) in [(0.5, 1.0), (-0.5, -1.0), (1.49, 1.0), (-2.5, -3.0), (1e16 + 2.0, 1e16 + 2.0)] {
            assert_eq!(round(x), want);
        }
        assert!(round(f64::NAN).is_nan());
    }
}
