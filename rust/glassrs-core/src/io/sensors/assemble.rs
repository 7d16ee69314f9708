//! Frame assembly: columns (one per firing) written straight into ring-major buffers, frames cut
//! where the azimuth wraps, timestamps combined with the capture time.

use super::rows::{Cells, LaserTables, Pt, Row, Slot, RINGS};
use super::{robosense, velodyne, Calibration, DecodeStats, ReturnMode, Sensor};
use crate::error::{Error, Result};
use crate::frame::Frame;

/// Ring-major frame buffers with a column capacity (row stride) that grows on demand.
///
/// The buffers start uninitialised (no zero fill: a decoder writes every slot exactly once).
/// `filled` counts the leading columns whose slots are all written; [`Builder::take`] fills any
/// column past it with no-return points before the buffers become a frame, so a frame never
/// holds an unwritten value.
pub(crate) struct Builder {
    pub returns: usize,
    cap: usize,
    pub cols: usize,
    filled: usize,
    range: Box<[Slot<f32>]>,
    intensity: Box<[Slot<f32>]>,
    x: Box<[Slot<f32>]>,
    y: Box<[Slot<f32>]>,
    z: Box<[Slot<f32>]>,
    time: Box<[Slot<f32>]>,
    rtype: Box<[Slot<u8>]>,
    azimuth: Vec<f32>,
    /// Absolute time of the first column.
    pub t0: f64,
}

/// `n` unwritten slots.
fn uninit_slice<T>(n: usize) -> Box<[Slot<T>]> {
    let mut v: Vec<Slot<T>> = Vec::with_capacity(n);
    // SAFETY: `MaybeUninit` slots need no initialisation, and the capacity is at least `n`.
    unsafe { v.set_len(n) };
    v.into_boxed_slice()
}

/// The first `len` values of `b` as a vector that keeps `b`'s allocation.
///
/// # Safety
/// The slots `0..len` of `b` must be initialised.
unsafe fn into_vec<T>(b: Box<[Slot<T>]>, len: usize) -> Vec<T> {
    let cap = b.len();
    let ptr = Box::into_raw(b) as *mut T;
    // SAFETY: `ptr` comes from a boxed slice of `cap` `MaybeUninit<T>`, which has the layout of
    // a `Vec<T>` with capacity `cap` (same size and alignment as `T`); the first `len.min(cap)`
    // values are initialised (caller).
    unsafe { Vec::from_raw_parts(ptr, len.min(cap), cap) }
}

impl Builder {
    pub fn new(returns: usize, cap: usize) -> Builder {
        let n = returns * RINGS * cap;
        Builder {
            returns,
            cap,
            cols: 0,
            filled: 0,
            range: uninit_slice(n),
            intensity: uninit_slice(n),
            x: uninit_slice(n),
            y: uninit_slice(n),
            z: uninit_slice(n),
            time: uninit_slice(n),
            rtype: uninit_slice(n),
            azimuth: Vec::with_capacity(cap),
            t0: 0.0,
        }
    }

    /// Column capacity (the row stride).
    #[inline(always)]
    pub fn cap(&self) -> usize {
        self.cap
    }

    /// Make room for `cap` columns when the builder holds none.
    pub fn reserve_empty(&mut self, cap: usize) {
        if self.cols == 0 && self.cap < cap {
            *self = Builder::new(self.returns, cap);
        }
    }

    fn grow(&mut self) {
        let new_cap = (self.cap * 2).max(64);
        let rows = self.returns * RINGS;
        fn relayout<T: Copy>(v: &mut Box<[Slot<T>]>, rows: usize, old: usize, new: usize, cols: usize) {
            let mut out = uninit_slice(rows * new);
            for r in 0..rows {
                out[r * new..r * new + cols].copy_from_slice(&v[r * old..r * old + cols]);
            }
            *v = out;
        }
        let (c, o) = (self.cols, self.cap);
        relayout(&mut self.range, rows, o, new_cap, c);
        relayout(&mut self.intensity, rows, o, new_cap, c);
        relayout(&mut self.x, rows, o, new_cap, c);
        relayout(&mut self.y, rows, o, new_cap, c);
        relayout(&mut self.z, rows, o, new_cap, c);
        relayout(&mut self.time, rows, o, new_cap, c);
        relayout(&mut self.rtype, rows, o, new_cap, c);
        self.cap = new_cap;
    }

    /// Start a new column at `azimuth_deg` whose slots the caller writes (see
    /// [`Builder::set_filled`]); returns its index.
    #[inline(always)]
    pub fn push_column_unfilled(&mut self, azimuth_deg: f32, t_abs: f64) -> usize {
        if self.cols == self.cap {
            self.grow();
        }
        if self.cols == 0 {
            self.t0 = t_abs;
        }
        self.azimuth.push(azimuth_deg);
        self.cols += 1;
        self.cols - 1
    }

    /// Start columns at `azimuth_deg` after the first column, within the capacity (else None,
    /// nothing done), their slots written by the caller; returns the first one's index.
    #[inline]
    pub fn push_columns_unfilled(&mut self, azimuth_deg: &[f32]) -> Option<usize> {
        let col0 = self.cols;
        if col0 == 0 || col0 + azimuth_deg.len() > self.cap {
            return None;
        }
        self.azimuth.extend_from_slice(azimuth_deg);
        self.cols += azimuth_deg.len();
        Some(col0)
    }

    /// Start a new column at `azimuth_deg`, every point of it no-return until written through
    /// [`Builder::cells`]; returns its index.
    #[inline]
    pub fn push_column(&mut self, azimuth_deg: f32, t_abs: f64) -> usize {
        let col = self.push_column_unfilled(azimuth_deg, t_abs);
        self.fill_none(col);
        if self.filled == col {
            self.filled = col + 1;
        }
        col
    }

    /// Write a no-return point into every row of column `col`.
    fn fill_none(&mut self, col: usize) {
        let cap = self.cap;
        let rows = self.returns * RINGS;
        let mut cells = self.cells();
        for r in 0..rows {
            cells.put(r * cap + col, Pt::none(0.0));
        }
    }

    /// Record that every row of columns `from..to` has been written.
    ///
    /// # Safety
    /// Every slot of those columns (all rows of all layers) must have been written.
    #[inline]
    pub unsafe fn set_filled(&mut self, from: usize, to: usize) {
        if from <= self.filled {
            self.filled = self.filled.max(to.min(self.cols));
        }
    }

    /// The arrays, for writing the points of the current column.
    #[inline(always)]
    pub fn cells(&mut self) -> Cells<'_> {
        Cells {
            range: &mut self.range,
            intensity: &mut self.intensity,
            x: &mut self.x,
            y: &mut self.y,
            z: &mut self.z,
            time: &mut self.time,
            rtype: &mut self.rtype,
        }
    }

    /// Ring `ring` of layer 0 over columns `col0..col0 + n` (None when out of range).
    #[inline]
    pub fn row(&mut self, ring: usize, col0: usize, n: usize) -> Option<Row<'_>> {
        if ring >= RINGS || col0 + n > self.cap {
            return None;
        }
        let o = ring * self.cap + col0;
        Some(Row {
            range: self.range.get_mut(o..o + n)?,
            intensity: self.intensity.get_mut(o..o + n)?,
            x: self.x.get_mut(o..o + n)?,
            y: self.y.get_mut(o..o + n)?,
            z: self.z.get_mut(o..o + n)?,
            time: self.time.get_mut(o..o + n)?,
            rtype: self.rtype.get_mut(o..o + n)?,
        })
    }

    /// Hand the columns written so far over as a frame, without copying: the rows are compacted in
    /// place and the buffers move into the frame; the builder is left empty (capacity 0).
    pub fn take(&mut self, elevation_deg: &[f32], partial: bool) -> Option<Frame> {
        if self.cols == 0 {
            return None;
        }
        for c in self.filled..self.cols {
            self.fill_none(c);
        }
        let rows = self.returns * RINGS;
        let (cols, cap) = (self.cols, self.cap);
        fn compact<T: Copy>(v: &mut Box<[Slot<T>]>, rows: usize, cap: usize, cols: usize) -> Vec<T> {
            if cols < cap {
                for r in 1..rows {
                    v.copy_within(r * cap..r * cap + cols, r * cols);
                }
            }
            // SAFETY: every slot of rows 0..rows, columns 0..cols was written (columns below
            // `filled` by the decoders, the rest by `fill_none` above); compacted, they are the
            // first rows * cols slots.
            unsafe { into_vec(std::mem::take(v), rows * cols) }
        }
        let frame = Frame {
            rings: RINGS,
            columns: cols,
            returns: self.returns,
            range: compact(&mut self.range, rows, cap, cols),
            intensity: compact(&mut self.intensity, rows, cap, cols),
            x: compact(&mut self.x, rows, cap, cols),
            y: compact(&mut self.y, rows, cap, cols),
            z: compact(&mut self.z, rows, cap, cols),
            time_offset: compact(&mut self.time, rows, cap, cols),
            return_type: compact(&mut self.rtype, rows, cap, cols),
            azimuth_deg: std::mem::take(&mut self.azimuth),
            elevation_deg: elevation_deg.to_vec(),
            timestamp: self.t0,
            pose: None,
            partial,
        };
        self.cols = 0;
        self.cap = 0;
        self.filled = 0;
        Some(frame)
    }
}

/// Capture times beyond ±1e11 s (years before −1200 or after 5100) are taken as unknown (NaN),
/// like ±Inf: placed on such a time, the float32 time offsets of a frame would overflow or lose
/// every digit.
pub const MAX_CAPTURE_TIME: f64 = 1e11;

/// `t`, or NaN (unknown) when it is not a finite time within ±[`MAX_CAPTURE_TIME`].
#[inline]
fn known_time(t: f64) -> f64 {
    if t.abs() <= MAX_CAPTURE_TIME {
        t
    } else {
        f64::NAN
    }
}

/// Turns the capture time of a packet and the sensor's own clock into absolute seconds.
///
/// The sensor clock is used whenever it is known: VLP-16 time past the hour is placed in the
/// hour of the capture time (the nearest one); RS-16 carries a full date. When the sensor clock
/// is more than 1 s away from the capture time at the first packet (a sensor without GPS sync),
/// the offset seen then is added to every later sensor time, so frames keep the sensor's precise
/// spacing on the capture clock. Without a capture time (NaN) the sensor time is used as is.
#[derive(Debug, Clone, Default)]
pub(crate) struct Clock {
    offset: Option<f64>,
    last_toh: Option<f64>,
    hours: f64,
}

impl Clock {
    /// Absolute time of a VLP-16 packet whose sensor time is `toh_us` µs past the hour.
    pub fn velodyne(&mut self, toh_us: u32, capture: f64) -> f64 {
        let toh = toh_us as f64 * 1e-6;
        match self.last_toh {
            None => {
                if capture.is_finite() {
                    let base = (capture / 3600.0).floor() * 3600.0;
                    let mut t = base + toh;
                    if t - capture > 1800.0 {
                        t -= 3600.0;
                    } else if capture - t > 1800.0 {
                        t += 3600.0;
                    }
                    self.hours = t - toh;
                }
            }
            Some(last) => {
                if toh + 1800.0 < last {
                    self.hours += 3600.0;
                } else if toh > last + 1800.0 {
                    self.hours -= 3600.0;
                }
            }
        }
        self.last_toh = Some(toh);
        self.anchor(self.hours + toh, capture)
    }

    /// Absolute time of a packet whose sensor time is `sensor` seconds (epoch).
    pub fn absolute(&mut self, sensor: f64, capture: f64) -> f64 {
        self.anchor(sensor, capture)
    }

    fn anchor(&mut self, sensor: f64, capture: f64) -> f64 {
        let off = *self.offset.get_or_insert_with(|| {
            if capture.is_finite() && (capture - sensor).abs() >= 1.0 {
                capture - sensor
            } else {
                0.0
            }
        });
        sensor + off
    }
}

/// Streaming decoder: packets in, frames out. One column per firing; a frame ends where the
/// block azimuth wraps past 0° (a whole block stays in one frame). The first frame and the one
/// [`PacketDecoder::finish`] returns are flagged `partial`.
/// See [`PacketDecoder::seam_step`] (0.01° units).
const SEAM_TOLERANCE: f32 = 5.0;

pub struct PacketDecoder {
    sensor: Sensor,
    calibration: Calibration,
    tables: LaserTables,
    builder: Builder,
    clock: Clock,
    last_azimuth: Option<u16>,
    last_delta: f32,
    /// Return mode announced by an RS-16 DIFOP packet.
    rs_mode: Option<ReturnMode>,
    /// Cut frames at the azimuth wrap (off for [`decode_scan`]).
    split: bool,
    first: bool,
    col_hint: usize,
    stats: DecodeStats,
    /// Ring order and firing times of the VLP-16 single-return path.
    vlp16: Box<velodyne::RingTiming>,
}

impl PacketDecoder {
    /// A decoder for `sensor` with the factory calibration, or `calibration` when given.
    pub fn new(sensor: Sensor, calibration: Option<Calibration>) -> Result<PacketDecoder> {
        let calibration = calibration.unwrap_or_else(|| sensor.default_calibration());
        calibration.validate()?;
        let tables = LaserTables::new(&calibration);
        let vlp16 = Box::new(velodyne::RingTiming::new(&tables.laser_of_ring));
        Ok(PacketDecoder {
            sensor,
            calibration,
            tables,
            builder: Builder::new(1, 0),
            clock: Clock::default(),
            last_azimuth: None,
            last_delta: 0.0,
            rs_mode: None,
            split: true,
            first: true,
            col_hint: 2048,
            vlp16,
            stats: DecodeStats::default(),
        })
    }

    /// The sensor decoded.
    pub fn sensor(&self) -> Sensor {
        self.sensor
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Counters so far.
    pub fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    /// Decode one UDP payload captured at `capture_time` (seconds, NaN when unknown; beyond
    /// ±[`MAX_CAPTURE_TIME`] taken as unknown). Frames the
    /// packet completed are appended to `out`. A payload that is not a valid data packet of the
    /// sensor is counted and returned as [`Error::Format`]; the decoder's state is unchanged and it
    /// can go on with the next packet. RS-16 DIFOP packets are read for the return mode.
    pub fn push_into(&mut self, payload: &[u8], capture_time: f64, out: &mut Vec<Frame>) -> Result<()> {
        let capture_time = known_time(capture_time);
        match self.sensor {
            Sensor::Vlp16 => {
                let (head, t) = self.vlp16_head(payload, capture_time)?;
                velodyne::decode(payload, &head, t, self, out);
            }
            Sensor::Rs16 => {
                self.check_size(payload, "RS-16 MSOP packet", robosense::PACKET_LEN)?;
                if payload.starts_with(&robosense::DIFOP_ID) {
                    self.stats.difop += 1;
                    if let Some(m) = robosense::difop_return_mode(payload) {
                        self.rs_mode = Some(m);
                    }
                    return Ok(());
                }
                let head = match robosense::check(payload) {
                    Ok(h) => h,
                    Err(e) => {
                        self.stats.bad_packets += 1;
                        return Err(e);
                    }
                };
                let t = match head.sensor_time {
                    Some(s) => self.clock.absolute(s, capture_time),
                    None if capture_time.is_finite() => capture_time,
                    None => 0.0,
                };
                let mode = self.rs_mode.unwrap_or(ReturnMode::Strongest);
                robosense::decode(payload, mode, t, self, out);
            }
        }
        self.stats.packets += 1;
        Ok(())
    }

    /// An error naming `what` (counted) unless the payload has `len` bytes.
    fn check_size(&mut self, payload: &[u8], what: &str, len: usize) -> Result<()> {
        if payload.len() == len {
            return Ok(());
        }
        self.stats.wrong_size += 1;
        Err(Error::format(format!("{what}: expected {len} bytes, got {}", payload.len())))
    }

    /// Check a VLP-16 payload (counting a bad one) and place its time: the header and the
    /// absolute time of its first firing.
    fn vlp16_head(&mut self, payload: &[u8], capture_time: f64) -> Result<(velodyne::Header, f64)> {
        let capture_time = known_time(capture_time);
        self.check_size(payload, "VLP-16 data packet", velodyne::PACKET_LEN)?;
        let head = match velodyne::check(payload) {
            Ok(h) => h,
            Err(e) => {
                self.stats.bad_packets += 1;
                return Err(e);
            }
        };
        Ok((head, self.clock.velodyne(head.toh_us, capture_time)))
    }

    /// [`PacketDecoder::push_into`] returning the completed frames.
    pub fn push(&mut self, payload: &[u8], capture_time: f64) -> Result<Vec<Frame>> {
        let mut out = Vec::new();
        self.push_into(payload, capture_time, &mut out)?;
        Ok(out)
    }

    /// The frame under construction, flagged partial (None when it has no column).
    pub fn finish(&mut self) -> Option<Frame> {
        let f = self.builder.take(&self.tables.ring_elevation_deg, true);
        if f.is_some() {
            self.stats.frames += 1;
        }
        self.last_azimuth = None;
        f
    }

    // ---- hooks used by the packet decoders ----

    #[inline(always)]
    pub(crate) fn parts(&mut self) -> (&LaserTables, &mut Builder) {
        (&self.tables, &mut self.builder)
    }

    #[inline(always)]
    pub(crate) fn vlp16_parts(&mut self) -> (&LaserTables, &mut Builder, &velodyne::RingTiming) {
        (&self.tables, &mut self.builder, &self.vlp16)
    }

    /// Azimuth step to use when a packet cannot measure one (its last block).
    #[inline(always)]
    pub(crate) fn last_delta(&self) -> f32 {
        self.last_delta
    }

    /// The step to the next block, unless it crosses the azimuth wrap and differs from the
    /// previous step by more than [`SEAM_TOLERANCE`] (0.05°): a sensor keeps its step across the
    /// wrap, so such a step is a seam between frames that each start at 0° (as simulated frames
    /// written into one stream do), and the previous step is used (−1). Real captures keep
    /// their step at the wrap within the azimuth jitter (±0.02°), so this never applies there.
    #[inline(always)]
    pub(crate) fn seam_step(&self, az: i32, next: i32, measured: i32) -> i32 {
        if next < az && self.last_delta > 0.0 && (measured as f32 - self.last_delta).abs() > SEAM_TOLERANCE {
            -1
        } else {
            measured
        }
    }

    #[inline(always)]
    pub(crate) fn set_last_delta(&mut self, d: f32) {
        self.last_delta = d;
    }

    /// Whether a single-return VLP-16 packet with these block azimuths can go into the current
    /// frame whole: one return layer, a first column already pushed, room for its 24 columns,
    /// and no block that [`PacketDecoder::begin_block`] would cut at. When true, its blocks are
    /// taken as begun (the last azimuth is kept, as `begin_block` does).
    pub(crate) fn takes_whole_packet(&mut self, az: &[i32; 12]) -> bool {
        let b = &self.builder;
        if b.returns != 1 || b.cols == 0 || b.cols + 24 > b.cap {
            return false;
        }
        if self.split {
            let mut prev = self.last_azimuth.map_or(0, i32::from);
            for &a in az {
                if a < prev {
                    return false;
                }
                prev = a;
            }
        }
        self.last_azimuth = Some(az[11] as u16);
        true
    }

    /// Whether [`PacketDecoder::begin_block`] with these arguments would end the current frame.
    #[inline(always)]
    pub(crate) fn would_cut(&self, az: u16, returns: usize) -> bool {
        (self.split && matches!(self.last_azimuth, Some(prev) if az < prev))
            || (returns != self.builder.returns && self.builder.cols > 0)
    }

    /// Called before the columns of a block (or dual pair) at sensor azimuth `az` (0.01°) are
    /// written: cuts the frame at a wrap, switches layers when the return count changes.
    #[inline(always)]
    pub(crate) fn begin_block(&mut self, az: u16, returns: usize, out: &mut Vec<Frame>) {
        if self.would_cut(az, returns) || returns != self.builder.returns {
            self.cut_or_switch(az, returns, out);
        } else {
            self.builder.reserve_empty(self.col_hint);
            self.last_azimuth = Some(az);
        }
    }

    /// [`PacketDecoder::begin_block`] when the frame ends or the layer count changes.
    #[cold]
    #[inline(never)]
    fn cut_or_switch(&mut self, az: u16, returns: usize, out: &mut Vec<Frame>) {
        let wrapped = self.split && matches!(self.last_azimuth, Some(prev) if az < prev);
        if wrapped || (returns != self.builder.returns && self.builder.cols > 0) {
            let partial = self.first || !wrapped;
            self.col_hint = self.builder.cols + 64;
            if let Some(f) = self.builder.take(&self.tables.ring_elevation_deg, partial) {
                self.stats.frames += 1;
                out.push(f);
            }
            self.first = false;
        }
        if returns != self.builder.returns {
            self.builder = Builder::new(returns, self.col_hint.max(512));
        } else {
            self.builder.reserve_empty(self.col_hint);
        }
        self.last_azimuth = Some(az);
    }
}

/// Decode the packets of one scan (e.g. a ROS `VelodyneScan` message) into one frame, without
/// cutting at the azimuth wrap. `stamps` are the packets' capture times (NaN when unknown); the
/// frame is flagged partial when it sweeps less than 359°. Invalid packets are an error.
pub fn decode_scan(
    sensor: Sensor,
    calibration: Option<Calibration>,
    packets: &[&[u8]],
    stamps: &[f64],
) -> Result<Frame> {
    if !stamps.is_empty() && stamps.len() != packets.len() {
        return Err(Error::input(
            "stamps",
            format!("{} values (one per packet) or none", packets.len()),
            stamps.len(),
        ));
    }
    let mut dec = PacketDecoder::new(sensor, calibration)?;
    dec.col_hint = (packets.len() * 24).max(16);
    dec.split = false;
    let mut frames = Vec::new();
    let single: Option<Vec<&[u8; velodyne::PACKET_LEN]>> = match sensor {
        Sensor::Vlp16 => packets.iter().map(|p| velodyne::single_return(p)).collect(),
        Sensor::Rs16 => None,
    };
    if let Some(single) = single {
        // every packet single return: the columns of all packets are pushed first, then each
        // ring's row is written in one sweep (no frame cut: one return layer, no split)
        let mut runs: Vec<velodyne::Run> = (0..single.len()).map(|_| velodyne::Run::new()).collect();
        for (i, (p, run)) in single.iter().zip(&mut runs).enumerate() {
            let t = stamps.get(i).copied().unwrap_or(f64::NAN);
            let (head, t) = dec.vlp16_head(*p, t).map_err(|e| Error::format(format!("packet {i}: {e}")))?;
            velodyne::plan_single(p, &head, t, &mut dec, &mut frames, run);
            dec.stats.packets += 1;
        }
        velodyne::write_scan(&single, &runs, &mut dec);
    } else {
        for (i, p) in packets.iter().enumerate() {
            let t = stamps.get(i).copied().unwrap_or(f64::NAN);
            dec.push_into(p, t, &mut frames).map_err(|e| Error::format(format!("packet {i}: {e}")))?;
        }
    }
    if let Some(f) = dec.builder.take(&dec.tables.ring_elevation_deg, false) {
        frames.push(f);
    }
    merge_frames(frames)
}

/// Concatenate frames of one scan column-wise (their layer counts must agree; a single-return
/// frame joins a dual one with an empty second layer).
fn merge_frames(frames: Vec<Frame>) -> Result<Frame> {
    let mut it = frames.into_iter();
    let Some(first) = it.next() else {
        return Err(Error::format("scan: no data packet"));
    };
    let rest: Vec<Frame> = it.collect();
    if rest.is_empty() {
        let mut f = first;
        f.partial = sweep_deg(&f.azimuth_deg) < 359.0;
        return Ok(f);
    }
    let all: Vec<&Frame> = std::iter::once(&first).chain(rest.iter()).collect();
    let returns = all.iter().map(|f| f.returns).max().unwrap_or(1);
    let columns: usize = all.iter().map(|f| f.columns).sum();
    let mut out = Frame::new(RINGS, columns, returns)?;
    out.elevation_deg = first.elevation_deg.clone();
    out.timestamp = first.timestamp;
    let mut c0 = 0;
    for f in &all {
        let dt = (f.timestamp - first.timestamp) as f32;
        for layer in 0..f.returns {
            for r in 0..RINGS {
                for c in 0..f.columns {
                    let i = f.index(layer, r, c);
                    let o = out.index(layer, r, c0 + c);
                    out.range[o] = f.range[i];
                    out.intensity[o] = f.intensity[i];
                    out.x[o] = f.x[i];
                    out.y[o] = f.y[i];
                    out.z[o] = f.z[i];
                    out.time_offset[o] = f.time_offset[i] + dt;
                    out.return_type[o] = f.return_type[i];
                }
            }
        }
        out.azimuth_deg[c0..c0 + f.columns].copy_from_slice(&f.azimuth_deg);
        c0 += f.columns;
    }
    out.partial = sweep_deg(&out.azimuth_deg) < 359.0;
    Ok(out)
}

/// Total azimuth swept by columns in acquisition order (ROS azimuths decrease as the sensor turns).
fn sweep_deg(az: &[f32]) -> f32 {
    let step = |a: f32, b: f32| {
        let d = if a >= b { a - b } else { a - b + 360.0 };
        if d < 10.0 {
            d
        } else {
            0.0
        }
    };
    let next = az.get(1..).unwrap_or(&[]);
    let prev = &az[..next.len()];
    // eight running sums, so that the additions do not wait on each other
    let mut acc = [0f32; 8];
    let (pc, nc) = (prev.chunks_exact(8), next.chunks_exact(8));
    let tail: f32 = pc.remainder().iter().zip(nc.remainder()).map(|(&a, &b)| step(a, b)).sum();
    for (p, n) in pc.zip(nc) {
        for k in 0..8 {
            acc[k] += step(p[k], n[k]);
        }
    }
    acc.iter().sum::<f32>() + tail
}
