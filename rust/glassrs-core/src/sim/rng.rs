//! Counter-based random numbers: every beam draws from its own stream, keyed by
//! (seed, frame, beam), so a simulation gives the same numbers whatever the thread count or the
//! order in which beams are computed.

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A small random stream (SplitMix64 sequence started from a hashed key).
#[derive(Debug, Clone)]
pub struct BeamRng {
    state: u64,
    spare_normal: Option<f64>,
}

impl BeamRng {
    /// The stream of beam `beam` of frame `frame` of a simulation seeded with `seed`.
    pub fn new(seed: u64, frame: u64, beam: u64) -> BeamRng {
        let k = mix64(seed ^ 0x9E37_79B9_7F4A_7C15);
        let k = mix64(k ^ frame.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let k = mix64(k ^ beam.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7));
        BeamRng { state: k, spare_normal: None }
    }

    /// Next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Marsaglia's polar method, both values used).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare_normal = Some(v * f);
                return u * f;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_moments_and_independent_streams() {
        let mut g = BeamRng::new(7, 0, 0);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = g.normal();
            s += z;
            s2 += z * z;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
        let a = BeamRng::new(7, 0, 1).next_u64();
        let b = BeamRng::new(7, 1, 0).next_u64();
        let c = BeamRng::new(8, 0, 0).next_u64();
        assert!(a != b && b != c && a != c);
        assert_eq!(BeamRng::new(7, 3, 5).next_u64(), BeamRng::new(7, 3, 5).next_u64());
    }
}
