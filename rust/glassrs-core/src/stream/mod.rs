//! The per-frame pipeline: every cue, their fusion, the persistent glass map and the occupancy
//! grid, one frame at a time at sensor rate.
//!
//! Per frame: each cue detector (by registry name, [`crate::detect::METHODS`]) runs on the frame;
//! with a pose, the glass map labels the beams that cross a known pane (the `map` cue); the cues are
//! fused ([`crate::detect::fusion`]); the map learns from the fused result (pane points add
//! evidence, crossings no single-frame cue confirmed take it away); the occupancy grid integrates
//! the corrected points of a height band around the sensor (one ray per column, the nearest point
//! of the band), so beams that passed through glass end on the pane and mark it occupied.
//! Without a pose the frame is labelled by its own cues only and the maps are left as they are.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::detect::fusion::{self, Fused};
use crate::detect::{self, Detection, Detector};
use crate::error::{Error, Result};
use crate::frame::{Frame, Pose};
use crate::maps::glass_map::{self, GlassMap, MapCue};
use crate::maps::grid::OccupancyGrid;

/// The name of the glass map's cue in the fusion.
pub const MAP_CUE: &str = "map";

/// One cue: a registry method and its parameters (missing keys take the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CueSpec {
    pub method: String,
    #[serde(default = "empty_object")]
    pub params: serde_json::Value,
}

fn empty_object() -> serde_json::Value {
    serde_json::Value::Object(Default::default())
}

/// The occupancy grid of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// Cell size, m.
    pub resolution: f64,
    /// Side of the square mapped area around the first pose, m.
    pub size_m: f64,
    /// Height band around the sensor whose points build the grid, m (relative to the sensor's z).
    pub z_min: f64,
    pub z_max: f64,
    /// Points farther than this are left out, m.
    pub max_range: f64,
}

impl Default for GridConfig {
    fn default() -> Self {
        GridConfig { resolution: 0.05, size_m: 60.0, z_min: -0.3, z_max: 0.3, max_range: 30.0 }
    }
}

/// Parameters of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The single-frame cues.
    pub cues: Vec<CueSpec>,
    /// Keep a glass map (needs poses).
    pub glass_map: bool,
    /// The cues whose evidence teaches the glass map (empty: every single-frame cue); a cue left
    /// out still labels its own frames, but what it alone sees is not kept.
    pub map_learns_from: Vec<String>,
    /// The cues whose panes the glass map follows along their lines past the part seen
    /// ([`glass_map::Config::extend_m`]): those that see the pane itself (not `dual`: a pulse also
    /// splits on a depth edge, and `ring`: its false alarms sit at depth edges). Each a registry
    /// method; those not among the cues add nothing.
    pub map_follows: Vec<String>,
    pub fusion: fusion::Config,
    pub map: glass_map::Config,
    pub grid: GridConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            // every single-frame cue that runs with its defaults (the confidence map's classifier
            // needs a trained model: name it in the cue's params to add it)
            cues: ["ring", "structure", "confmap", "dual", "faint"]
                .iter()
                .filter(|m| detect::method(m).is_ok_and(|m| (m.build)(&empty_object()).is_ok()))
                .map(|m| CueSpec { method: m.to_string(), params: empty_object() })
                .collect(),
            glass_map: true,
            map_learns_from: Vec::new(),
            map_follows: ["structure", "faint", "confmap"].map(String::from).to_vec(),
            fusion: fusion::Config::default(),
            map: glass_map::Config::default(),
            grid: GridConfig::default(),
        }
    }
}

/// What the pipeline made of one frame.
#[derive(Debug, Clone)]
pub struct FrameResult {
    /// The fused detection.
    pub fused: Fused,
    /// Each cue's own detection, in the order of [`Pipeline::cue_names`] (the map's last, when on).
    pub cues: Vec<Detection>,
    /// Seconds spent per stage: each cue, "fusion", "glass_map", "grid".
    pub timings: Vec<(String, f64)>,
    /// Whether the maps were updated (the frame had a pose).
    pub mapped: bool,
}

/// The streaming pipeline.
pub struct Pipeline {
    config: Config,
    detectors: Vec<Box<dyn Detector>>,
    names: Vec<String>,
    glass_map: Option<GlassMap>,
    grid: Option<OccupancyGrid>,
    frames: u64,
}

impl Pipeline {
    /// A pipeline with its cues built from the registry.
    pub fn new(config: Config) -> Result<Pipeline> {
        if config.cues.is_empty() && !config.glass_map {
            return Err(Error::input("cues", "at least one cue (or the glass map)", "none"));
        }
        config.fusion.validate()?;
        config.map.validate()?;
        let g = &config.grid;
        if !(g.resolution > 0.0 && g.size_m > 0.0 && g.size_m / g.resolution <= 20_000.0) {
            return Err(Error::input(
                "grid resolution / size_m",
                "> 0, at most 20000 cells a side",
                format!("{} / {}", g.resolution, g.size_m),
            ));
        }
        if !(g.z_min <= g.z_max && g.max_range > 0.0) {
            return Err(Error::input(
                "grid z band / max_range",
                "z_min ≤ z_max, max_range > 0",
                format!("{g:?}"),
            ));
        }
        let mut detectors = Vec::new();
        let mut names = Vec::new();
        for c in &config.cues {
            if c.method == METHOD.name || c.method == MAP_CUE {
                return Err(Error::input(
                    "cues",
                    "single-frame methods (the glass map is switched by `glass_map`)",
                    format!("{:?}", c.method),
                ));
            }
            if names.contains(&c.method) {
                return Err(Error::input("cues", "each method once", format!("{:?} twice", c.method)));
            }
            let m = detect::method(&c.method)?;
            detectors.push((m.build)(&c.params)?);
            names.push(c.method.clone());
        }
        if let Some(n) = config.map_learns_from.iter().find(|n| !names.contains(n)) {
            return Err(Error::input("map_learns_from", format!("cues among {names:?}"), format!("{n:?}")));
        }
        for n in &config.map_follows {
            detect::method(n)
                .map_err(|_| Error::input("map_follows", "registry methods", format!("{n:?}")))?;
        }
        if config.glass_map {
            names.push(MAP_CUE.to_string());
        }
        Ok(Pipeline { config, detectors, names, glass_map: None, grid: None, frames: 0 })
    }

    /// The cues' names, in the order of [`FrameResult::cues`] and of the fusion's sources.
    pub fn cue_names(&self) -> &[String] {
        &self.names
    }

    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The glass map, once a frame with a pose was seen.
    pub fn glass_map(&self) -> Option<&GlassMap> {
        self.glass_map.as_ref()
    }

    /// The occupancy grid, once a frame with a pose was seen.
    pub fn grid(&self) -> Option<&OccupancyGrid> {
        self.grid.as_ref()
    }

    /// Frames processed.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Forget every cue's state and the maps.
    pub fn reset(&mut self) {
        for d in &mut self.detectors {
            d.reset();
        }
        self.glass_map = None;
        self.grid = None;
        self.frames = 0;
    }

    /// Run one frame; `pose` (sensor → world) overrides the frame's own.
    pub fn process(&mut self, frame: &Frame, pose: Option<&Pose>) -> Result<FrameResult> {
        let pose = pose.copied().or(frame.pose);
        if let Some(p) = &pose {
            let t = p.translation.vector;
            if !(t.iter().all(|v| v.is_finite()) && p.rotation.coords.iter().all(|v| v.is_finite())) {
                return Err(Error::input("pose", "a finite rigid transform", format!("{p:?}")));
            }
        }
        let mut timings = Vec::with_capacity(self.names.len() + 3);
        let mut cues = Vec::with_capacity(self.names.len());
        for (d, name) in self.detectors.iter_mut().zip(&self.names) {
            let t = Instant::now();
            cues.push(d.detect(frame, pose.as_ref())?);
            timings.push((name.clone(), t.elapsed().as_secs_f64()));
        }
        let t = Instant::now();
        let map_cue: Option<MapCue> = match (&pose, self.config.glass_map) {
            (Some(p), true) => {
                let o = p.translation.vector;
                if self.glass_map.is_none() {
                    self.glass_map = Some(GlassMap::new(self.config.map.clone(), o.x, o.y)?);
                }
                self.glass_map.as_ref().map(|m| m.label(frame, p))
            }
            _ => None,
        };
        let map_time = t.elapsed().as_secs_f64();
        if self.config.glass_map {
            let d = match &map_cue {
                Some(c) => c.detection.clone(),
                None => Detection::unlabelled(frame),
            };
            cues.push(d);
        }
        let t = Instant::now();
        let named: Vec<(&str, &Detection)> = self.names.iter().map(|s| s.as_str()).zip(&cues).collect();
        let fused = fusion::fuse(&named, &self.config.fusion)?;
        timings.push(("fusion".into(), t.elapsed().as_secs_f64()));
        let mut mapped = false;
        if let Some(p) = &pose {
            let t = Instant::now();
            if let Some(map) = self.glass_map.as_mut() {
                // glass the single-frame cues see on their own: their fused evidence alone passes
                // the threshold (the map's labels never confirm the map)
                let singles = self.detectors.len();
                let teaches = |n: &String| {
                    self.config.map_learns_from.is_empty() || self.config.map_learns_from.contains(n)
                };
                let follows = |n: &String| teaches(n) && self.config.map_follows.contains(n);
                let thr = self.config.fusion.threshold;
                // per point: whether the fused evidence of the cues `by` names passes the threshold
                let seen_by = |by: &dyn Fn(&String) -> bool| -> Vec<bool> {
                    let weights: Vec<f32> = self.names[..singles]
                        .iter()
                        .map(|n| if by(n) { self.config.fusion.weight(n) } else { 0.0 })
                        .collect();
                    (0..fused.detection.labels.len())
                        .map(|i| {
                            let keep = cues[..singles]
                                .iter()
                                .zip(&weights)
                                .fold(1.0f32, |k, (d, &w)| k * (1.0 - fusion::evidence(w, d, i)));
                            1.0 - keep > thr
                        })
                        .collect()
                };
                let cue_glass = seen_by(&teaches);
                let follow_glass = seen_by(&follows);
                map.observe(&fused.detection, p, map_cue.as_ref(), &cue_glass, &follow_glass);
            }
            timings.push(("glass_map".into(), map_time + t.elapsed().as_secs_f64()));
            let t = Instant::now();
            let g = &self.config.grid;
            let o = p.translation.vector;
            if self.grid.is_none() {
                let side = (g.size_m / g.resolution).ceil() as usize;
                let half = side as f64 * g.resolution / 2.0;
                self.grid = Some(OccupancyGrid::new(g.resolution, o.x - half, o.y - half, side, side)?);
            }
            if let Some(grid) = self.grid.as_mut() {
                let d = &fused.detection;
                grid.integrate_planar(
                    &d.x,
                    &d.y,
                    &d.z,
                    d.columns,
                    p,
                    o.z + g.z_min,
                    o.z + g.z_max,
                    g.max_range,
                )?;
            }
            timings.push(("grid".into(), t.elapsed().as_secs_f64()));
            mapped = true;
        }
        self.frames += 1;
        Ok(FrameResult { fused, cues, timings, mapped })
    }
}

impl Detector for Pipeline {
    fn name(&self) -> &'static str {
        METHOD.name
    }

    fn detect(&mut self, frame: &Frame, pose: Option<&Pose>) -> Result<Detection> {
        Ok(self.process(frame, pose)?.fused.detection)
    }

    fn reset(&mut self) {
        Pipeline::reset(self);
    }
}

/// The registry entry of the fused pipeline (every cue, the glass map, the grid).
pub const METHOD: detect::Method = detect::Method {
    name: "fused",
    module: "fused",
    summary: "every cue fused, with the persistent glass map of panes seen before (needs poses for the map)",
    defaults: || serde_json::to_value(Config::default()).unwrap_or_default(),
    build: |v| {
        let config: Config = detect::parse_config("fused", v, |_: &Config| Ok(()))?;
        Ok(Box::new(Pipeline::new(config)?))
    },
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::labels::Label;
    use crate::sim::trajectory::Trajectory;
    use crate::sim::{lidar, scenes, GlassPhysics, LidarModel};

    #[test]
    fn unknown_cues_and_empty_pipelines_are_named() {
        let bad = Config {
            cues: vec![CueSpec { method: "nope".into(), params: empty_object() }],
            ..Config::default()
        };
        assert!(Pipeline::new(bad).err().unwrap().to_string().contains("method"));
        let none = Config { cues: vec![], glass_map: false, ..Config::default() };
        assert!(Pipeline::new(none).err().unwrap().to_string().contains("cues"));
        let twice = Config {
            cues: vec![
                CueSpec { method: "ring".into(), params: empty_object() },
                CueSpec { method: "ring".into(), params: empty_object() },
            ],
            ..Config::default()
        };
        assert!(Pipeline::new(twice).err().unwrap().to_string().contains("twice"));
    }

    #[test]
    fn fused_labels_follow_the_simulators_truth() {
        // the paper's office experiment: a VLP-16 driving past a glass wall
        let scene = scenes::builtin("office_glass_wall").unwrap();
        let model = LidarModel::vlp16();
        let traj = Trajectory::for_scene(&scene, 6, model.rotation_hz, 0.0).unwrap();
        let (frames, truth) =
            lidar::simulate(&scene, &model, &GlassPhysics::default(), &traj.poses, &traj.timestamps, 3)
                .unwrap();
        let mut p = Pipeline::new(Config::default()).unwrap();
        let (mut hit, mut glass, mut false_alarm, mut other) = (0usize, 0usize, 0usize, 0usize);
        let n = truth.rings * truth.columns;
        for (k, f) in frames.iter().enumerate() {
            let r = p.process(f, Some(&traj.poses[k])).unwrap();
            assert!(r.mapped);
            for (i, &t) in truth.labels[k * n..(k + 1) * n].iter().enumerate() {
                let l = r.fused.detection.labels[i];
                let says = l == Label::BehindGlass as u8 || l == Label::Glass as u8;
                if t == Label::BehindGlass as u8 {
                    glass += 1;
                    hit += says as usize;
                } else if t == Label::Opaque as u8 {
                    other += 1;
                    false_alarm += says as usize;
                }
            }
        }
        assert!(glass > 1000 && other > 10_000);
        let (det, fa) = (hit as f64 / glass as f64, false_alarm as f64 / other as f64);
        assert!(det > 0.95, "detected {det}");
        assert!(fa < 0.01, "false alarms {fa}");
        assert!(p.glass_map().unwrap().panes().iter().any(|pane| pane.cells >= 10));
    }
}
