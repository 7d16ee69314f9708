//! The dual-return gap: where a pulse's two echoes lie more than `min_gap_m` apart, the nearer echo
//! came from the glass surface and the farther one from what lies behind it.
//!
//! A dual-return frame holds the strongest echo in layer 0 and the last (or, where they coincide,
//! the second strongest) in layer 1. The detection covers layer 0: its return is labelled GLASS when
//! it is the nearer echo, BEHIND_GLASS when it is the farther one, and then its range is moved onto
//! the pane (the nearer echo's range, along the same beam) and flagged reconstructed. Pulses with one
//! echo, or two within `min_gap_m`, are OPAQUE; single-return frames give no evidence (every return
//! OPAQUE, probability 0). A reflection off a dense opaque edge can also split a pulse; `max_gap_m`
//! keeps such pairs out when the farther echo is implausibly far behind.

use serde::{Deserialize, Serialize};

use crate::detect::{Detection, Detector, Method};
use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::labels::Label;

/// Parameters of the dual-return cue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Least gap between the two echoes of a pulse, m (a pane and what lies behind it are more than
    /// ~5 cm apart; two echoes of one surface are not).
    pub min_gap_m: f64,
    /// Largest gap, m (farther pairs are left OPAQUE).
    pub max_gap_m: f64,
    /// Probability given to a split pulse.
    pub probability: f32,
}

impl Default for Config {
    fn default() -> Self {
        Config { min_gap_m: 0.05, max_gap_m: 60.0, probability: 0.95 }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.min_gap_m.is_finite() && self.min_gap_m > 0.0) {
            return Err(Error::input("min_gap_m", "a finite value > 0 m", self.min_gap_m));
        }
        if !(self.max_gap_m.is_finite() && self.max_gap_m > self.min_gap_m) {
            return Err(Error::input("max_gap_m", "a finite value > min_gap_m", self.max_gap_m));
        }
        if !(0.5..=1.0).contains(&self.probability) {
            return Err(Error::input("probability", "a value in [0.5, 1]", self.probability));
        }
        Ok(())
    }
}

/// The cue on one frame.
pub fn detect(frame: &Frame, cfg: &Config) -> Result<Detection> {
    cfg.validate()?;
    let n = frame.layer_len();
    let mut d = Detection::unlabelled(frame);
    if frame.returns < 2 {
        return Ok(d);
    }
    let (lo, hi) = (cfg.min_gap_m as f32, cfg.max_gap_m as f32);
    for i in 0..n {
        let (r0, r1) = (frame.range[i], frame.range[n + i]);
        let gap = (r1 - r0).abs();
        if !(gap > lo && gap <= hi) {
            continue; // NaN on either side fails too
        }
        d.glass_prob[i] = cfg.probability;
        if r0 < r1 {
            d.labels[i] = Label::Glass as u8;
        } else {
            d.labels[i] = Label::BehindGlass as u8;
            d.reconstructed[i] = true;
            d.range[i] = r1;
            let s = r1 / r0;
            d.x[i] *= s;
            d.y[i] *= s;
            d.z[i] *= s;
        }
    }
    Ok(d)
}

/// The cue behind the common interface (single-frame, no pose).
#[derive(Debug, Clone, Default)]
pub struct DualReturn {
    pub config: Config,
}

impl Detector for DualReturn {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(&mut self, frame: &Frame, _pose: Option<&Pose>) -> Result<Detection> {
        detect(frame, &self.config)
    }
}

/// The registry entry of the cue.
pub const METHOD: Method = Method {
    name: "dual",
    module: "dual_return",
    summary: "dual-return gap: the two echoes of a pulse far apart, the nearer on the pane",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config = crate::detect::parse_config("dual", v, Config::validate)?;
        Ok(Box::new(DualReturn { config }))
    },
};

#[cfg(test)]
mod tests {
    use super::*;

    fn dual(r0: &[f32], r1: &[f32]) -> Frame {
        let c = r0.len();
        let mut f = Frame::new(1, c, 2).unwrap();
        f.range[..c].copy_from_slice(r0);
        f.range[c..].copy_from_slice(r1);
        f.azimuth_deg = (0..c).map(|i| i as f32).collect();
        f.elevation_deg = vec![0.0];
        f.compute_xyz();
        f
    }

    #[test]
    fn split_pulses_are_labelled_and_moved_onto_the_nearer_echo() {
        // pulse 0: one surface (echoes 1 cm apart); 1: glass at 2 m strongest, wall at 5 m;
        // 2: wall at 5 m strongest, glass at 2 m second; 3: no return
        let f = dual(&[3.0, 2.0, 5.0, f32::NAN], &[3.01, 5.0, 2.0, f32::NAN]);
        let d = detect(&f, &Config::default()).unwrap();
        assert_eq!(d.labels, [1, 2, 3, 0]);
        assert_eq!(d.reconstructed, [false, false, true, false]);
        assert_eq!(d.range[2], 2.0);
        assert_eq!(d.raw_range[2], 5.0);
        // the corrected point lies on the same beam at the pane's range
        let az = 2f32.to_radians();
        assert!((d.x[2] - 2.0 * az.cos()).abs() < 1e-5 && (d.y[2] - 2.0 * az.sin()).abs() < 1e-5);
        assert!(d.glass_prob[1] > 0.5 && d.glass_prob[0] == 0.0);
    }

    #[test]
    fn single_return_frames_give_no_evidence_and_bad_parameters_are_named() {
        let f = Frame::from_ranges(vec![2.0, 3.0], vec![0.0, 1.0], vec![0.0]).unwrap();
        let d = detect(&f, &Config::default()).unwrap();
        assert!(d.labels.iter().all(|&l| l == Label::Opaque as u8) && d.glass_prob.iter().all(|&p| p == 0.0));
        let e = detect(&f, &Config { min_gap_m: -1.0, ..Config::default() }).unwrap_err();
        assert!(e.to_string().contains("min_gap_m"));
    }
}
