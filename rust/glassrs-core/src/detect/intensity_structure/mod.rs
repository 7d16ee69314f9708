//! The 3-D intensity + local-structure glass detector with reconstruction of Ye et al. 2023
//! ("LiDAR-based 3-D glass detection and reconstruction in indoor environment"), for VLP-16 and
//! RS-16 frames.
//!
//! Its cue is the glass surface itself: near normal incidence glass returns a bright specular
//! peak that falls off within a few degrees. Per frame:
//! 1. [`candidates`] (Algorithm 1): returns nearer than DistanceThreshold and brighter than
//!    IntensityThreshold, weaker ones suppressed inside the RangeThreshold cone of a stronger one;
//!    per survivor the plane G with its normal along the beam (T of Eq. 1–4, refined by a fit to
//!    the specular disc unless `refine_plane` is off), the cylinder sub-cloud (R, H), the intensity
//!    matrix on G (maximum per cell), its gradient and divergence; DivThreshold.
//! 2. [`structure`] (Algorithm 2): sector histogram with the horizontal-peak rule, dispersion,
//!    pitch angles λ1 / λ2, sub-cloud scale.
//! 3. [`reconstruct`]: the pane's boundaries on G (±x′, then ±y′, common part); beams inside move
//!    onto G with Eq. 5 (BEHIND_GLASS, reconstructed, raw range kept), returns on G are GLASS.
//! 4. [`planes`] (with poses): frameless planes kept in the world, joined by quadratic Bézier
//!    curves (Eq. 6) in a tree; beams crossing a curve are moved onto it.
//!
//! Neighbourhoods come from the ring × column layout ([`crate::geometry::neighbourhood`]).

pub mod candidates;
pub mod config;
pub mod planes;
pub mod reconstruct;
pub mod structure;

pub use config::Config;

use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::geometry::neighbourhood::Columns;
use crate::labels::Label;

use candidates::{Candidate, Scratch};
use planes::{PlaneStore, StoredPlane};
use reconstruct::{Outputs, Region};
use structure::Features;

/// What became of a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Failed DivThreshold.
    Divergence,
    /// Failed a local-structure requirement.
    Structure,
    /// Its region on G failed the pane test ([`Config::min_pane_share`]).
    Region,
    /// Accepted as glass.
    Glass,
}

/// One candidate that survived the cone suppression, with its features and fate.
#[derive(Debug, Clone, Copy)]
pub struct PeakInfo {
    pub ring: usize,
    pub column: usize,
    pub intensity: f64,
    pub range_m: f64,
    pub divergence: f64,
    pub features: Features,
    pub stage: Stage,
}

/// A detected glass plane of one frame (sensor frame).
#[derive(Debug, Clone, Copy)]
pub struct GlassPlane {
    /// Ring and column of its peak point.
    pub ring: usize,
    pub column: usize,
    /// The plane frame G (origin, X′, Y′, Z′ = −n), sensor frame.
    pub frame: crate::geometry::PlaneFrame,
    /// Its region on G and boundaries.
    pub region: Region,
    pub divergence: f64,
    pub features: Features,
}

/// Result of the detector on one frame: the common fields and the method's own.
#[derive(Debug, Clone)]
pub struct Output {
    pub detection: crate::detect::Detection,
    /// Returns that passed DistanceThreshold and IntensityThreshold.
    pub candidates: usize,
    /// Candidates after the cone suppression, with their features.
    pub peaks: Vec<PeakInfo>,
    /// Accepted planes.
    pub planes: Vec<GlassPlane>,
    /// Beams moved onto stored curves (multi-frame).
    pub curve_reconstructed: usize,
}

/// The detector; keeps the planes and curves of frames with poses.
#[derive(Debug, Clone, Default)]
pub struct IntensityStructure {
    pub config: Config,
    pub store: PlaneStore,
    frames_seen: u64,
    scratch_cands: Vec<Candidate>,
}

impl IntensityStructure {
    /// A detector with validated parameters.
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        Ok(IntensityStructure { config, ..Default::default() })
    }

    /// Detect glass in one frame (layer 0); with a pose (sensor → world) frameless planes are
    /// kept and joined across frames.
    pub fn detect_frame(&mut self, frame: &Frame, pose: Option<&Pose>) -> Result<Output> {
        frame.validate()?;
        if frame.columns == 0 {
            return Err(Error::input("frame", "at least one column", 0));
        }
        let pose = pose.or(frame.pose.as_ref());
        let cfg = &self.config;
        let n = frame.layer_len();
        let mut labels = vec![Label::None as u8; n];
        for (l, r) in labels.iter_mut().zip(&frame.range[..n]) {
            if r.is_finite() {
                *l = Label::Opaque as u8;
            }
        }
        let mut prob = vec![0.0f32; n];
        let mut range = frame.range[..n].to_vec();
        let raw = range.clone();
        let (mut x, mut y, mut z) = (frame.x[..n].to_vec(), frame.y[..n].to_vec(), frame.z[..n].to_vec());
        let mut rec = vec![false; n];
        let cols = Columns::new(&frame.azimuth_deg);
        let mut cands = std::mem::take(&mut self.scratch_cands);
        let found = candidates::select(frame, cfg, &mut cands);
        let mut scratch = Scratch::for_frame(frame);
        let mut hist = Vec::new();
        let mut peaks = Vec::with_capacity(cands.len());
        let mut planes = Vec::new();
        let mut out = Outputs {
            labels: &mut labels,
            prob: &mut prob,
            range: &mut range,
            x: &mut x,
            y: &mut y,
            z: &mut z,
            reconstructed: &mut rec,
        };
        for c in &cands {
            let Some(c) = candidates::recentred(frame, &cols, c, cfg) else { continue };
            // DivThreshold first, from the few cells the divergence needs: most candidates stop here
            if cfg.use_intensity {
                if let Some(div) = candidates::divergence(frame, &cols, &c, cfg, &mut scratch) {
                    if div < cfg.div_threshold {
                        peaks.push(PeakInfo {
                            ring: c.ring,
                            column: c.column,
                            intensity: c.intensity,
                            range_m: c.range,
                            divergence: div,
                            features: Features::unknown(),
                            stage: Stage::Divergence,
                        });
                        continue;
                    }
                }
            }
            let Some(pk) = candidates::evaluate_at(frame, &cols, &c, cfg, &mut scratch) else { continue };
            // the structure is only looked at past DivThreshold (NaN features otherwise)
            let div_fails = cfg.use_intensity && pk.divergence < cfg.div_threshold;
            let feat = if div_fails {
                Features::unknown()
            } else {
                structure::features(&pk, &frame.intensity, cfg, &mut hist)
            };
            let stage = if div_fails {
                Stage::Divergence
            } else if cfg.use_structure && !structure::passes(&feat, cfg) {
                Stage::Structure
            } else {
                Stage::Glass
            };
            let c = &pk.cand;
            peaks.push(PeakInfo {
                ring: c.ring,
                column: c.column,
                intensity: c.intensity,
                range_m: c.range,
                divergence: pk.divergence,
                features: feat,
                stage,
            });
            if stage != Stage::Glass {
                continue;
            }
            let region = reconstruct::reconstruct(frame, &cols, &pk, &feat, cfg, &mut out);
            if region.rejected {
                if let Some(last) = peaks.last_mut() {
                    last.stage = Stage::Region;
                }
                continue;
            }
            planes.push(GlassPlane {
                ring: c.ring,
                column: c.column,
                frame: pk.frame,
                region,
                divergence: pk.divergence,
                features: feat,
            });
        }
        self.scratch_cands = cands;
        let mut curve_reconstructed = 0;
        if let Some(pose) = pose {
            for p in &planes {
                let w = p.frame.transformed(pose);
                let za = w.origin.z + p.region.y_min * w.y.z;
                let zb = w.origin.z + p.region.y_max * w.y.z;
                self.store.add(
                    StoredPlane {
                        frame: w,
                        z_min: za.min(zb),
                        z_max: za.max(zb),
                        x_min: p.region.x_min,
                        x_max: p.region.x_max,
                        frame_index: self.frames_seen,
                        parent: None,
                    },
                    !p.region.framed(),
                    &self.config,
                );
            }
            curve_reconstructed = self.store.reconstruct(frame, pose, &self.config, &mut out);
        }
        self.frames_seen += 1;
        Ok(Output {
            detection: crate::detect::Detection {
                rings: frame.rings,
                columns: frame.columns,
                labels,
                glass_prob: prob,
                range,
                raw_range: raw,
                x,
                y,
                z,
                reconstructed: rec,
            },
            candidates: found,
            peaks,
            planes,
            curve_reconstructed,
        })
    }

    /// Forget the planes and curves.
    pub fn clear(&mut self) {
        self.store.clear();
        self.frames_seen = 0;
    }
}

impl crate::detect::Detector for IntensityStructure {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(&mut self, frame: &Frame, pose: Option<&Pose>) -> Result<crate::detect::Detection> {
        self.detect_frame(frame, pose).map(|o| o.detection)
    }

    fn reset(&mut self) {
        self.clear();
    }
}

/// The registry entry of the detector.
pub const METHOD: crate::detect::Method = crate::detect::Method {
    name: "structure",
    module: "intensity_structure",
    summary: "intensity + local-structure detector (Ye et al. 2023): specular peaks, divergence, sector/pitch features, pane reconstruction, Bézier curves across frames",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config = crate::detect::parse_config("structure", v, Config::validate)?;
        Ok(Box::new(IntensityStructure::new(config)?))
    },
};

/// Thresholds set from labelled frames.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The config with `intensity_threshold` and `div_threshold` set.
    pub config: Config,
    /// Peak intensities of the glass (the brightest GLASS return nearer than DistanceThreshold,
    /// per frame that has one) and the intensities of the other returns nearer than it.
    pub glass_peaks: Vec<f64>,
    pub other_near: usize,
    /// Divergences of the glass and of the other candidates under the new intensity threshold.
    pub glass_div: Vec<f64>,
    pub other_div: Vec<f64>,
}

/// Set IntensityThreshold and DivThreshold from frames with per-point labels (`rings × columns`
/// each, [`Label`] ids; GLASS marks returns from the pane). IntensityThreshold: just below the
/// `1 − quantile` … of the frames' glass peaks: the largest value that keeps 95 % of the peaks;
/// DivThreshold: the split of the candidates' divergences (glass vs other) that maximises
/// TPR − FPR, set to the lowest glass divergence on that side.
pub fn calibrate(frames: &[&Frame], labels: &[&[u8]], cfg: &Config) -> Result<Calibration> {
    if frames.len() != labels.len() {
        return Err(Error::input("labels", format!("{} arrays (one per frame)", frames.len()), labels.len()));
    }
    if frames.is_empty() {
        return Err(Error::input("frames", "at least one labelled frame", 0));
    }
    cfg.validate()?;
    let mut glass_peaks = Vec::new();
    let mut other_near = 0usize;
    for (f, l) in frames.iter().zip(labels) {
        f.validate()?;
        if l.len() != f.layer_len() {
            return Err(Error::input(
                "labels",
                format!("{} values (rings × columns)", f.layer_len()),
                l.len(),
            ));
        }
        let mut best = f64::NEG_INFINITY;
        for i in 0..f.layer_len() {
            let r = f.range[i];
            if !(r.is_finite() && (r as f64) < cfg.distance_threshold_m) {
                continue;
            }
            if l[i] == Label::Glass as u8 {
                best = best.max(f.intensity[i] as f64);
            } else {
                other_near += 1;
            }
        }
        if best.is_finite() {
            glass_peaks.push(best);
        }
    }
    if glass_peaks.is_empty() {
        return Err(Error::input(
            "labels",
            "GLASS returns nearer than distance_threshold_m in some frame",
            "none",
        ));
    }
    let mut sorted = glass_peaks.clone();
    sorted.sort_by(f64::total_cmp);
    let q = sorted[((0.05 * sorted.len() as f64).floor() as usize).min(sorted.len() - 1)];
    let mut config = cfg.clone();
    config.intensity_threshold = (q - 1.0).max(0.0);
    // divergences of the candidates under that threshold
    let (mut glass_div, mut other_div) = (Vec::new(), Vec::new());
    let mut cands = Vec::new();
    let mut s = Scratch::default();
    for (f, l) in frames.iter().zip(labels) {
        let cols = Columns::new(&f.azimuth_deg);
        candidates::select(f, &config, &mut cands);
        for c in &cands {
            if let Some(pk) = candidates::evaluate(f, &cols, c, &config, &mut s) {
                if l[c.index] == Label::Glass as u8 {
                    glass_div.push(pk.divergence);
                } else {
                    other_div.push(pk.divergence);
                }
            }
        }
    }
    if !glass_div.is_empty() {
        let mut all: Vec<f64> = glass_div.iter().chain(other_div.iter()).copied().collect();
        all.sort_by(f64::total_cmp);
        let (ng, no) = (glass_div.len() as f64, other_div.len().max(1) as f64);
        let mut best = (f64::NEG_INFINITY, config.div_threshold);
        for &t in &all {
            let tpr = glass_div.iter().filter(|&&d| d >= t).count() as f64 / ng;
            let fpr = other_div.iter().filter(|&&d| d >= t).count() as f64 / no;
            if tpr - fpr > best.0 {
                best = (tpr - fpr, t);
            }
        }
        config.div_threshold = best.1;
    }
    Ok(Calibration { config, glass_peaks, other_near, glass_div, other_div })
}
