//! The (intensity, incidence, range) classifier of Jiang et al. on every return of a 16-line
//! frame: the `confmap` method.
//!
//! The incidence of each beam comes from the frame itself ([`points::frame_incidence`]: the
//! surface normal from the neighbours along and across the rings). A return whose glass
//! probability exceeds `threshold` is labelled GLASS: the classifier recognises the pane's own
//! returns (bright, near normal incidence, near), not the beams that passed through it, so it moves
//! nothing. The classifier is a model trained with `glassrs confmap train` (on samples of the
//! user's sensor: `glassrs confmap lidar-samples` draws them from the simulator's families).

use serde::{Deserialize, Serialize};

use super::{points, Mlp};
use crate::detect::{Detection, Detector, Method};
use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::labels::Label;

/// Parameters of the per-point classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The trained classifier: a safetensors file of `glassrs confmap train` (required).
    pub model: String,
    /// A return is GLASS where its probability exceeds this.
    pub threshold: f32,
    /// Neighbours farther than this from a point are not used for its normal, m.
    pub max_neighbour_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { model: String::new(), threshold: 0.5, max_neighbour_m: 0.5 }
    }
}

impl Config {
    /// Check every parameter (the model file is read when the detector is built).
    pub fn validate(&self) -> Result<()> {
        if self.model.is_empty() {
            return Err(Error::input(
                "confmap model",
                "the safetensors file of a trained classifier (glassrs confmap train)",
                "none",
            ));
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(Error::input("threshold", "a value in (0, 1)", self.threshold));
        }
        if !(self.max_neighbour_m.is_finite() && self.max_neighbour_m > 0.0) {
            return Err(Error::input("max_neighbour_m", "a finite value > 0 m", self.max_neighbour_m));
        }
        Ok(())
    }
}

/// The classifier behind the common interface (single-frame: no state, no pose).
#[derive(Debug, Clone)]
pub struct Confidence {
    pub config: Config,
    pub mlp: Mlp,
}

/// The classifier on one frame (layer 0).
pub fn detect(frame: &Frame, mlp: &Mlp, cfg: &Config) -> Result<Detection> {
    cfg.validate()?;
    let n = frame.layer_len();
    let mut d = Detection::unlabelled(frame);
    let incidence = points::frame_incidence(frame, cfg.max_neighbour_m);
    let p = mlp.probs(&frame.intensity[..n], &incidence, &frame.range[..n])?;
    for (i, &q) in p.iter().enumerate() {
        if q.is_nan() {
            continue; // no return, or no normal
        }
        d.glass_prob[i] = q;
        if q > cfg.threshold {
            d.labels[i] = Label::Glass as u8;
        }
    }
    Ok(d)
}

impl Detector for Confidence {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(&mut self, frame: &Frame, _pose: Option<&Pose>) -> Result<Detection> {
        detect(frame, &self.mlp, &self.config)
    }
}

/// The registry entry.
pub const METHOD: Method = Method {
    name: "confmap",
    module: "confidence",
    summary: "the (intensity, incidence, range) classifier of Jiang et al. on every return: the \
              pane's own returns (needs a trained model)",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config: Config = crate::detect::parse_config("confmap", v, Config::validate)?;
        let mlp = Mlp::load(std::path::Path::new(&config.model))?;
        Ok(Box::new(Confidence { config, mlp }))
    },
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::confidence::mlp::safetensors_bytes;

    /// p = sigmoid(relu(intensity − 100)): above 0.5 exactly where the intensity exceeds 100.
    fn bright_is_glass(dir: &std::path::Path) -> String {
        let eye: Vec<f32> = (0..9).map(|k| if k / 3 == k % 3 { 1.0 } else { 0.0 }).collect();
        let b = safetensors_bytes(&[
            ("fc1.weight", vec![3, 3], eye.clone()),
            ("fc1.bias", vec![3], vec![0.0; 3]),
            ("fc2.weight", vec![3, 3], eye),
            ("fc2.bias", vec![3], vec![0.0; 3]),
            ("fc3.weight", vec![2, 3], vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
            ("fc3.bias", vec![2], vec![0.0, 0.0]),
            ("input_mean", vec![3], vec![100.0, 0.0, 0.0]),
            ("input_scale", vec![3], vec![1.0, 1.0, 1.0]),
        ]);
        let p = dir.join("bright.safetensors");
        std::fs::write(&p, b).unwrap();
        p.display().to_string()
    }

    #[test]
    fn bright_returns_with_a_surface_are_glass_and_nothing_moves() {
        let dir = std::env::temp_dir().join(format!("glassrs-confmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let model = bright_is_glass(&dir);
        let mut det = (METHOD.build)(&serde_json::json!({ "model": model })).unwrap();
        // a 3 × 3 patch of a surface 5 m away (neighbours 9 cm apart), the centre bright, and a
        // lone return 20 m away in the same column whose neighbours are missing: no normal
        let mut f = Frame::from_ranges(vec![5.0; 9], vec![-1.0, 0.0, 1.0], vec![-1.0, 0.0, 1.0]).unwrap();
        f.intensity = vec![50.0; 9];
        f.intensity[4] = 200.0;
        let d = det.detect(&f, None).unwrap();
        assert_eq!(d.labels[4], Label::Glass as u8);
        assert!(d.labels.iter().enumerate().all(|(i, &l)| i == 4 || l == Label::Opaque as u8));
        assert!(d.glass_prob[4] > 0.99 && (d.glass_prob[0] - 0.5).abs() < 1e-6);
        assert_eq!(d.range, f.range[..9]);
        assert!(!d.reconstructed.iter().any(|&r| r));
        // no model, a missing file: errors naming them
        let e = (METHOD.build)(&serde_json::json!({})).err().unwrap().to_string();
        assert!(e.contains("confmap model"), "{e}");
        let e = (METHOD.build)(&serde_json::json!({"model": "/nonexistent.safetensors"})).err().unwrap();
        assert!(matches!(e, Error::Io { .. }), "{e:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
