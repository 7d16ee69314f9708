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
    zig: &'static Ziggurat,
}

/// The streams of one frame: the key of (seed, frame) hashed once for all its beams.
#[derive(Debug, Clone, Copy)]
pub struct FrameStreams {
    key: u64,
    zig: &'static Ziggurat,
}

impl FrameStreams {
    pub fn new(seed: u64, frame: u64) -> FrameStreams {
        let k = mix64(seed ^ 0x9E37_79B9_7F4A_7C15);
        let k = mix64(k ^ frame.wrapping_mul(0xD1B5_4A32_D192_ED03));
        FrameStreams { key: k, zig: ziggurat() }
    }

    /// The stream of beam `beam`: the same as [`BeamRng::new`] with this seed and frame.
    #[inline]
    pub fn beam(&self, beam: u64) -> BeamRng {
        BeamRng { state: mix64(self.key ^ beam.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7)), zig: self.zig }
    }
}

impl BeamRng {
    /// The stream of beam `beam` of frame `frame` of a simulation seeded with `seed`.
    pub fn new(seed: u64, frame: u64, beam: u64) -> BeamRng {
        FrameStreams::new(seed, frame).beam(beam)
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

    /// Standard normal, by the ziggurat method (Marsaglia & Tsang 2000): one 64-bit draw picks a
    /// strip, a sign and a point; about 99 % of the draws end there, the rest take the exact
    /// wedge or tail test.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let z = self.zig;
        loop {
            let bits = self.next_u64();
            let i = (bits & 0xFF) as usize;
            let sign = if bits & 0x100 == 0 { 1.0 } else { -1.0 };
            let u = (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            let x = u * z.x[i];
            if u < z.ratio[i] {
                return sign * x;
            }
            if i == 0 {
                // the tail beyond R (Marsaglia 1964): exact, by rejection from an exponential
                loop {
                    let a = -(1.0 - self.uniform()).ln() / ZIG_R;
                    let b = -(1.0 - self.uniform()).ln();
                    if 2.0 * b > a * a {
                        return sign * (ZIG_R + a);
                    }
                }
            }
            // the wedge between the strip's inner rectangle and the curve
            let y = z.f[i] + self.uniform() * (z.f[i + 1] - z.f[i]);
            if y < (-0.5 * x * x).exp() {
                return sign * x;
            }
        }
    }
}

/// Strips of the ziggurat and its base: the right edge R of the base rectangle and the common
/// area V of the 256 strips (Marsaglia & Tsang 2000, 256-strip version).
const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 4.928_673_233_99e-3;

/// Ziggurat tables: strip i covers [0, x[i]] (strip 0: the base rectangle of width V / f(R),
/// with the tail beyond R); f[i] = exp(−x[i]²/2); ratio[i] = x[i+1] / x[i], the share of the
/// strip wholly under the curve.
#[derive(Debug)]
struct Ziggurat {
    x: [f64; 257],
    f: [f64; 257],
    ratio: [f64; 256],
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let pdf = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; 257];
        x[0] = ZIG_V / pdf(ZIG_R);
        x[1] = ZIG_R;
        for i in 1..255 {
            x[i + 1] = (-2.0 * (ZIG_V / x[i] + pdf(x[i])).ln()).sqrt();
        }
        x[256] = 0.0;
        let f = x.map(pdf);
        let mut ratio = [0.0; 256];
        for i in 0..256 {
            ratio[i] = x[i + 1] / x[i];
        }
        Ziggurat { x, f, ratio }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_moments_and_independent_streams() {
        let mut g = BeamRng::new(7, 0, 0);
        let n = 400_000;
        let (mut s, mut s2, mut s4) = (0.0, 0.0, 0.0);
        // counts of |z| < 1, 2, 3 and of z > R (the tail) against Φ
        let mut within = [0usize; 3];
        let mut tail = 0usize;
        for _ in 0..n {
            let z = g.normal();
            s += z;
            s2 += z * z;
            s4 += z * z * z * z;
            for (k, w) in within.iter_mut().enumerate() {
                *w += usize::from(z.abs() < (k + 1) as f64);
            }
            tail += usize::from(z > ZIG_R);
        }
        let nf = n as f64;
        let mean = s / nf;
        let var = s2 / nf - mean * mean;
        assert!(mean.abs() < 0.006, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        assert!((s4 / nf - 3.0).abs() < 0.06, "fourth moment {}", s4 / nf);
        // 2Φ(k) − 1 for k = 1, 2, 3; each fraction within 5 binomial standard errors
        for (k, want) in [0.682_689_492_137, 0.954_499_736_104, 0.997_300_203_937].iter().enumerate() {
            let got = within[k] as f64 / nf;
            let se = (want * (1.0 - want) / nf).sqrt();
            assert!((got - want).abs() < 5.0 * se, "P(|z| < {}) = {got} vs {want}", k + 1);
        }
        // 1 − Φ(R) = 1.29016e-4: the tail is sampled at its rate
        let want = 1.290_16e-4 * nf;
        assert!((tail as f64 - want).abs() < 5.0 * want.sqrt(), "tail {tail} vs {want}");
        let a = BeamRng::new(7, 0, 1).next_u64();
        let b = BeamRng::new(7, 1, 0).next_u64();
        let c = BeamRng::new(8, 0, 0).next_u64();
        assert!(a != b && b != c && a != c);
        assert_eq!(BeamRng::new(7, 3, 5).next_u64(), BeamRng::new(7, 3, 5).next_u64());
        assert_eq!(FrameStreams::new(7, 3).beam(5).next_u64(), BeamRng::new(7, 3, 5).next_u64());
    }

    /// The strips computed from R and V close the ziggurat: the top strip has area V too.
    #[test]
    fn ziggurat_tables_close() {
        let z = ziggurat();
        let top = z.x[255] * (1.0 - z.f[255]);
        assert!((top / ZIG_V - 1.0).abs() < 1e-6, "top strip {top} vs {ZIG_V}");
        assert!(z.x[1..].windows(2).all(|w| w[0] > w[1]));
    }
}
