//! The faint glass echo: off the normal a pane scatters back a small share of the pulse (clean
//! float glass ≈ 0.2 % of a white diffuse target), and where the echo from behind the pane is
//! weaker still — far, dark or lost beyond the pane — the sensor reports that faint echo, on the
//! pane, with an intensity far below any diffuse surface's. Such returns are labelled GLASS.
//!
//! A return is faint when its intensity is at most `max_intensity` (in the sensor's units: the
//! VLP-16's calibrated reflectivity reads 0 for the glass echo, 1–100 for diffuse surfaces) and its
//! range lies in [`min_range_m`, `max_range_m`] (beyond a few metres any weak echo is lost or,
//! far away, reads low anyway). A pane gives such echoes in clusters; a dark speck or a mixed edge
//! pixel gives them alone, so a faint return needs at least `min_support` other faint returns
//! among its neighbours: the `2·window + 1` columns around it in its own ring and the two rings
//! beside it.
//!
//! A frame in which more than `max_faint_share` of the returns read faint carries no intensity
//! (a driver or a file that fills 0) and gives no evidence.
//!
//! The cue marks where the pane is, not what lies behind it: its GLASS returns teach the glass map
//! ([`crate::maps::glass_map`]), which then labels the beams that cross the pane.
//!
//! [`min_range_m`]: Config::min_range_m
//! [`max_range_m`]: Config::max_range_m

use serde::{Deserialize, Serialize};

use crate::detect::{Detection, Detector, Method};
use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::labels::Label;

/// Parameters of the faint-echo cue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Largest intensity of a faint echo, sensor units.
    pub max_intensity: f32,
    /// Nearest and farthest range of a faint echo, m.
    pub min_range_m: f32,
    pub max_range_m: f32,
    /// Neighbour columns each side searched for other faint returns.
    pub window: usize,
    /// Fewest other faint returns among the neighbours.
    pub min_support: usize,
    /// Probability given to a faint echo.
    pub probability: f32,
    /// Largest share of a frame's returns that may read faint; above it the frame has no
    /// intensity channel and the cue says nothing.
    pub max_faint_share: f32,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            max_intensity: 0.5,
            min_range_m: 0.3,
            max_range_m: 10.0,
            window: 3,
            min_support: 2,
            probability: 0.9,
            max_faint_share: 0.5,
        }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_intensity.is_finite() && self.max_intensity >= 0.0) {
            return Err(Error::input("max_intensity", "a finite value ≥ 0", self.max_intensity));
        }
        if !(self.min_range_m.is_finite() && self.min_range_m >= 0.0) {
            return Err(Error::input("min_range_m", "a finite value ≥ 0 m", self.min_range_m));
        }
        if !(self.max_range_m.is_finite() && self.max_range_m > self.min_range_m) {
            return Err(Error::input("max_range_m", "a finite value > min_range_m", self.max_range_m));
        }
        if self.window == 0 || self.window > 64 {
            return Err(Error::input("window", "1 to 64 columns", self.window));
        }
        if self.min_support > 3 * (2 * self.window + 1) - 1 {
            return Err(Error::input(
                "min_support",
                "at most the neighbours of the window",
                self.min_support,
            ));
        }
        if !(self.max_faint_share > 0.0 && self.max_faint_share <= 1.0) {
            return Err(Error::input("max_faint_share", "a share in (0, 1]", self.max_faint_share));
        }
        if !(0.5..=1.0).contains(&self.probability) {
            return Err(Error::input("probability", "a value in [0.5, 1]", self.probability));
        }
        Ok(())
    }
}

/// The cue on one frame (layer 0).
pub fn detect(frame: &Frame, cfg: &Config) -> Result<Detection> {
    cfg.validate()?;
    let mut d = Detection::unlabelled(frame);
    let (rings, cols) = (frame.rings, frame.columns);
    let faint: Vec<bool> = (0..rings * cols)
        .map(|i| {
            let r = frame.range[i];
            r >= cfg.min_range_m && r <= cfg.max_range_m && frame.intensity[i] <= cfg.max_intensity
        })
        .collect();
    let returns = frame.range[..rings * cols].iter().filter(|r| r.is_finite()).count();
    let faint_n = faint.iter().filter(|&&f| f).count();
    if faint_n as f64 > cfg.max_faint_share as f64 * returns as f64 {
        return Ok(d); // no intensity channel
    }
    let w = cfg.window;
    for ring in 0..rings {
        for col in 0..cols {
            let i = ring * cols + col;
            if !faint[i] {
                continue;
            }
            let mut support = 0;
            for rr in ring.saturating_sub(1)..(ring + 2).min(rings) {
                let row = &faint[rr * cols..(rr + 1) * cols];
                support += row[col.saturating_sub(w)..(col + w + 1).min(cols)].iter().filter(|&&f| f).count();
            }
            if support > cfg.min_support {
                // (the count includes the return itself)
                d.labels[i] = Label::Glass as u8;
                d.glass_prob[i] = cfg.probability;
            }
        }
    }
    Ok(d)
}

/// The cue behind the common interface (single-frame, no pose).
#[derive(Debug, Clone, Default)]
pub struct FaintEcho {
    pub config: Config,
}

impl Detector for FaintEcho {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(&mut self, frame: &Frame, _pose: Option<&Pose>) -> Result<Detection> {
        detect(frame, &self.config)
    }
}

/// The registry entry of the cue.
pub const METHOD: Method = Method {
    name: "faint",
    module: "faint_echo",
    summary: "faint glass echo: clustered returns fainter than any diffuse surface lie on a pane",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config = crate::detect::parse_config("faint", v, Config::validate)?;
        Ok(Box::new(FaintEcho { config }))
    },
};

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 rings × 40 columns at 3 m, intensity 40, with `faint` (ring, column) returns of
    /// intensity 0.
    fn frame(faint: &[(usize, usize)]) -> Frame {
        let (rings, cols) = (3, 40);
        let mut f = Frame::from_ranges(
            vec![3.0; rings * cols],
            (0..cols).map(|c| 0.2 * c as f32).collect(),
            vec![-2.0, 0.0, 2.0],
        )
        .unwrap();
        f.intensity = vec![40.0; rings * cols];
        for &(r, c) in faint {
            f.intensity[r * cols + c] = 0.0;
        }
        f
    }

    fn glass(d: &Detection) -> Vec<(usize, usize)> {
        (0..d.labels.len())
            .filter(|&i| d.labels[i] == Label::Glass as u8)
            .map(|i| (i / d.columns, i % d.columns))
            .collect()
    }

    #[test]
    fn clustered_faint_returns_are_glass_and_lone_ones_are_not() {
        // a patch of 3 × 2 faint returns (each has 5 faint neighbours), a pair (1 neighbour each)
        // and a lone one
        let patch = [(0, 10), (0, 11), (1, 10), (1, 11), (2, 10), (2, 11)];
        let mut faint = patch.to_vec();
        faint.extend([(1, 20), (1, 22), (1, 33)]);
        let d = detect(&frame(&faint), &Config::default()).unwrap();
        assert_eq!(glass(&d), patch);
        for i in 0..d.labels.len() {
            let on = patch.contains(&(i / 40, i % 40));
            assert_eq!(d.glass_prob[i], if on { 0.9 } else { 0.0 });
            // nothing is moved: the faint echo is on the pane
            assert_eq!(d.range[i], 3.0);
            assert!(!d.reconstructed[i]);
        }
        // a wider window reaches the pair's two returns and the patch's; support 1 takes the pair
        let d = detect(&frame(&faint), &Config { min_support: 1, ..Config::default() }).unwrap();
        assert_eq!(glass(&d).len(), patch.len() + 2);
    }

    #[test]
    fn the_range_band_and_the_intensity_bound_hold() {
        let patch = [(0, 5), (0, 6), (1, 5), (1, 6), (2, 5), (2, 6)];
        let mut f = frame(&patch);
        // beyond max_range_m, and an intensity of 2 (a dark diffuse surface) instead of 0
        f.range[6] = 12.0;
        f.intensity[40 + 5] = 2.0;
        let d = detect(&f, &Config::default()).unwrap();
        // (0, 5) keeps one faint neighbour, (1, 6); the other three keep two or three
        assert_eq!(glass(&d), [(1, 6), (2, 5), (2, 6)]);
        let d = detect(&f, &Config { max_intensity: 2.0, max_range_m: 15.0, ..Config::default() }).unwrap();
        assert_eq!(glass(&d), patch);
        // no return is never glass
        f.range[5] = f32::NAN;
        let d = detect(&f, &Config { max_intensity: 2.0, max_range_m: 15.0, ..Config::default() }).unwrap();
        assert_eq!(d.labels[5], Label::None as u8);
    }

    #[test]
    fn a_frame_without_intensities_gives_no_evidence() {
        // every return reads 0: no intensity channel (a frame built from ranges alone)
        let mut f = frame(&[]);
        f.intensity.iter_mut().for_each(|v| *v = 0.0);
        let d = detect(&f, &Config::default()).unwrap();
        assert!(d.labels.iter().all(|&l| l == Label::Opaque as u8));
        // half of them faint is still a frame with intensities
        for v in f.intensity.iter_mut().skip(60) {
            *v = 30.0;
        }
        assert_eq!(glass(&detect(&f, &Config::default()).unwrap()).len(), 60);
    }

    #[test]
    fn bad_parameters_are_named() {
        let f = frame(&[]);
        for (cfg, name) in [
            (Config { max_intensity: f32::NAN, ..Config::default() }, "max_intensity"),
            (Config { max_range_m: 0.1, ..Config::default() }, "max_range_m"),
            (Config { window: 0, ..Config::default() }, "window"),
            (Config { min_support: 21, ..Config::default() }, "min_support"),
            (Config { probability: 0.2, ..Config::default() }, "probability"),
            (Config { max_faint_share: 0.0, ..Config::default() }, "max_faint_share"),
        ] {
            let e = detect(&f, &cfg).unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
        }
    }
}
