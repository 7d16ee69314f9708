//! Spinning 16-line LiDARs (VLP-16, RS-16): beam geometry, firing timing, return modes, and the
//! simulation of frames with per-point ground truth.

use rayon::prelude::*;

use super::beam::{BeamContext, BeamResult, Echo};
use super::physics::{GlassPhysics, SensorModel};
use super::raycast::{Candidates, Span, Tracer};
use super::rng::FrameStreams;
use super::scene::Scene;
use crate::error::{Error, Result};
use crate::frame::{return_type, Frame, Pose};
use crate::labels::Label;

/// Which echoes a sensor reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReturnMode {
    /// The strongest echo (VLP-16 0x37).
    Strongest,
    /// The last echo (VLP-16 0x38).
    Last,
    /// Both: layer 0 strongest, layer 1 last (or second strongest when they coincide) (0x39).
    Dual,
}

impl ReturnMode {
    /// Parse "strongest" / "last" / "dual" (case-insensitive).
    pub fn parse(s: &str) -> Result<ReturnMode> {
        match s.to_ascii_lowercase().as_str() {
            "strongest" => Ok(ReturnMode::Strongest),
            "last" => Ok(ReturnMode::Last),
            "dual" => Ok(ReturnMode::Dual),
            _ => Err(Error::input("return_mode", "\"strongest\", \"last\" or \"dual\"", format!("{s:?}"))),
        }
    }
}

/// A spinning multi-beam LiDAR.
#[derive(Debug, Clone, PartialEq)]
pub struct LidarModel {
    /// "VLP-16" or "RS-16" (or a custom name).
    pub name: String,
    /// Per ring (ascending): elevation, degrees.
    pub elevation_deg: Vec<f64>,
    /// Per ring: position of its laser in the firing sequence (time offset = slot·`laser_dt_s`).
    pub fire_slot: Vec<usize>,
    /// Time between two lasers of one firing sequence, s (VLP-16 2.304 µs, RS-16 3 µs).
    pub laser_dt_s: f64,
    /// Period of one firing sequence = one column, s (VLP-16 55.296 µs; RS-16 1/18000 s).
    pub firing_period_s: f64,
    /// Rotation rate, Hz (10 Hz → 0.2° columns).
    pub rotation_hz: f64,
    /// Sense of rotation seen from above: true = clockwise (both sensors), so the ROS azimuth
    /// (counter-clockwise from +x) decreases from column to column.
    pub clockwise: bool,
    /// Receiver model: noise, detection, intensity scale, range window.
    pub sensor: SensorModel,
    pub return_mode: ReturnMode,
    /// A scanner with a limited field of view: (ROS azimuth of the first column, degrees;
    /// number of columns). None = a full rotation starting at azimuth 0.
    pub field_of_view: Option<(f64, usize)>,
}

impl LidarModel {
    /// Velodyne VLP-16: elevations −15…+15° by 2°; laser ids interleaved by elevation (even ids
    /// −15, −13, …, −1°; odd ids +1, …, +15°), fired in id order 2.304 µs apart, one sequence per
    /// 55.296 µs; 100 m; 2 mm range unit; calibrated reflectivity 0–255 (100 = white diffuse).
    pub fn vlp16() -> LidarModel {
        let elevation_deg: Vec<f64> = (0..16).map(|i| -15.0 + 2.0 * i as f64).collect();
        // ring i (elevation −15 + 2i): ids 0,2,..,14 for −15..−1, 1,3,..,15 for +1..+15
        let fire_slot = (0..16).map(|i| if i < 8 { 2 * i } else { 2 * (i - 8) + 1 }).collect();
        LidarModel {
            name: "VLP-16".into(),
            elevation_deg,
            fire_slot,
            laser_dt_s: 2.304e-6,
            firing_period_s: 55.296e-6,
            rotation_hz: 10.0,
            clockwise: true,
            sensor: SensorModel::default(),
            return_mode: ReturnMode::Strongest,
            field_of_view: None,
        }
    }

    /// RoboSense RS-LiDAR-16: channels 0–7 = −15…−1°, 8–15 = +15…+1° (not interleaved), fired
    /// in channel order 3 µs apart, 18 000 sequences per second (0.2° at 10 Hz); 0.4–150 m
    /// (packets allow up to 230 m); 5 mm range unit; intensity 0–255.
    pub fn rs16() -> LidarModel {
        let elevation_deg: Vec<f64> = (0..16).map(|i| -15.0 + 2.0 * i as f64).collect();
        // ring i < 8: channel i; ring i ≥ 8 (elevation 2i − 15 = +1..+15): channel 23 − i
        let fire_slot = (0..16).map(|i| if i < 8 { i } else { 23 - i }).collect();
        let sensor = SensorModel { max_range_m: 150.0, range_resolution_m: 0.005, ..SensorModel::default() };
        LidarModel {
            name: "RS-16".into(),
            elevation_deg,
            fire_slot,
            laser_dt_s: 3e-6,
            firing_period_s: 1.0 / 18_000.0,
            rotation_hz: 10.0,
            clockwise: true,
            sensor,
            return_mode: ReturnMode::Strongest,
            field_of_view: None,
        }
    }

    /// A model by name: "VLP-16" / "vlp16" or "RS-16" / "rs16" (case-insensitive).
    pub fn by_name(name: &str) -> Result<LidarModel> {
        let k: String =
            name.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_ascii_lowercase();
        match k.as_str() {
            "vlp16" => Ok(LidarModel::vlp16()),
            "rs16" | "rslidar16" => Ok(LidarModel::rs16()),
            "utm30lx" | "hokuyo" | "hokuyoutm30lx" => Ok(LidarModel::utm30lx()),
            _ => Err(Error::input("sensor", "\"VLP-16\", \"RS-16\" or \"UTM-30LX\"", format!("{name:?}"))),
        }
    }

    /// Azimuth step between columns, degrees.
    pub fn azimuth_step_deg(&self) -> f64 {
        360.0 * self.rotation_hz * self.firing_period_s
    }

    /// Columns of one frame: a full rotation, or the field of view.
    pub fn columns(&self) -> usize {
        match self.field_of_view {
            Some((_, n)) => n,
            None => (1.0 / (self.rotation_hz * self.firing_period_s)).floor() as usize,
        }
    }

    /// ROS azimuth of column 0, degrees.
    pub fn start_azimuth_deg(&self) -> f64 {
        self.field_of_view.map_or(0.0, |(a, _)| a)
    }

    /// Check the model's values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let r = self.elevation_deg.len();
        if r == 0 || self.fire_slot.len() != r {
            return Err(Error::input(
                "fire_slot",
                format!("{r} values (one per ring)"),
                self.fire_slot.len(),
            ));
        }
        for w in self.elevation_deg.windows(2) {
            if w[0] >= w[1] || w[0].is_nan() || w[1].is_nan() {
                return Err(Error::input(
                    "elevation_deg",
                    "strictly ascending finite values",
                    format!("{:?}", self.elevation_deg),
                ));
            }
        }
        if self.elevation_deg.iter().any(|e| !(e.is_finite() && e.abs() < 90.0)) {
            return Err(Error::input(
                "elevation_deg",
                "finite angles within (−90°, 90°)",
                format!("{:?}", self.elevation_deg),
            ));
        }
        for (name, v) in [
            ("laser_dt_s", self.laser_dt_s),
            ("firing_period_s", self.firing_period_s),
            ("rotation_hz", self.rotation_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(name, "a finite number > 0", v));
            }
        }
        let c = 1.0 / (self.rotation_hz * self.firing_period_s);
        if !(1.0..=1_000_000.0).contains(&c) {
            return Err(Error::input("rotation_hz × firing_period_s", "1 to 10⁶ columns per rotation", c));
        }
        if let Some((a, n)) = self.field_of_view {
            if !a.is_finite() || n == 0 || n as f64 > c + 1.0 {
                return Err(Error::input(
                    "field_of_view",
                    format!("a finite start azimuth and 1..={} columns", c.floor() + 1.0),
                    format!("({a}, {n})"),
                ));
            }
        }
        self.sensor.validate()
    }
}

/// Ground truth of a run of frames; every per-point array is `frames × rings × columns`,
/// row-major, for the primary return layer (strongest, or last in last-return mode).
#[derive(Debug, Clone, Default)]
pub struct LidarTruth {
    pub frames: usize,
    pub rings: usize,
    pub columns: usize,
    /// [`Label`] ids of the reported return.
    pub labels: Vec<u8>,
    /// Simulated measured range, m (NaN = no return); equals the frame's range.
    pub range_m: Vec<f32>,
    /// True range to the first glass pane along the beam, m (NaN = none).
    pub glass_range_m: Vec<f32>,
    /// True range to the first non-glass surface along the beam, noise free, m (NaN = none).
    pub true_range_m: Vec<f32>,
    /// First pane along the beam (−1 none).
    pub pane_id: Vec<i16>,
    /// Per frame and column: azimuth, degrees (ROS, counter-clockwise from +x).
    pub azimuth_deg: Vec<f32>,
    /// Per ring: elevation, degrees.
    pub elevation_deg: Vec<f32>,
    /// Per frame: start time, s.
    pub timestamp_s: Vec<f64>,
    /// Per frame: sensor → world.
    pub poses: Vec<Pose>,
    /// Dual return only: labels and ranges of layer 1 (last / second strongest).
    pub labels_second: Option<Vec<u8>>,
    pub range_second_m: Option<Vec<f32>>,
}

/// The objects whose xy angular span (`spans`, seen from the sensor) meets the sector spanned by
/// the world directions `dirs` (the lowest and highest beams of a few neighbouring columns,
/// together less than a half turn wide), widened by `margin` (radians), into `out`. A beam near
/// the vertical meets every object.
pub(crate) fn sector_candidates(spans: &[Span], dirs: &[[f64; 3]], margin: f64, out: &mut Vec<u32>) {
    out.clear();
    if dirs.is_empty() || dirs.iter().any(|d| d[0].hypot(d[1]) < 0.05) {
        out.extend(0..spans.len() as u32);
        return;
    }
    let a = dirs[0][1].atan2(dirs[0][0]);
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for d in &dirs[1..] {
        let db = d[1].atan2(d[0]) - a;
        let db = (db + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        lo = lo.min(db);
        hi = hi.max(db);
    }
    let (lo, hi) = (a + lo - margin, a + hi + margin);
    out.extend((0..spans.len() as u32).filter(|&i| spans[i as usize].meets(lo, hi)));
}

/// One reported echo of a beam, as the frame stores it.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    range: f32,
    intensity: f32,
    label: u8,
    return_type: u8,
}

/// What the frame keeps of one beam: up to two layers, the geometry truth, the direction.
#[derive(Debug, Clone, Copy)]
struct Cell {
    layers: [Slot; 2],
    glass_range: f32,
    true_range: f32,
    pane_id: i16,
    dir: [f32; 3],
}

impl Cell {
    fn of(b: &BeamResult, mode: ReturnMode, ds: [f64; 3]) -> Cell {
        let slot = |e: Option<Echo>, rt: u8| match e {
            Some(e) => Slot {
                range: e.range as f32,
                intensity: e.intensity as f32,
                label: e.label as u8,
                return_type: rt,
            },
            None => Slot::default(),
        };
        let layers = match mode {
            ReturnMode::Strongest => [slot(b.strongest, return_type::STRONGEST), Slot::default()],
            ReturnMode::Last => [slot(b.last, return_type::LAST), Slot::default()],
            ReturnMode::Dual => {
                if matches!((b.strongest, b.last), (Some(s), Some(l)) if s == l) {
                    [
                        slot(b.strongest, return_type::STRONGEST_AND_LAST),
                        slot(b.second, return_type::SECOND_STRONGEST),
                    ]
                } else {
                    [slot(b.strongest, return_type::STRONGEST), slot(b.last, return_type::LAST)]
                }
            }
        };
        Cell {
            layers,
            glass_range: b.glass_range as f32,
            true_range: b.true_range as f32,
            pane_id: b.pane_id,
            dir: [ds[0] as f32, ds[1] as f32, ds[2] as f32],
        }
    }
}

/// One simulated frame and its truth (frame-local arrays, rings × columns).
pub struct FrameOutput {
    pub frame: Frame,
    pub labels: Vec<u8>,
    pub glass_range_m: Vec<f32>,
    pub true_range_m: Vec<f32>,
    pub pane_id: Vec<i16>,
    pub labels_second: Option<Vec<u8>>,
}

/// Simulate one full rotation from `pose` (sensor → world, held for the frame).
/// `start_azimuth_deg` is the ROS azimuth of column 0; the RNG streams are keyed by
/// (`seed`, `frame_index`, beam), so the result does not depend on the thread count.
#[allow(clippy::too_many_arguments)]
pub fn simulate_frame(
    tracer: &Tracer,
    model: &LidarModel,
    physics: &GlassPhysics,
    pose: &Pose,
    timestamp: f64,
    start_azimuth_deg: f64,
    seed: u64,
    frame_index: u64,
) -> Result<FrameOutput> {
    model.validate()?;
    physics.validate()?;
    let rings = model.elevation_deg.len();
    let cols = model.columns();
    let step = model.azimuth_step_deg();
    let sign = if model.clockwise { -1.0 } else { 1.0 };
    let az_col: Vec<f64> =
        (0..cols).map(|c| (start_azimuth_deg + sign * step * c as f64).rem_euclid(360.0)).collect();
    let fire_span = model.fire_slot.iter().copied().max().unwrap_or(0) as f64 * model.laser_dt_s;
    let laser_az =
        |ring: usize| sign * 360.0 * model.rotation_hz * model.fire_slot[ring] as f64 * model.laser_dt_s;
    let dir_s = |az_deg: f64, el_deg: f64| {
        let (sa, ca) = az_deg.to_radians().sin_cos();
        let (se, ce) = el_deg.to_radians().sin_cos();
        [ce * ca, ce * sa, se]
    };
    let origin = [pose.translation.x, pose.translation.y, pose.translation.z];
    let margin = (0.5 + 360.0 * model.rotation_hz * fire_span + step).to_radians();
    let spans = tracer.spans(origin);
    // nearest first, so each ray cast stops at the first object beyond its best hit
    let dmin = tracer.min_distances(origin);
    let az_sc: Vec<(f64, f64)> = az_col.iter().map(|a| a.to_radians().sin_cos()).collect();
    let ctx = BeamContext::new(tracer, physics, &model.sensor);
    let dual = model.return_mode == ReturnMode::Dual;
    let layers = if dual { 2 } else { 1 };
    let mut frame = Frame::new(rings, cols, layers)?;
    frame.azimuth_deg = az_col.iter().map(|&a| a as f32).collect();
    frame.elevation_deg = model.elevation_deg.iter().map(|&e| e as f32).collect();
    frame.timestamp = timestamp;
    frame.pose = Some(*pose);
    let n = rings * cols;
    let mode = model.return_mode;
    // per ring: sin/cos of the elevation and of the laser's azimuth offset
    let ring_sc: Vec<[f64; 4]> = (0..rings)
        .map(|ring| {
            let (se, ce) = model.elevation_deg[ring].to_radians().sin_cos();
            let (sd, cd) = laser_az(ring).to_radians().sin_cos();
            [se, ce, sd, cd]
        })
        .collect();
    let rm = pose.rotation.to_rotation_matrix();
    let rot = |v: [f64; 3]| {
        let w = rm * nalgebra::Vector3::new(v[0], v[1], v[2]);
        [w.x, w.y, w.z]
    };
    let (el_lo, el_hi) = (model.elevation_deg[0], model.elevation_deg[rings - 1]);
    // trace chunks of columns in parallel (the rings differ in cost, the columns average it out);
    // the candidates are found and grouped once for a few neighbouring columns, and each beam is
    // reduced at once to what the frame keeps, column-major
    const CHUNK_COLS: usize = 32;
    const BLOCK_COLS: usize = 4;
    let blank = Cell {
        layers: [Slot::default(); 2],
        glass_range: f32::NAN,
        true_range: f32::NAN,
        pane_id: -1,
        dir: [0.0; 3],
    };
    let mut cells = vec![blank; n];
    let streams = FrameStreams::new(seed, frame_index);
    cells.par_chunks_mut(rings * CHUNK_COLS).enumerate().for_each(|(chunk, out)| {
        let mut ids = Vec::with_capacity(spans.len());
        let mut cands = Candidates::default();
        for (b, block) in out.chunks_mut(rings * BLOCK_COLS).enumerate() {
            let c0 = chunk * CHUNK_COLS + b * BLOCK_COLS;
            let c1 = c0 + block.len() / rings - 1;
            let corners = [c0, c1].map(|c| [el_lo, el_hi].map(|e| rot(dir_s(az_col[c], e))));
            sector_candidates(&spans, corners.as_flattened(), margin, &mut ids);
            tracer.fill_candidates(&mut ids, Some(&dmin), &mut cands);
            for (k, col) in block.chunks_mut(rings).enumerate() {
                let c = c0 + k;
                let (sa, ca) = az_sc[c];
                for (ring, cell) in col.iter_mut().enumerate() {
                    let [se, ce, sd, cd] = ring_sc[ring];
                    // sin/cos of (column azimuth + laser offset) by the addition formulas
                    let (s, co) = (sa * cd + ca * sd, ca * cd - sa * sd);
                    let ds = [ce * co, ce * s, se];
                    let mut rng = streams.beam((ring * cols + c) as u64);
                    *cell = Cell::of(&ctx.trace(origin, rot(ds), &cands, &mut rng), mode, ds);
                }
            }
        }
    });
    // the frame's rows (layer, ring) from the column-major cells, in parallel
    let rows = (
        frame.range.par_chunks_mut(cols),
        frame.intensity.par_chunks_mut(cols),
        frame.x.par_chunks_mut(cols),
        frame.y.par_chunks_mut(cols),
        frame.z.par_chunks_mut(cols),
        frame.time_offset.par_chunks_mut(cols),
        frame.return_type.par_chunks_mut(cols),
    );
    rows.into_par_iter().enumerate().for_each(|(row, (range, intensity, x, y, z, time, rt))| {
        let (layer, ring) = (row / rings, row % rings);
        let toff = model.fire_slot[ring] as f64 * model.laser_dt_s;
        for c in 0..cols {
            let cell = &cells[c * rings + ring];
            let e = &cell.layers[layer];
            time[c] = (c as f64 * model.firing_period_s + toff) as f32;
            if e.label != Label::None as u8 {
                range[c] = e.range;
                intensity[c] = e.intensity;
                x[c] = e.range * cell.dir[0];
                y[c] = e.range * cell.dir[1];
                z[c] = e.range * cell.dir[2];
                rt[c] = e.return_type;
            }
        }
    });
    let mut labels = vec![0u8; n];
    let mut glass_range = vec![f32::NAN; n];
    let mut true_range = vec![f32::NAN; n];
    let mut pane = vec![-1i16; n];
    let mut labels2 = vec![0u8; if dual { n } else { 0 }];
    let truth = (
        labels.par_chunks_mut(cols),
        glass_range.par_chunks_mut(cols),
        true_range.par_chunks_mut(cols),
        pane.par_chunks_mut(cols),
    );
    truth.into_par_iter().enumerate().for_each(|(ring, (labels, glass, truer, pane))| {
        for c in 0..cols {
            let cell = &cells[c * rings + ring];
            labels[c] = cell.layers[0].label;
            glass[c] = cell.glass_range;
            truer[c] = cell.true_range;
            pane[c] = cell.pane_id;
        }
    });
    labels2.par_chunks_mut(cols).enumerate().for_each(|(ring, l2)| {
        for (c, l) in l2.iter_mut().enumerate() {
            *l = cells[c * rings + ring].layers[1].label;
        }
    });
    let labels2 = if dual { Some(labels2) } else { None };
    Ok(FrameOutput {
        frame,
        labels,
        glass_range_m: glass_range,
        true_range_m: true_range,
        pane_id: pane,
        labels_second: labels2,
    })
}

/// Simulate one frame per pose. `timestamps` (one per pose) are the frame start times.
pub fn simulate(
    scene: &Scene,
    model: &LidarModel,
    physics: &GlassPhysics,
    poses: &[Pose],
    timestamps: &[f64],
    seed: u64,
) -> Result<(Vec<Frame>, LidarTruth)> {
    if poses.len() != timestamps.len() {
        return Err(Error::input(
            "timestamps",
            format!("{} values (one per pose)", poses.len()),
            timestamps.len(),
        ));
    }
    if let Some((i, _)) = timestamps.iter().enumerate().find(|(_, t)| !t.is_finite()) {
        return Err(Error::input(&format!("timestamps[{i}]"), "a finite time", timestamps[i]));
    }
    for (i, p) in poses.iter().enumerate() {
        let ok = p.translation.vector.iter().all(|v| v.is_finite())
            && p.rotation.coords.iter().all(|v| v.is_finite());
        if !ok {
            return Err(Error::input(&format!("poses[{i}]"), "a finite rigid transform", format!("{p}")));
        }
    }
    model.validate()?;
    physics.validate()?;
    let tracer = Tracer::new(scene);
    let rings = model.elevation_deg.len();
    let cols = model.columns();
    let mut truth = LidarTruth {
        frames: poses.len(),
        rings,
        columns: cols,
        elevation_deg: model.elevation_deg.iter().map(|&e| e as f32).collect(),
        timestamp_s: timestamps.to_vec(),
        poses: poses.to_vec(),
        ..Default::default()
    };
    let dual = model.return_mode == ReturnMode::Dual;
    if dual {
        truth.labels_second = Some(Vec::new());
        truth.range_second_m = Some(Vec::new());
    }
    let mut frames = Vec::with_capacity(poses.len());
    for (fi, (pose, &ts)) in poses.iter().zip(timestamps).enumerate() {
        let out =
            simulate_frame(&tracer, model, physics, pose, ts, model.start_azimuth_deg(), seed, fi as u64)?;
        let n = rings * cols;
        truth.labels.extend_from_slice(&out.labels);
        truth.range_m.extend_from_slice(&out.frame.range[..n]);
        truth.glass_range_m.extend_from_slice(&out.glass_range_m);
        truth.true_range_m.extend_from_slice(&out.true_range_m);
        truth.pane_id.extend_from_slice(&out.pane_id);
        truth.azimuth_deg.extend_from_slice(&out.frame.azimuth_deg);
        if let (Some(l2), Some(r2), Some(o2)) =
            (truth.labels_second.as_mut(), truth.range_second_m.as_mut(), out.labels_second.as_ref())
        {
            l2.extend_from_slice(o2);
            r2.extend_from_slice(&out.frame.range[n..2 * n]);
        }
        frames.push(out.frame);
    }
    Ok((frames, truth))
}
