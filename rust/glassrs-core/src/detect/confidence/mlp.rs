//! The classifier of Jiang et al.: an MLP 3 → 100 → 100 → 2 with ReLU and a softmax, on
//! (intensity, incidence angle in degrees, range in metres) standardised by the mean and scale
//! stored with the weights. Weights come from a safetensors file (float32 tensors `fc1.weight`
//! (H1, 3), `fc1.bias`, `fc2.weight` (H2, H1), `fc2.bias`, `fc3.weight` (2, H2), `fc3.bias`,
//! `input_mean` (3), `input_scale` (3)); output 1 of the softmax is the glass probability.
//! Inference runs in float32 with float64 accumulation, as close to torch's float32 as its own
//! summation order allows (1e-6 on the probabilities in the tests).

use std::collections::HashMap;

use crate::error::{Error, Result};

/// Largest hidden layer accepted from a file.
const MAX_HIDDEN: usize = 4096;

/// The classifier's weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub hidden1: usize,
    pub hidden2: usize,
    pub w1: Vec<f32>,
    pub b1: Vec<f32>,
    pub w2: Vec<f32>,
    pub b2: Vec<f32>,
    pub w3: Vec<f32>,
    pub b3: Vec<f32>,
    pub input_mean: [f32; 3],
    pub input_scale: [f32; 3],
}

/// A tensor: shape and float32 values.
pub type Tensor = (Vec<usize>, Vec<f32>);

/// Tensors of a safetensors file: name → (shape, float32 values).
pub fn read_safetensors_f32(bytes: &[u8], name: &str) -> Result<HashMap<String, Tensor>> {
    let bad = |m: String| Error::format(format!("{name}: not a safetensors file ({m})"));
    if bytes.len() < 8 {
        return Err(bad("shorter than its 8-byte header length".into()));
    }
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    if n > bytes.len() - 8 || n > 100 << 20 {
        return Err(bad(format!("header of {n} bytes in a file of {}", bytes.len())));
    }
    let header: serde_json::Value =
        serde_json::from_slice(&bytes[8..8 + n]).map_err(|e| bad(format!("header JSON: {e}")))?;
    let obj = header.as_object().ok_or_else(|| bad("header is not a JSON object".into()))?;
    let data = &bytes[8 + n..];
    let mut out = HashMap::new();
    for (k, v) in obj {
        if k == "__metadata__" {
            continue;
        }
        let dtype = v.get("dtype").and_then(|d| d.as_str()).unwrap_or("");
        if dtype != "F32" {
            return Err(bad(format!("tensor {k}: dtype {dtype:?}, expected F32")));
        }
        let shape: Vec<usize> = v
            .get("shape")
            .and_then(|s| s.as_array())
            .ok_or_else(|| bad(format!("tensor {k}: no shape")))?
            .iter()
            .map(|d| d.as_u64().map(|d| d as usize).ok_or_else(|| bad(format!("tensor {k}: bad shape"))))
            .collect::<Result<_>>()?;
        let offs = v
            .get("data_offsets")
            .and_then(|s| s.as_array())
            .filter(|a| a.len() == 2)
            .ok_or_else(|| bad(format!("tensor {k}: no data_offsets")))?;
        let (a, b) = (offs[0].as_u64().unwrap_or(u64::MAX) as usize, offs[1].as_u64().unwrap_or(0) as usize);
        let count = shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
        if a > b || b > data.len() || count.and_then(|c| c.checked_mul(4)) != Some(b - a) {
            return Err(bad(format!(
                "tensor {k}: offsets {a}..{b} do not fit shape {shape:?} in {} bytes",
                data.len()
            )));
        }
        let vals = data[a..b].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        out.insert(k.clone(), (shape, vals));
    }
    Ok(out)
}

impl Mlp {
    /// Parse the classifier from the bytes of a safetensors file.
    pub fn from_safetensors(bytes: &[u8], name: &str) -> Result<Mlp> {
        let mut t = read_safetensors_f32(bytes, name)?;
        let mut take = |k: &str, want: &[Option<usize>]| -> Result<(Vec<usize>, Vec<f32>)> {
            let (shape, v) =
                t.remove(k).ok_or_else(|| Error::format(format!("{name}: tensor {k} missing")))?;
            let ok =
                shape.len() == want.len() && shape.iter().zip(want).all(|(s, w)| w.is_none_or(|w| *s == w));
            if !ok || shape.iter().any(|&s| s == 0 || s > MAX_HIDDEN) {
                return Err(Error::format(format!(
                    "{name}: tensor {k} has shape {shape:?}, expected {want:?}"
                )));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(Error::format(format!("{name}: tensor {k} holds non-finite values")));
            }
            Ok((shape, v))
        };
        let (s1, w1) = take("fc1.weight", &[None, Some(3)])?;
        let h1 = s1[0];
        let (_, b1) = take("fc1.bias", &[Some(h1)])?;
        let (s2, w2) = take("fc2.weight", &[None, Some(h1)])?;
        let h2 = s2[0];
        let (_, b2) = take("fc2.bias", &[Some(h2)])?;
        let (_, w3) = take("fc3.weight", &[Some(2), Some(h2)])?;
        let (_, b3) = take("fc3.bias", &[Some(2)])?;
        let (_, m) = take("input_mean", &[Some(3)])?;
        let (_, s) = take("input_scale", &[Some(3)])?;
        if s.iter().any(|&v| v <= 0.0) {
            return Err(Error::format(format!("{name}: input_scale must be > 0, got {s:?}")));
        }
        Ok(Mlp {
            hidden1: h1,
            hidden2: h2,
            w1,
            b1,
            w2,
            b2,
            w3,
            b3,
            input_mean: [m[0], m[1], m[2]],
            input_scale: [s[0], s[1], s[2]],
        })
    }

    /// Read a safetensors file.
    pub fn load(path: &std::path::Path) -> Result<Mlp> {
        let b = std::fs::read(path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        Mlp::from_safetensors(&b, &path.display().to_string())
    }

    /// Glass probability of one sample (intensity, incidence angle °, range m); NaN if any input
    /// is NaN.
    pub fn prob(&self, intensity: f32, incidence_deg: f32, range_m: f32) -> f32 {
        let mut h1 = vec![0f32; self.hidden1];
        let mut h2 = vec![0f32; self.hidden2];
        self.prob_with(intensity, incidence_deg, range_m, &mut h1, &mut h2)
    }

    fn prob_with(&self, i: f32, a: f32, r: f32, h1: &mut [f32], h2: &mut [f32]) -> f32 {
        if i.is_nan() || a.is_nan() || r.is_nan() {
            return f32::NAN;
        }
        let x = [
            (i - self.input_mean[0]) / self.input_scale[0],
            (a - self.input_mean[1]) / self.input_scale[1],
            (r - self.input_mean[2]) / self.input_scale[2],
        ];
        for (k, h) in h1.iter_mut().enumerate() {
            let w = &self.w1[3 * k..3 * k + 3];
            let s = self.b1[k] as f64
                + w[0] as f64 * x[0] as f64
                + w[1] as f64 * x[1] as f64
                + w[2] as f64 * x[2] as f64;
            *h = (s as f32).max(0.0);
        }
        let n1 = self.hidden1;
        for (k, h) in h2.iter_mut().enumerate() {
            let w = &self.w2[n1 * k..n1 * (k + 1)];
            let mut s = self.b2[k] as f64;
            for (wv, hv) in w.iter().zip(h1.iter()) {
                s += *wv as f64 * *hv as f64;
            }
            *h = (s as f32).max(0.0);
        }
        let n2 = self.hidden2;
        let mut z = [self.b3[0] as f64, self.b3[1] as f64];
        for (c, zc) in z.iter_mut().enumerate() {
            for (wv, hv) in self.w3[n2 * c..n2 * (c + 1)].iter().zip(h2.iter()) {
                *zc += *wv as f64 * *hv as f64;
            }
        }
        // softmax output 1 = 1 / (1 + e^(z0 − z1))
        (1.0 / (1.0 + (z[0] - z[1]).exp())) as f32
    }

    /// Glass probabilities of many samples (three slices of one length); the same numbers as
    /// [`Mlp::prob`] of each (the same operations in the same order), computed for blocks of
    /// samples at once so that the loops run across the samples in vector lanes.
    pub fn probs(&self, intensity: &[f32], incidence_deg: &[f32], range_m: &[f32]) -> Result<Vec<f32>> {
        if intensity.len() != incidence_deg.len() || intensity.len() != range_m.len() {
            return Err(Error::input(
                "intensity, incidence, range",
                "slices of one length",
                format!("{}, {}, {}", intensity.len(), incidence_deg.len(), range_m.len()),
            ));
        }
        let n = intensity.len();
        let mut out = vec![f32::NAN; n];
        // the samples with every input known, in blocks of BLOCK
        let known: Vec<usize> = (0..n)
            .filter(|&k| !(intensity[k].is_nan() || incidence_deg[k].is_nan() || range_m[k].is_nan()))
            .collect();
        let (n1, n2) = (self.hidden1, self.hidden2);
        let mut h1 = vec![0f64; n1 * BLOCK];
        let mut h2 = vec![0f64; n2 * BLOCK];
        for idx in known.chunks(BLOCK) {
            let mut x = [[0f64; BLOCK]; 3];
            for (b, &k) in idx.iter().enumerate() {
                let v = [intensity[k], incidence_deg[k], range_m[k]];
                for c in 0..3 {
                    x[c][b] = ((v[c] - self.input_mean[c]) / self.input_scale[c]) as f64;
                }
            }
            for k in 0..n1 {
                let w = &self.w1[3 * k..3 * k + 3];
                let row = &mut h1[k * BLOCK..(k + 1) * BLOCK];
                for b in 0..BLOCK {
                    let s = self.b1[k] as f64
                        + w[0] as f64 * x[0][b]
                        + w[1] as f64 * x[1][b]
                        + w[2] as f64 * x[2][b];
                    // (rounded to float32 as the one-sample path does)
                    row[b] = ((s as f32).max(0.0)) as f64;
                }
            }
            for k in 0..n2 {
                let w = &self.w2[n1 * k..n1 * (k + 1)];
                let mut s = [self.b2[k] as f64; BLOCK];
                for (j, &wv) in w.iter().enumerate() {
                    let hj = &h1[j * BLOCK..(j + 1) * BLOCK];
                    let wv = wv as f64;
                    for b in 0..BLOCK {
                        s[b] += wv * hj[b];
                    }
                }
                let row = &mut h2[k * BLOCK..(k + 1) * BLOCK];
                for b in 0..BLOCK {
                    row[b] = ((s[b] as f32).max(0.0)) as f64;
                }
            }
            let mut z = [[self.b3[0] as f64; BLOCK], [self.b3[1] as f64; BLOCK]];
            for (c, zc) in z.iter_mut().enumerate() {
                for (j, &wv) in self.w3[n2 * c..n2 * (c + 1)].iter().enumerate() {
                    let hj = &h2[j * BLOCK..(j + 1) * BLOCK];
                    let wv = wv as f64;
                    for b in 0..BLOCK {
                        zc[b] += wv * hj[b];
                    }
                }
            }
            for (b, &k) in idx.iter().enumerate() {
                out[k] = (1.0 / (1.0 + (z[0][b] - z[1][b]).exp())) as f32;
            }
        }
        Ok(out)
    }
}

/// Samples classified together by [`Mlp::probs`] (vector lanes × independent sums).
const BLOCK: usize = 16;

/// A safetensors file of float32 tensors (name, shape, values), for tests.
#[cfg(test)]
pub(crate) fn safetensors_bytes(tensors: &[(&str, Vec<usize>, Vec<f32>)]) -> Vec<u8> {
    let mut header = serde_json::Map::new();
    let mut data = Vec::new();
    for (k, shape, v) in tensors {
        let a = data.len();
        for x in v {
            data.extend(x.to_le_bytes());
        }
        header.insert(
            k.to_string(),
            serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [a, data.len()]}),
        );
    }
    let h = serde_json::to_vec(&serde_json::Value::Object(header)).unwrap();
    let mut out = (h.len() as u64).to_le_bytes().to_vec();
    out.extend(h);
    out.extend(data);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(tensors: &[(&str, Vec<usize>, Vec<f32>)]) -> Vec<u8> {
        safetensors_bytes(tensors)
    }

    #[test]
    fn many_samples_at_once_give_the_one_sample_numbers_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
                })
                .collect()
        };
        let (h1, h2) = (7, 5);
        let b = file(&[
            ("fc1.weight", vec![h1, 3], rnd(3 * h1)),
            ("fc1.bias", vec![h1], rnd(h1)),
            ("fc2.weight", vec![h2, h1], rnd(h1 * h2)),
            ("fc2.bias", vec![h2], rnd(h2)),
            ("fc3.weight", vec![2, h2], rnd(2 * h2)),
            ("fc3.bias", vec![2], rnd(2)),
            ("input_mean", vec![3], vec![50.0, 30.0, 5.0]),
            ("input_scale", vec![3], vec![20.0, 15.0, 3.0]),
        ]);
        let m = Mlp::from_safetensors(&b, "t").unwrap();
        let n = 101; // not a multiple of the block
        let mut i: Vec<f32> = rnd(n).iter().map(|v| 100.0 * (v + 1.0)).collect();
        let a: Vec<f32> = rnd(n).iter().map(|v| 45.0 * (v + 1.0)).collect();
        let r: Vec<f32> = rnd(n).iter().map(|v| 10.0 * (v + 1.0)).collect();
        i[3] = f32::NAN;
        let p = m.probs(&i, &a, &r).unwrap();
        for k in 0..n {
            let one = m.prob(i[k], a[k], r[k]);
            assert!(one.to_bits() == p[k].to_bits(), "sample {k}: {one} vs {}", p[k]);
        }
        assert!(p[3].is_nan());
        assert!(m.probs(&i, &a, &r[1..]).is_err());
    }

    #[test]
    fn a_hand_computed_network() {
        // h1 = relu(x), h2 = relu(h1), logits (0, x0 − x1): p = sigmoid(x0 − x1)
        let eye = |n: usize, m: usize| -> Vec<f32> {
            (0..n * m).map(|k| if k / m == k % m { 1.0 } else { 0.0 }).collect()
        };
        let b = file(&[
            ("fc1.weight", vec![3, 3], eye(3, 3)),
            ("fc1.bias", vec![3], vec![0.0; 3]),
            ("fc2.weight", vec![3, 3], eye(3, 3)),
            ("fc2.bias", vec![3], vec![0.0; 3]),
            ("fc3.weight", vec![2, 3], vec![0.0, 0.0, 0.0, 1.0, -1.0, 0.0]),
            ("fc3.bias", vec![2], vec![0.0, 0.0]),
            ("input_mean", vec![3], vec![10.0, 0.0, 0.0]),
            ("input_scale", vec![3], vec![2.0, 1.0, 1.0]),
        ]);
        let m = Mlp::from_safetensors(&b, "t").unwrap();
        let p = m.prob(14.0, 0.5, 3.0);
        let want = 1.0 / (1.0 + (-(2.0f64 - 0.5)).exp());
        assert!((p as f64 - want).abs() < 1e-7, "{p} vs {want}");
        // negative pre-activations are cut by the ReLU
        assert!((m.prob(4.0, 0.0, 0.0) - 0.5).abs() < 1e-7);
        assert!(m.prob(f32::NAN, 0.0, 0.0).is_nan());
        assert!(Mlp::from_safetensors(&b[..b.len() - 4], "t").is_err());
        assert!(Mlp::from_safetensors(&b[..20], "t").is_err());
        assert!(Mlp::from_safetensors(b"\xff\xff\xff\xff\xff\xff\xff\x7f", "t").is_err());
    }

    #[test]
    fn a_shape_whose_byte_size_overflows_is_a_format_error() {
        // issue 21: 2^62 elements × 4 bytes overflowed (a panic in debug builds; in release it
        // wrapped to 0 bytes and the empty offsets 0..0 were taken for a 2^62-element tensor)
        let h = br#"{"w":{"dtype":"F32","shape":[4611686018427387904],"data_offsets":[0,0]}}"#;
        let mut b = (h.len() as u64).to_le_bytes().to_vec();
        b.extend_from_slice(h);
        let e = read_safetensors_f32(&b, "t").unwrap_err();
        assert!(matches!(e, Error::Format(_)), "{e:?}");
        assert!(e.to_string().contains("tensor w"), "{e}");
        // the same with two dimensions whose product alone overflows
        let h = br#"{"w":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,0]}}"#;
        let mut b = (h.len() as u64).to_le_bytes().to_vec();
        b.extend_from_slice(h);
        assert!(read_safetensors_f32(&b, "t").is_err());
    }
}
