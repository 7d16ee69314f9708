//! The filter's parameters: one definition, read through serde by the bindings and Python.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kernels::rolling::{Edge, Window};

/// Edge handling of a frame: decided from the frame, or forced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeMode {
    /// Wrap for full rotations, truncate otherwise.
    Auto,
    /// Always cut at the ring's ends.
    Truncate,
    /// Always a closed ring.
    Wrap,
}

/// Whether filter 2 uses intensity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IntensityMode {
    /// Use it unless every return of the frame has the same intensity (no intensity channel).
    Auto,
    /// Always use it.
    Use,
    /// Range-only filter 2.
    Ignore,
}

/// How through-glass ranges are corrected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Correction {
    /// Each point moved along its beam onto the straight segment between the span's ends.
    Beam,
    /// The paper's Eq. 6: ranges interpolated linearly by sample count between the ends.
    Index,
}

/// Parameters of the filter (serde: the names of the fields, `#[serde(default)]`, unknown names
/// rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Samples before the centre of the σ window (H).
    pub before: usize,
    /// Samples after the centre (J).
    pub after: usize,
    /// Fewest returns in a window for a σ (else no candidate).
    pub min_count: usize,
    /// σ threshold Trh in metres (Eq. 3; see [`calibrate`](super::calibrate)).
    pub threshold_m: f64,
    /// Edge handling.
    pub edge: EdgeMode,
    /// Range jump of a span end: more than `jump_abs_m + jump_rel · r` (r the nearer range).
    pub jump_abs_m: f64,
    /// Relative part of the range jump.
    pub jump_rel: f64,
    /// Intensity must fall (rise) by more than this at a span start (end).
    pub intensity_step: f64,
    /// The span's median intensity times this must stay below the intensity around it (≥ 1).
    pub intensity_ratio: f64,
    /// A span whose surroundings are at least this many times brighter than it (median
    /// intensities) is accepted without the σ evidence: a beam through glass loses the round-trip
    /// transmittance T² of the pane (0 disables this rule; else > 1).
    pub transmission_ratio: f64,
    /// Intensity use in filter 2.
    pub intensity: IntensityMode,
    /// Share of candidates among a span's interior points for the span to be accepted.
    pub min_candidate_fraction: f64,
    /// Judge every return of an accepted span through glass (else only its candidates).
    pub whole_span: bool,
    /// Correction mode.
    pub correction: Correction,
    /// Below the lowest through-glass return of a column, a return whose horizontal distance lies
    /// more than this beyond the pane's met the floor (or an object) behind the same pane, m
    /// (≈ 2σ of the range noise).
    pub column_margin_m: f64,
    /// Open span starts kept per ring: a rise opens a start, a fall tries to close the open ones;
    /// beyond this many the oldest is dropped (a pane's span rarely holds more rises than this).
    pub max_open_starts: usize,
    /// Later falls tried as the end of an accepted span (objects seen through a pane make falls
    /// and rises inside it; the longest span that passes is taken).
    pub max_extensions: usize,
    /// Share of a span's returns that must lie behind the line through its ends (by more than
    /// half the jump threshold): what is seen through a pane lies behind it.
    pub min_behind_fraction: f64,
    /// A run of this many consecutive returns on (or before) the line through a span's ends
    /// rejects the span: a surface on that line is a wall between two panes (a window's worth).
    pub front_run: usize,
    /// Spans accepted on intensity alone, lying mostly on horizontal surfaces or extended are
    /// kept only where spans of other rings on vertical surfaces cover this share of their
    /// columns (a pane is vertical and shows on several rings).
    pub floor_support: f64,
    /// Other rings whose spans must cover a column for it to give that support; frames of at most
    /// this many rings (2-D scans) are exempt.
    pub min_support_rings: usize,
    /// Fewest rings with a corrected return in a column for the column's median pane distance (a
    /// pane is vertical: its horizontal distance is the same on every ring).
    pub min_column_rings: usize,
    /// Returns within this height of the frame's floor count as horizontal (so the floor's edge at
    /// the foot of a wall is included), m.
    pub floor_band_m: f64,
    /// Largest RMS distance of a pane's wall-face returns from their line, m (a few times the
    /// range noise).
    pub wall_rms_m: f64,
    /// Largest mean distance of one side's wall-face returns from the pane's wall line, m (about
    /// twice the range noise: a pane seen directly on one side, or a frame standing out of the
    /// wall, is not the wall face).
    pub wall_gap_m: f64,
    /// Deepest reveal (a pane set back in its opening) considered, m: window and door openings
    /// are a wall's thickness deep.
    pub max_reveal_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            before: 5,
            after: 5,
            min_count: 3,
            threshold_m: 0.02,
            edge: EdgeMode::Auto,
            jump_abs_m: 0.2,
            jump_rel: 0.05,
            intensity_step: 0.0,
            intensity_ratio: 1.0,
            transmission_ratio: 1.5,
            intensity: IntensityMode::Auto,
            min_candidate_fraction: 0.5,
            whole_span: true,
            correction: Correction::Beam,
            column_margin_m: 0.05,
            max_open_starts: 16,
            max_extensions: 24,
            min_behind_fraction: 0.8,
            front_run: 11,
            floor_support: 0.7,
            min_support_rings: 2,
            min_column_rings: 3,
            floor_band_m: 0.05,
            wall_rms_m: 0.015,
            wall_gap_m: 0.01,
            max_reveal_m: 0.3,
        }
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        if !(self.threshold_m.is_finite() && self.threshold_m > 0.0) {
            return Err(Error::input("threshold_m", "a finite value > 0", self.threshold_m));
        }
        if !(self.jump_abs_m.is_finite() && self.jump_abs_m >= 0.0) {
            return Err(Error::input("jump_abs_m", "a finite value ≥ 0", self.jump_abs_m));
        }
        if !(self.jump_rel.is_finite() && self.jump_rel >= 0.0) {
            return Err(Error::input("jump_rel", "a finite value ≥ 0", self.jump_rel));
        }
        if !(self.column_margin_m.is_finite() && self.column_margin_m >= 0.0) {
            return Err(Error::input("column_margin_m", "a finite value ≥ 0", self.column_margin_m));
        }
        if !(self.intensity_step.is_finite() && self.intensity_step >= 0.0) {
            return Err(Error::input("intensity_step", "a finite value ≥ 0", self.intensity_step));
        }
        if !(self.intensity_ratio.is_finite() && self.intensity_ratio >= 1.0) {
            return Err(Error::input("intensity_ratio", "a finite value ≥ 1", self.intensity_ratio));
        }
        if !(self.transmission_ratio.is_finite()
            && (self.transmission_ratio == 0.0 || self.transmission_ratio > 1.0))
        {
            return Err(Error::input(
                "transmission_ratio",
                "0 or a finite value > 1",
                self.transmission_ratio,
            ));
        }
        if !(0.0..=1.0).contains(&self.min_candidate_fraction) {
            return Err(Error::input(
                "min_candidate_fraction",
                "a value in [0, 1]",
                self.min_candidate_fraction,
            ));
        }
        if self.min_count == 0 {
            return Err(Error::input("min_count", "at least 1", 0));
        }
        for (name, v) in [
            ("max_open_starts", self.max_open_starts),
            ("front_run", self.front_run),
            ("min_column_rings", self.min_column_rings),
        ] {
            if v == 0 {
                return Err(Error::input(name, "at least 1", 0));
            }
        }
        for (name, v) in
            [("min_behind_fraction", self.min_behind_fraction), ("floor_support", self.floor_support)]
        {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::input(name, "a value in [0, 1]", v));
            }
        }
        for (name, v) in [
            ("floor_band_m", self.floor_band_m),
            ("wall_rms_m", self.wall_rms_m),
            ("wall_gap_m", self.wall_gap_m),
            ("max_reveal_m", self.max_reveal_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::input(name, "a finite value ≥ 0", v));
            }
        }
        Ok(())
    }

    /// The σ window of filter 1 with the given edge handling.
    pub(super) fn window(&self, edge: Edge) -> Window {
        Window { before: self.before, after: self.after, min_count: self.min_count.max(2), ddof: 0, edge }
    }
}
