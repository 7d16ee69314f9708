//! Fusion of the cues into one glass probability and one label per point.
//!
//! Each cue `c` gives, per point, a label and a probability `p_c`. Its evidence of glass is
//! `e_c = w_c · p_c` where it labels the point GLASS or BEHIND_GLASS, else 0 (`w_c` its
//! reliability in [0, 1], [`Config::weights`], 1 by default). The cues are taken as independent
//! witnesses (noisy-OR): the fused probability is `p = 1 − Π_c (1 − e_c)`, so one confident cue is
//! enough and two weak ones add up, and a cue that sees nothing never vetoes the others — each cue
//! has its blind spots (no range jump, no bright return, no second echo, no map yet).
//! Where `p > threshold` the point takes the label of the first cue in [`Config::precedence`]
//! that labels it glass, and its corrected range and coordinates from the first cue in that order
//! that moved it onto the pane (a BEHIND_GLASS point no cue moved keeps its raw range): the cues
//! that measure the pane in this very frame (the two echoes of a pulse, the pane's own returns,
//! the span's ends) come before the map, which only knows where the pane was seen before, to a
//! cell. Cues not in the list follow, by evidence. Elsewhere the point is OPAQUE (NONE without a
//! return), with its raw range.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::detect::Detection;
use crate::error::{Error, Result};
use crate::labels::Label;

/// Parameters of the fusion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// A point is glass where the fused probability exceeds this.
    pub threshold: f32,
    /// Reliability of each cue by name, in [0, 1]; cues not named have 1.
    pub weights: BTreeMap<String, f32>,
    /// Cues by name, the most precise first: the first that labels a glass point glass gives its
    /// label, the first that moved it gives its corrected range.
    pub precedence: Vec<String>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            threshold: 0.5,
            weights: BTreeMap::new(),
            precedence: ["dual", "structure", "faint", "ring", "confmap", "map"].map(String::from).to_vec(),
        }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(Error::input("fusion threshold", "a value in (0, 1)", self.threshold));
        }
        for (k, w) in &self.weights {
            if !(0.0..=1.0).contains(w) {
                return Err(Error::input(&format!("fusion weights[{k:?}]"), "a value in [0, 1]", w));
            }
        }
        Ok(())
    }

    /// The weight of a cue (1 where not named).
    pub fn weight(&self, cue: &str) -> f32 {
        self.weights.get(cue).copied().unwrap_or(1.0)
    }
}

/// The fused result: the detection and, per point, the index of the cue whose label it took
/// ([`NO_CUE`] where it is not glass).
#[derive(Debug, Clone)]
pub struct Fused {
    pub detection: Detection,
    pub source: Vec<u8>,
}

/// `source` of a point no cue made glass.
pub const NO_CUE: u8 = u8::MAX;

fn is_glass(label: u8) -> bool {
    label == Label::Glass as u8 || label == Label::BehindGlass as u8
}

/// A cue's evidence of glass at point `i`: `w · p` clamped to [0, 1] where it labels the point
/// GLASS or BEHIND_GLASS, else 0.
pub fn evidence(weight: f32, d: &Detection, i: usize) -> f32 {
    if is_glass(d.labels[i]) {
        (weight * d.glass_prob[i]).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Fuse the cues' detections of one frame (`(name, detection)` each, all of one shape; at most 254).
#[allow(clippy::needless_range_loop)] // one index into a dozen parallel arrays
pub fn fuse(cues: &[(&str, &Detection)], cfg: &Config) -> Result<Fused> {
    cfg.validate()?;
    let Some(&(_, first)) = cues.first() else {
        return Err(Error::input("cues", "at least one detection", "none"));
    };
    if cues.len() >= NO_CUE as usize {
        return Err(Error::input("cues", "at most 254", cues.len()));
    }
    let n = first.labels.len();
    for (name, d) in cues {
        if (d.rings, d.columns) != (first.rings, first.columns) || d.labels.len() != n {
            return Err(Error::input(
                &format!("cue {name:?}"),
                format!("{}×{} points", first.rings, first.columns),
                format!("{}×{}", d.rings, d.columns),
            ));
        }
    }
    let weights: Vec<f32> = cues.iter().map(|(name, _)| cfg.weight(name)).collect();
    // rank of each cue: its place in the precedence list, else after all of them
    let rank: Vec<usize> = cues
        .iter()
        .map(|(name, _)| cfg.precedence.iter().position(|p| p == name).unwrap_or(cfg.precedence.len()))
        .collect();
    let mut out = Detection {
        rings: first.rings,
        columns: first.columns,
        labels: vec![0; n],
        glass_prob: vec![0.0; n],
        range: first.raw_range.clone(),
        raw_range: first.raw_range.clone(),
        x: vec![0.0; n],
        y: vec![0.0; n],
        z: vec![0.0; n],
        reconstructed: vec![false; n],
    };
    let mut source = vec![NO_CUE; n];
    for i in 0..n {
        let mut keep = 1.0f32; // Π (1 − e_c)
                               // the best cue so far by (rank, −evidence)
        let (mut best, mut best_key) = (NO_CUE, (usize::MAX, 0.0f32));
        let (mut moved, mut moved_key) = (NO_CUE, (usize::MAX, 0.0f32));
        let better = |k: (usize, f32), than: (usize, f32)| k.0 < than.0 || (k.0 == than.0 && k.1 > than.1);
        for (c, (_, d)) in cues.iter().enumerate() {
            let e = evidence(weights[c], d, i);
            keep *= 1.0 - e;
            if e <= 0.0 {
                continue;
            }
            let key = (rank[c], e);
            if better(key, best_key) {
                (best, best_key) = (c as u8, key);
            }
            if d.reconstructed[i] && better(key, moved_key) {
                (moved, moved_key) = (c as u8, key);
            }
        }
        let p = 1.0 - keep;
        out.glass_prob[i] = p;
        let raw = first.raw_range[i];
        let take = |k: u8| cues[k as usize].1;
        if p > cfg.threshold && best != NO_CUE {
            out.labels[i] = take(best).labels[i];
            source[i] = best;
            if out.labels[i] == Label::BehindGlass as u8 && moved != NO_CUE {
                let m = take(moved);
                out.range[i] = m.range[i];
                (out.x[i], out.y[i], out.z[i]) = (m.x[i], m.y[i], m.z[i]);
                out.reconstructed[i] = true;
                continue;
            }
        } else {
            out.labels[i] = if raw.is_nan() { Label::None as u8 } else { Label::Opaque as u8 };
        }
        // raw geometry: the first cue that left the point where it was measured
        let d = cues.iter().map(|(_, d)| *d).find(|d| !d.reconstructed[i]).unwrap_or(first);
        let s = if d.range[i] != 0.0 && d.range[i].is_finite() { raw / d.range[i] } else { 1.0 };
        (out.x[i], out.y[i], out.z[i]) = (d.x[i] * s, d.y[i] * s, d.z[i] * s);
    }
    Ok(Fused { detection: out, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(labels: &[u8], prob: &[f32], moved: &[Option<f32>]) -> Detection {
        let n = labels.len();
        let raw = vec![4.0f32; n];
        let range: Vec<f32> = moved.iter().map(|m| m.unwrap_or(4.0)).collect();
        Detection {
            rings: 1,
            columns: n,
            labels: labels.to_vec(),
            glass_prob: prob.to_vec(),
            x: range.clone(),
            y: vec![0.0; n],
            z: vec![0.0; n],
            reconstructed: moved.iter().map(|m| m.is_some()).collect(),
            range,
            raw_range: raw,
        }
    }

    #[test]
    fn noisy_or_of_the_cues() {
        let a = det(&[1, 3, 3, 1], &[0.4, 0.6, 0.3, 0.1], &[None, Some(2.0), Some(2.5), None]);
        let b = det(&[1, 1, 3, 2], &[0.2, 0.1, 0.4, 0.9], &[None, None, None, None]);
        let f = fuse(&[("a", &a), ("b", &b)], &Config::default()).unwrap(); // neither in the precedence list
        let p = &f.detection.glass_prob;
        assert_eq!(p[0], 0.0); // neither says glass
        assert!((p[1] - 0.6).abs() < 1e-6);
        assert!((p[2] - (1.0 - 0.7 * 0.6)).abs() < 1e-6); // two weak cues add up: 0.58
        assert!((p[3] - 0.9).abs() < 1e-6);
        assert_eq!(f.detection.labels, [1, 3, 3, 2]);
        assert_eq!(f.source, [NO_CUE, 0, 1, 1]);
        // corrected from the cue that moved the point, even when another cue decided the label
        assert_eq!(f.detection.range[1], 2.0);
        assert_eq!(f.detection.range[2], 2.5);
        assert_eq!(f.detection.reconstructed, [false, true, true, false]);
        assert_eq!(f.detection.x, [4.0, 2.0, 2.5, 4.0]);
        // the precedence list picks the label and the correction before the evidence does
        let cfg = Config { precedence: vec!["b".into(), "a".into()], ..Config::default() };
        let m = det(&[2, 3, 3, 3], &[0.99, 0.99, 0.99, 0.99], &[None, Some(1.0), Some(1.0), Some(1.0)]);
        let f = fuse(&[("a", &a), ("map", &m), ("b", &b)], &cfg).unwrap();
        assert_eq!(f.detection.labels, [2, 3, 3, 2]);
        assert_eq!(f.source, [1, 0, 2, 2]);
        assert_eq!(f.detection.range, [4.0, 2.0, 2.5, 4.0]); // point 3 is GLASS: no correction
    }

    #[test]
    fn weights_and_threshold() {
        let a = det(&[3], &[0.9], &[Some(2.0)]);
        let cfg = Config { weights: [("a".to_string(), 0.5)].into(), ..Config::default() };
        let f = fuse(&[("a", &a)], &cfg).unwrap();
        assert!((f.detection.glass_prob[0] - 0.45).abs() < 1e-6);
        assert_eq!(f.detection.labels, [1]);
        assert_eq!(f.detection.range, [4.0]);
        assert!(fuse(&[], &Config::default()).is_err());
        let bad = Config { threshold: 1.5, ..Config::default() };
        assert!(fuse(&[("a", &a)], &bad).unwrap_err().to_string().contains("threshold"));
    }
}
