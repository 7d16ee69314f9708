//! Parameters of the intensity + local-structure detector. Every threshold is a named field with
//! its default and its unit; the paper's four (Ye et al. 2023, Sec. IV-A) keep the paper's values.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How the intensity matrix combines the returns falling into one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CellStatistic {
    /// The paper's choice: the brightest return of the cell.
    Max,
    /// The mean of the cell's returns: a single speckled return (log-normal receiver noise) no
    /// longer makes a peak of its own, while glass's specular disc stays bright as a whole.
    Mean,
}

/// Parameters (serde: the field names, `#[serde(default)]`, unknown names rejected).
///
/// Intensities are on the sensor's own scale: VLP-16 calibrated reflectivity (100 = white diffuse,
/// 101–255 retro-reflective) or RS-16 intensity (0–255). Both put the specular peak of glass near
/// normal incidence far above any diffuse surface, so the defaults serve both; see
/// [`super::calibrate`] to set `intensity_threshold` and `div_threshold` from labelled frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    // ---- Algorithm 1: candidates and the reflective-intensity filter ----
    /// DistanceThreshold: candidates lie nearer than this, m (paper: 2).
    pub distance_threshold_m: f64,
    /// IntensityThreshold: candidates are brighter than this, sensor intensity units (paper: 80).
    pub intensity_threshold: f64,
    /// RangeThreshold: apex angle of the cone (apex at the sensor) around a brighter candidate in
    /// which weaker candidates are suppressed, degrees (paper: 15).
    pub range_threshold_deg: f64,
    /// DivThreshold: the divergence of the intensity gradient at the peak (sign: positive for a
    /// peak, i.e. the flux of the intensity decrease) must reach this, intensity units per cell²
    /// (paper: 70 on its own, unstated cell size; 50 on the default 0.08 m mean cells keeps
    /// glass's specular peak to 2 m).
    pub div_threshold: f64,
    /// Radius R of the cylinder sub-cloud around a candidate, m.
    pub radius_m: f64,
    /// Height H of the cylinder (along the plane normal, centred on the candidate), m.
    pub height_m: f64,
    /// Cell size of the intensity matrix on the plane G, m.
    pub cell_m: f64,
    /// How a cell of the intensity matrix combines its returns.
    pub cell_statistic: CellStatistic,
    /// Returns of the sub-cloud at least this share of IntensityThreshold and within
    /// `plane_tolerance_m` of G are the bright part (the specular disc of glass).
    pub bright_level: f64,
    /// Fit the plane to the sub-cloud's bright points on G (the specular disc is centred on the
    /// normal's foot) instead of keeping the paper's normal along the candidate's beam.
    pub refine_plane: bool,
    // ---- Algorithm 2: local structure ----
    /// Sectors of the histogram about the candidate (paper: 36 of 10°).
    pub sectors: usize,
    /// The fullest sector of each side (split by the y′ axis) may lie at most this many sectors
    /// from the x′ axis (paper: 1, i.e. sectors 34, 35, 0, 1 and 16–19 of 36).
    pub max_peak_sectors: f64,
    /// Dispersion (variance of the projected distances to the candidate) at least this, m².
    pub min_dispersion_m2: f64,
    /// Dispersion at most this, m².
    pub max_dispersion_m2: f64,
    /// Pitch angles λ1 (elevation) and λ2 (depression) of the sub-cloud's extreme points seen
    /// from the sensor against the plane normal: each at least this, degrees.
    pub min_pitch_deg: f64,
    /// Each of λ1, λ2 at most this, degrees.
    pub max_pitch_deg: f64,
    /// Point-cloud scale: the sub-cloud holds at least this many points.
    pub min_points: usize,
    /// The bright part holds at least this many returns (one speckled return is no disc).
    pub min_bright_points: usize,
    /// Shape of the bright part: the ratio of its spreads σx′ / σy′ is at least this (a pillar or
    /// a frame bar seen head-on is a vertical stripe; glass is a disc or an ellipse). 0 disables.
    pub min_aspect: f64,
    /// Inner radius of the rim of the cylinder, as a share of R.
    pub rim_inner: f64,
    /// At most this share of the beams crossing G in the rim may return from G itself (glass
    /// passes them; a wall or a metal panel, bright near its normal too, does not). 1 disables.
    pub max_rim_share: f64,
    // ---- Reconstruction ----
    /// A return lies on G when its range along the beam is within this of G's, m.
    pub plane_tolerance_m: f64,
    /// Returns on G at least this bright are boundary material (frame, wall); darker ones are
    /// the glass's own diffuse echo, sensor intensity units.
    pub boundary_min_intensity: f64,
    /// Bright returns on G within this angle of the normal are the glass's specular disc, not a
    /// boundary, degrees (the widest visibility angle of glass at short range, ≈ 11.6°).
    pub specular_cone_deg: f64,
    /// Share of the rings between λ2 below and λ1 above the candidate that must be boundary
    /// material for a column to be the left / right boundary.
    pub boundary_coverage: f64,
    /// Boundary search along ±x′ reaches at most this far from the candidate, m.
    pub max_half_width_m: f64,
    /// Boundary search along ±y′ reaches at most this far, m.
    pub max_half_height_m: f64,
    /// A region is a pane when at least this share of its returns passed through G or are the
    /// glass's own (dim) echo on G; the rest (bright surface on G, objects before it) are solid.
    pub min_pane_share: f64,
    /// A return beyond G by less than this is solid (a surface just behind G), not through-glass, m.
    pub min_behind_m: f64,
    // ---- Frameless and curved glass across frames (needs poses) ----
    /// Stored plane origins farther than this from a new one are not joined to it, m.
    pub link_distance_m: f64,
    /// A new plane whose origin lies within this of a stored one is not stored again, m.
    pub merge_distance_m: f64,
    /// Most planes kept (the oldest are dropped first).
    pub max_planes: usize,
    /// Curves are used to reconstruct beams up to this range, m.
    pub curve_range_m: f64,
    // ---- Ablations (Ye et al. 2023, Table II) ----
    /// Use the reflective-intensity feature (IntensityThreshold and DivThreshold). Without it
    /// every return nearer than DistanceThreshold is a candidate, nearest first.
    pub use_intensity: bool,
    /// Use the local-structure feature (Algorithm 2).
    pub use_structure: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            distance_threshold_m: 2.0,
            intensity_threshold: 80.0,
            range_threshold_deg: 15.0,
            div_threshold: 50.0,
            radius_m: 0.3,
            height_m: 0.2,
            cell_m: 0.08,
            cell_statistic: CellStatistic::Mean,
            bright_level: 0.5,
            refine_plane: true,
            sectors: 36,
            max_peak_sectors: 1.0,
            min_dispersion_m2: 0.0005,
            max_dispersion_m2: 0.02,
            min_pitch_deg: 1.0,
            max_pitch_deg: 20.0,
            min_points: 12,
            min_bright_points: 6,
            min_aspect: 0.45,
            rim_inner: 0.7,
            max_rim_share: 0.7,
            plane_tolerance_m: 0.05,
            boundary_min_intensity: 3.0,
            specular_cone_deg: 12.0,
            boundary_coverage: 0.6,
            max_half_width_m: 2.5,
            max_half_height_m: 2.0,
            min_pane_share: 0.6,
            min_behind_m: 0.2,
            link_distance_m: 1.0,
            merge_distance_m: 0.05,
            max_planes: 4096,
            curve_range_m: 4.0,
            use_intensity: true,
            use_structure: true,
        }
    }
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::input(name, "a finite value > 0", v))
    }
}

fn non_negative(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::input(name, "a finite value ≥ 0", v))
    }
}

impl Config {
    /// Check every parameter.
    pub fn validate(&self) -> Result<()> {
        positive("distance_threshold_m", self.distance_threshold_m)?;
        non_negative("intensity_threshold", self.intensity_threshold)?;
        if !(self.range_threshold_deg.is_finite() && (0.0..180.0).contains(&self.range_threshold_deg)) {
            return Err(Error::input("range_threshold_deg", "a value in [0, 180)", self.range_threshold_deg));
        }
        if !self.div_threshold.is_finite() {
            return Err(Error::input("div_threshold", "a finite value", self.div_threshold));
        }
        positive("radius_m", self.radius_m)?;
        positive("height_m", self.height_m)?;
        positive("cell_m", self.cell_m)?;
        if self.radius_m / self.cell_m > 200.0 {
            return Err(Error::input(
                "cell_m",
                format!("at least radius_m / 200 = {}", self.radius_m / 200.0),
                self.cell_m,
            ));
        }
        if !(self.bright_level.is_finite() && self.bright_level > 0.0) {
            return Err(Error::input("bright_level", "a finite value > 0", self.bright_level));
        }
        non_negative("min_aspect", self.min_aspect)?;
        if !(0.0..1.0).contains(&self.rim_inner) {
            return Err(Error::input("rim_inner", "a value in [0, 1)", self.rim_inner));
        }
        if !(0.0..=1.0).contains(&self.max_rim_share) {
            return Err(Error::input("max_rim_share", "a value in [0, 1]", self.max_rim_share));
        }
        if !(4..=360).contains(&self.sectors) {
            return Err(Error::input("sectors", "4 … 360", self.sectors));
        }
        non_negative("max_peak_sectors", self.max_peak_sectors)?;
        non_negative("min_dispersion_m2", self.min_dispersion_m2)?;
        non_negative("max_dispersion_m2", self.max_dispersion_m2)?;
        if self.max_dispersion_m2 < self.min_dispersion_m2 {
            return Err(Error::input(
                "max_dispersion_m2",
                format!("≥ min_dispersion_m2 = {}", self.min_dispersion_m2),
                self.max_dispersion_m2,
            ));
        }
        non_negative("min_pitch_deg", self.min_pitch_deg)?;
        positive("max_pitch_deg", self.max_pitch_deg)?;
        if self.max_pitch_deg < self.min_pitch_deg || self.max_pitch_deg >= 90.0 {
            return Err(Error::input(
                "max_pitch_deg",
                format!("in [min_pitch_deg = {}, 90)", self.min_pitch_deg),
                self.max_pitch_deg,
            ));
        }
        positive("plane_tolerance_m", self.plane_tolerance_m)?;
        non_negative("boundary_min_intensity", self.boundary_min_intensity)?;
        if !(self.specular_cone_deg.is_finite() && (0.0..90.0).contains(&self.specular_cone_deg)) {
            return Err(Error::input("specular_cone_deg", "a value in [0, 90)", self.specular_cone_deg));
        }
        if !(self.boundary_coverage > 0.0 && self.boundary_coverage <= 1.0) {
            return Err(Error::input("boundary_coverage", "a value in (0, 1]", self.boundary_coverage));
        }
        positive("max_half_width_m", self.max_half_width_m)?;
        positive("max_half_height_m", self.max_half_height_m)?;
        non_negative("min_behind_m", self.min_behind_m)?;
        if !(0.0..=1.0).contains(&self.min_pane_share) {
            return Err(Error::input("min_pane_share", "a value in [0, 1]", self.min_pane_share));
        }
        positive("link_distance_m", self.link_distance_m)?;
        non_negative("merge_distance_m", self.merge_distance_m)?;
        positive("curve_range_m", self.curve_range_m)?;
        if self.max_planes == 0 {
            return Err(Error::input("max_planes", "at least 1", 0));
        }
        Ok(())
    }
}
