//! Glass detectors: one folder per method behind one interface.
//!
//! - [`Detection`]: the per-point result every detector returns (labels in the [`Label`]
//!   taxonomy, glass probability, corrected and raw range, corrected x / y / z, reconstructed flag).
//! - [`Detector`]: `detect(frame, pose)`; a method that keeps state across frames keeps it in
//!   its detector value (`reset` forgets it).
//! - [`METHODS`]: the registry, one line per method: its name (the CLI's `--method`), its module
//!   (`glassrs.detect.<module>` in Python), its default parameters and its constructor from
//!   parameters in their serde (JSON) form.
//!
//! Adding a method: its folder here with a `METHOD` constant, one line in [`METHODS`], its binding
//! file, its Python module and its docs page.
//!
//! [`Label`]: crate::labels::Label

pub mod confidence;
pub mod dual_return;
pub mod faint_echo;
pub mod fusion;
pub mod intensity_structure;
pub mod ring_variance;

use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::labels::Label;

/// Per-point result of a detector on one frame (layer 0 of the frame): every array holds
/// `rings × columns` values, row-major, ring 0 lowest.
#[derive(Debug, Clone, Default)]
pub struct Detection {
    pub rings: usize,
    pub columns: usize,
    /// [`crate::labels::Label`] ids.
    pub labels: Vec<u8>,
    /// Probability that the beam met glass (on the pane or through it).
    pub glass_prob: Vec<f32>,
    /// Corrected range, m: on the pane for reconstructed beams, else the raw range (NaN no return).
    pub range: Vec<f32>,
    /// Range as measured, m.
    pub raw_range: Vec<f32>,
    /// Corrected coordinates in the sensor frame, m.
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    /// Whether the range was moved onto the pane.
    pub reconstructed: Vec<bool>,
}

impl Detection {
    /// The frame as measured (layer 0), with no glass in it: every return OPAQUE, no return NONE,
    /// probability 0, ranges and points raw — where a cue starts before it marks what it sees.
    pub fn unlabelled(frame: &Frame) -> Detection {
        let n = frame.layer_len();
        Detection {
            rings: frame.rings,
            columns: frame.columns,
            labels: frame.range[..n]
                .iter()
                .map(|r| if r.is_nan() { Label::None as u8 } else { Label::Opaque as u8 })
                .collect(),
            glass_prob: vec![0.0; n],
            range: frame.range[..n].to_vec(),
            raw_range: frame.range[..n].to_vec(),
            x: frame.x[..n].to_vec(),
            y: frame.y[..n].to_vec(),
            z: frame.z[..n].to_vec(),
            reconstructed: vec![false; n],
        }
    }
}

/// A glass detector.
pub trait Detector: Send + Sync {
    /// The registry name of its method.
    fn name(&self) -> &'static str;
    /// Detect glass in one frame; `pose` (sensor → world) where the method uses it.
    fn detect(&mut self, frame: &Frame, pose: Option<&Pose>) -> Result<Detection>;
    /// Forget the state kept across frames (none for single-frame methods).
    fn reset(&mut self) {}
}

/// One entry of the registry.
pub struct Method {
    /// The name `--method` takes.
    pub name: &'static str,
    /// The Python module of the method: `glassrs.detect.<module>`.
    pub module: &'static str,
    /// One line on what it does.
    pub summary: &'static str,
    /// Its default parameters, in their serde form.
    pub defaults: fn() -> serde_json::Value,
    /// A detector from parameters in their serde form (missing keys take the defaults, unknown
    /// keys are an error).
    pub build: fn(&serde_json::Value) -> Result<Box<dyn Detector>>,
}

/// Every method, one line each.
pub const METHODS: &[Method] = &[
    ring_variance::METHOD,
    intensity_structure::METHOD,
    confidence::detector::METHOD,
    dual_return::METHOD,
    faint_echo::METHOD,
    crate::stream::METHOD,
];

/// The registry entry of `name`.
pub fn method(name: &str) -> Result<&'static Method> {
    METHODS.iter().find(|m| m.name == name).ok_or_else(|| {
        let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
        Error::input("method", format!("one of {names:?}"), format!("{name:?}"))
    })
}

/// Parameters of type `T` from their serde form, validated by `check`.
pub fn parse_config<T: serde::de::DeserializeOwned>(
    method: &str,
    value: &serde_json::Value,
    check: impl FnOnce(&T) -> Result<()>,
) -> Result<T> {
    let cfg: T = serde_json::from_value(value.clone())
        .map_err(|e| Error::input(&format!("{method} config"), "known parameter names and types", e))?;
    check(&cfg)?;
    Ok(cfg)
}
