//! Velodyne VLP-16 data packets (from the VLP-16 user manual and the public ROS velodyne driver).
//!
//! 1206 bytes: 12 blocks of 100 bytes (flag FF EE, u16 LE azimuth in 0.01°, 32 × {u16 LE distance
//! in 2 mm, u8 reflectivity}), u32 LE timestamp (µs past the hour), return-mode byte (0x37
//! strongest, 0x38 last, 0x39 dual), product byte (not checked: 0x22 VLP-16, 0x21 seen too).
//! A block holds two firings of the 16 lasers; laser k of firing f fires k·2.304 + f·55.296 µs
//! after the block start and its azimuth is interpolated with the block's azimuth step Δ:
//! α = α_block + Δ·(k·2.304 + f·55.296)/110.592. Dual mode: blocks 2p (last echo) and 2p+1
//! (strongest, or second strongest when the strongest is the last) share one azimuth.

use super::rows::{ros_azimuth_deg, small_cos_sin, trig_table, Pt, Row, Slot};
use super::{check_blocks, le16, PacketDecoder, ReturnMode};
use crate::error::{Error, Result};
use crate::frame::{return_type as rt, Frame};

/// UDP payload size of a data packet.
pub const PACKET_LEN: usize = 1206;
/// Default UDP port of the data packets.
pub const DATA_PORT: u16 = 2368;
/// Default UDP port of the position (GPS) packets.
pub const POSITION_PORT: u16 = 8308;
/// Blocks per packet.
pub const BLOCKS: usize = 12;
/// Bytes per block.
pub const BLOCK_LEN: usize = 100;
/// Distance unit, metres.
pub const DISTANCE_UNIT_M: f32 = 0.002;
/// Microseconds between two lasers of a firing.
pub const LASER_US: f64 = 2.304;
/// Microseconds between the two firings of a block.
pub const FIRING_US: f64 = 55.296;
/// Microseconds per block (two firings).
pub const BLOCK_US: f64 = 110.592;
/// Return-mode byte values.
pub const MODE_STRONGEST: u8 = 0x37;
pub const MODE_LAST: u8 = 0x38;
pub const MODE_DUAL: u8 = 0x39;
/// Product byte of a VLP-16.
pub const PRODUCT_VLP16: u8 = 0x22;
/// Factory elevations by laser id (even ids −15…−1°, odd ids +1…+15°).
pub const DEFAULT_ELEVATION_DEG: [f32; 16] =
    [-15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0, 15.0];
/// Largest azimuth step between blocks taken as real (2°); larger steps (packet loss, garbage)
/// fall back to the previous step.
const MAX_DELTA: i32 = 200;

/// What [`check`] learnt of a packet.
#[derive(Debug, Clone, Copy)]
pub struct Header {
    pub mode: ReturnMode,
    pub toh_us: u32,
    pub product: u8,
}

/// Validate a 1206-byte payload: block flags, azimuths ≤ 36000 (36000 = 360°, seen in real captures), return mode, timestamp < 1 h.
pub fn check(p: &[u8]) -> Result<Header> {
    if p.len() != PACKET_LEN {
        return Err(Error::format(format!(
            "VLP-16 data packet: expected {PACKET_LEN} bytes, got {}",
            p.len()
        )));
    }
    check_blocks(p, "VLP-16 data packet", 0, BLOCK_LEN, BLOCKS, le16)?;
    let toh_us = u32::from_le_bytes([p[1200], p[1201], p[1202], p[1203]]);
    let mode = match p[1204] {
        MODE_STRONGEST => ReturnMode::Strongest,
        MODE_LAST => ReturnMode::Last,
        MODE_DUAL => ReturnMode::Dual,
        m => {
            return Err(Error::format(format!(
                "VLP-16 data packet: return-mode byte 0x{m:02X}, expected 0x37, 0x38 or 0x39"
            )))
        }
    };
    if toh_us >= 3_600_000_000 {
        return Err(Error::format(format!("VLP-16 data packet: timestamp {toh_us} µs is past the hour")));
    }
    Ok(Header { mode, toh_us, product: p[1205] })
}

/// The payload as a packet array when it has the data-packet size and a single-return mode byte
/// (the rest is checked by [`check`]).
pub(crate) fn single_return(p: &[u8]) -> Option<&[u8; PACKET_LEN]> {
    let p = <&[u8; PACKET_LEN]>::try_from(p).ok()?;
    matches!(p[1204], MODE_STRONGEST | MODE_LAST).then_some(p)
}

#[inline(always)]
fn azimuth(p: &[u8], block: usize) -> i32 {
    le16(p, block * BLOCK_LEN + 2) as i32
}

#[inline(always)]
fn step(a: i32, b: i32) -> i32 {
    (b - a).rem_euclid(36000)
}

/// Per-firing tables: fraction of Δ and seconds after the block start for laser k of firing f.
struct Timing {
    frac: [[f32; 16]; 2],
    secs: [[f32; 16]; 2],
}

const fn timing() -> Timing {
    let mut t = Timing { frac: [[0.0; 16]; 2], secs: [[0.0; 16]; 2] };
    let mut f = 0;
    while f < 2 {
        let mut k = 0;
        while k < 16 {
            let us = k as f64 * LASER_US + f as f64 * FIRING_US;
            t.frac[f][k] = (us / BLOCK_US) as f32;
            t.secs[f][k] = (us * 1e-6) as f32;
            k += 1;
        }
        f += 1;
    }
    t
}

static TIMING: Timing = timing();

/// Per ring (ring 0 lowest), the laser of the ring and its timing for the 24 columns of a packet
/// (column j is firing j % 2 of block j / 2): fraction of the block step and seconds after the
/// block start. Built once per decoder.
pub(crate) struct RingTiming {
    laser: [usize; 16],
    frac: [[f32; 24]; 16],
    secs: [[f32; 24]; 16],
}

impl RingTiming {
    pub(crate) fn new(laser_of_ring: &[usize; 16]) -> RingTiming {
        let mut t = RingTiming { laser: [0; 16], frac: [[0.0; 24]; 16], secs: [[0.0; 24]; 16] };
        for (r, &k) in laser_of_ring.iter().enumerate() {
            let k = k % 16;
            t.laser[r] = k;
            for j in 0..24 {
                t.frac[r][j] = TIMING.frac[j % 2][k];
                t.secs[r][j] = TIMING.secs[j % 2][k];
            }
        }
        t
    }
}

/// Per column of a packet: the block's azimuth cos/sin and step (radians) and the time of the
/// block start from the frame start. Columns `lo..hi` go into the frame from builder column `col0`.
pub(crate) struct Run {
    lo: usize,
    hi: usize,
    col0: usize,
    rtype: u8,
    ca: [f32; 24],
    sa: [f32; 24],
    drad: [f32; 24],
    t_rel: [f32; 24],
}

impl Run {
    pub(crate) fn new() -> Run {
        Run {
            lo: 0,
            hi: 0,
            col0: 0,
            rtype: 0,
            ca: [0.0; 24],
            sa: [0.0; 24],
            drad: [0.0; 24],
            t_rel: [0.0; 24],
        }
    }
}

/// Decode a checked packet whose first firing happened at `t_packet` (absolute seconds).
pub(crate) fn decode(p: &[u8], head: &Header, t_packet: f64, dec: &mut PacketDecoder, out: &mut Vec<Frame>) {
    match <&[u8; PACKET_LEN]>::try_from(p) {
        Ok(p) if head.mode != ReturnMode::Dual => {
            let mut run = Run::new();
            plan_single(p, head, t_packet, dec, out, &mut run);
            write_run(p, &run, dec);
        }
        _ => decode_any(p, head, t_packet, dec, out),
    }
}

/// Single return, the hot path, first half: the blocks' columns are pushed and the run of the
/// packet's columns is set in `run`; [`write_run`] then computes each ring's row of the packet as one
/// vector over its columns, written straight into the frame. Columns before a frame cut are
/// written here.
pub(crate) fn plan_single(
    p: &[u8; PACKET_LEN],
    head: &Header,
    t_packet: f64,
    dec: &mut PacketDecoder,
    out: &mut Vec<Frame>,
    run: &mut Run,
) {
    run.rtype = if head.mode == ReturnMode::Last { rt::LAST } else { rt::STRONGEST };
    if !reference_path() && plan_whole(p, t_packet, dec, run) {
        return;
    }
    let trig = trig_table();
    (run.lo, run.hi, run.col0) = (0, 0, 0);
    for b in 0..BLOCKS {
        let az = azimuth(p, b);
        let measured = if b + 1 < BLOCKS {
            let next = azimuth(p, b + 1);
            dec.seam_step(az, next, step(az, next))
        } else {
            -1
        };
        let delta = if (0..=MAX_DELTA).contains(&measured) {
            dec.set_last_delta(measured as f32);
            measured as f32
        } else {
            dec.last_delta()
        };
        if dec.would_cut(az as u16, 1) {
            write_run(p, run, dec);
            run.lo = 2 * b;
        }
        dec.begin_block(az as u16, 1, out);
        let (ca, sa) = trig[az as usize % 36000];
        let drad = delta * (std::f32::consts::PI / 18000.0);
        let t_block = t_packet + b as f64 * BLOCK_US * 1e-6;
        let (_, builder) = dec.parts();
        for f in 0..2 {
            let az_col = ros_azimuth_deg(az as f32 + delta * TIMING.frac[f][0]);
            let col = builder.push_column_unfilled(az_col, t_block + f as f64 * FIRING_US * 1e-6);
            let j = (2 * b + f).min(23);
            if j == run.lo {
                run.col0 = col;
            }
            run.hi = j + 1;
            run.ca[j] = ca;
            run.sa[j] = sa;
            run.drad[j] = drad;
            run.t_rel[j] = (t_block - builder.t0) as f32;
        }
    }
}

/// [`plan_single`] for a packet that neither ends the frame nor makes it grow (all packets but a
/// few of each frame): the same steps and values, taken per packet instead of per block. Returns
/// false, having changed nothing, for any other packet.
fn plan_whole(p: &[u8; PACKET_LEN], t_packet: f64, dec: &mut PacketDecoder, run: &mut Run) -> bool {
    let az: [i32; BLOCKS] = std::array::from_fn(|b| azimuth(p, b));
    if !dec.takes_whole_packet(&az) {
        return false;
    }
    let mut delta = [0f32; BLOCKS];
    for b in 0..BLOCKS {
        let measured =
            if b + 1 < BLOCKS { dec.seam_step(az[b], az[b + 1], step(az[b], az[b + 1])) } else { -1 };
        delta[b] = if (0..=MAX_DELTA).contains(&measured) {
            dec.set_last_delta(measured as f32);
            measured as f32
        } else {
            dec.last_delta()
        };
    }
    let trig = trig_table();
    let (_, builder) = dec.parts();
    // simple loops over the packet's columns (j = 2b + f), which vectorise
    let az_col: [f32; 24] =
        std::array::from_fn(|j| az[j / 2] as f32 + delta[j / 2] * TIMING.frac[j % 2][0]).map(ros_azimuth_deg);
    let t0 = builder.t0;
    for j in 0..24 {
        run.drad[j] = delta[j / 2] * (std::f32::consts::PI / 18000.0);
        run.t_rel[j] = (t_packet + (j / 2) as f64 * BLOCK_US * 1e-6 - t0) as f32;
    }
    for b in 0..BLOCKS {
        let (ca, sa) = trig[az[b] as usize % 36000];
        (run.ca[2 * b], run.ca[2 * b + 1], run.sa[2 * b], run.sa[2 * b + 1]) = (ca, ca, sa, sa);
    }
    let Some(col0) = builder.push_columns_unfilled(&az_col) else { return false };
    (run.lo, run.hi, run.col0) = (0, 24, col0);
    true
}

/// Write the points of the run's columns into the frame, ring by ring.
fn write_run(p: &[u8; PACKET_LEN], run: &Run, dec: &mut PacketDecoder) {
    write_scan(&[p], std::slice::from_ref(run), dec)
}

/// Write the points of runs planned one after the other (`runs[i]` of `packets[i]`, nothing
/// pushed in between) into the frame. When the runs fill consecutive whole packets (a scan), each
/// ring's row is written in one sweep over all packets: one output stream per array at a time.
pub(crate) fn write_scan(packets: &[&[u8; PACKET_LEN]], runs: &[Run], dec: &mut PacketDecoder) {
    // (the one runtime choice of the crate, `kernels::isa`: `GLASSRS_ISA=portable` takes the
    // portable kernel on any CPU)
    #[cfg(target_arch = "x86_64")]
    if crate::kernels::isa() != crate::kernels::Isa::Portable && !reference_path() {
        // SAFETY: `isa()` is Avx2 or Avx512 only where the CPU has AVX2 (and more).
        return unsafe { write_scan_avx2(packets, runs, dec) };
    }
    write_scan_any::<false>(packets, runs, dec)
}

#[cfg(test)]
thread_local! {
    /// Tests set this to take the reference path: blocks planned one by one, the portable kernel
    /// (also on a CPU with AVX2).
    pub(crate) static REFERENCE_PATH: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[inline(always)]
fn reference_path() -> bool {
    #[cfg(test)]
    return REFERENCE_PATH.with(|c| c.get());
    #[cfg(not(test))]
    false
}

/// [`write_scan_any`] compiled for AVX2 (8 lanes) and reading the lasers' words with its gathers:
/// the same operations, so the same values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn write_scan_avx2(packets: &[&[u8; PACKET_LEN]], runs: &[Run], dec: &mut PacketDecoder) {
    write_scan_any::<true>(packets, runs, dec)
}

/// Bytes from laser 0's first distance byte of block 0 to the end of laser 0's last 4-byte word
/// of block 11, firing 1 (the span [`laser_words`] reads, shifted by 3 bytes per laser).
const LASER_SPAN: usize = (BLOCKS - 1) * BLOCK_LEN + 4 + 48 + 4;

/// Distance and reflectivity words of laser `k` (< 16) over the packet's 24 columns (column j
/// is firing j % 2 of block j / 2): one 4-byte load per point (distance in bytes 0-1,
/// reflectivity in byte 2; the top byte belongs to the next laser and is ignored). Laser 15's
/// span ends at byte 1201 of the 1206, so it is always inside the packet.
#[inline(always)]
fn laser_words(p: &[u8; PACKET_LEN], k: usize) -> [u32; 24] {
    let mut words = [0u32; 24];
    let Some(q) = laser_span(p, k) else { return words };
    for b in 0..BLOCKS {
        for f in 0..2 {
            let o = b * BLOCK_LEN + 48 * f;
            words[2 * b + f] = u32::from_le_bytes([q[o + 4], q[o + 5], q[o + 6], q[o + 7]]);
        }
    }
    words
}

/// The bytes [`laser_words`] reads for laser `k` (None for k ≥ 16, which callers never pass).
#[inline(always)]
fn laser_span(p: &[u8; PACKET_LEN], k: usize) -> Option<&[u8; LASER_SPAN]> {
    p.get(3 * k..).and_then(<[u8]>::first_chunk::<LASER_SPAN>)
}

/// One ring (laser `k`) of one packet, portable.
#[inline(always)]
fn ring_packet(
    run: &Run,
    ring: &RingConsts<'_>,
    p: &[u8; PACKET_LEN],
    k: usize,
    offsets: bool,
    out: &mut LanesMut<'_>,
) {
    let words = laser_words(p, k);
    if offsets {
        ring_kernel::<true>(run, ring, &words, out);
    } else {
        ring_kernel::<false>(run, ring, &words, out);
    }
}

/// Packets per group in [`write_scan_any`] (their bytes and runs take about 13 KB).
const GROUP: usize = 8;

#[inline(always)]
fn write_scan_any<const GATHER: bool>(packets: &[&[u8; PACKET_LEN]], runs: &[Run], dec: &mut PacketDecoder) {
    let (tables, builder, timing) = dec.vlp16_parts();
    if builder.returns != 1 || runs.is_empty() || packets.len() != runs.len() {
        return;
    }
    let col0 = runs[0].col0;
    let whole = runs.iter().enumerate().all(|(i, r)| r.lo == 0 && r.hi == 24 && r.col0 == col0 + 24 * i);
    let mut scratch = Lanes::new();
    // packets in groups that stay in the L1 cache while their 16 rows are written
    for (g, (runs_g, packets_g)) in runs.chunks(GROUP).zip(packets.chunks(GROUP)).enumerate() {
        for r in 0..16 {
            let k = timing.laser[r] % 16;
            let ring = RingConsts {
                frac: &timing.frac[r],
                secs: &timing.secs[r],
                off: (tables.off_cos_r[r], tables.off_sin_r[r]),
                el: (tables.cos_el_r[r], tables.sin_el_r[r]),
            };
            if whole {
                // the common case: whole packets, written straight into the frame's row
                let Some(row) = builder.row(r, col0 + 24 * GROUP * g, 24 * runs_g.len()) else { return };
                #[cfg(target_arch = "x86_64")]
                if GATHER {
                    // SAFETY: GATHER is true only in write_scan_avx2, run when the CPU has AVX2.
                    unsafe { avx2::ring_row(runs_g, packets_g, &ring, k, tables.has_offsets, row) };
                    continue;
                }
                for ((run, p), mut out) in runs_g.iter().zip(packets_g).zip(LanesMut::chunks(row)) {
                    ring_packet(run, &ring, p, k, tables.has_offsets, &mut out);
                }
            } else {
                for (run, p) in runs_g.iter().zip(packets_g) {
                    let (lo, hi) = (run.lo.min(24), run.hi.min(24));
                    if lo >= hi {
                        continue;
                    }
                    let Some(row) = builder.row(r, run.col0, hi - lo) else { return };
                    #[cfg(target_arch = "x86_64")]
                    if GATHER {
                        let one = std::slice::from_ref(run);
                        // SAFETY: as above.
                        unsafe {
                            avx2::ring_row(
                                one,
                                std::slice::from_ref(p),
                                &ring,
                                k,
                                tables.has_offsets,
                                scratch.as_row(),
                            )
                        };
                        scratch.copy_to(row, lo, hi);
                        continue;
                    }
                    if let Some(mut out) = LanesMut::chunks(scratch.as_row()).next() {
                        ring_packet(run, &ring, p, k, tables.has_offsets, &mut out);
                    }
                    scratch.copy_to(row, lo, hi);
                }
            }
        }
    }
    for run in runs {
        let n = run.hi.min(24).saturating_sub(run.lo.min(24));
        // SAFETY: every ring's row of columns col0..col0 + n of each run was written above
        // (single return: layer 0 is the only layer).
        unsafe { builder.set_filled(run.col0, run.col0 + n) };
    }
}

/// The constants of one ring: laser timing over the packet's columns, azimuth offset and
/// elevation (cos, sin), return type.
struct RingConsts<'a> {
    frac: &'a [f32; 24],
    secs: &'a [f32; 24],
    off: (f32, f32),
    el: (f32, f32),
}

/// One ring of a packet's 24 columns, for each per-point array (values to be written once).
struct Lanes {
    range: [Slot<f32>; 24],
    intensity: [Slot<f32>; 24],
    x: [Slot<f32>; 24],
    y: [Slot<f32>; 24],
    z: [Slot<f32>; 24],
    time: [Slot<f32>; 24],
    rtype: [Slot<u8>; 24],
}

struct LanesMut<'a> {
    range: &'a mut [Slot<f32>; 24],
    intensity: &'a mut [Slot<f32>; 24],
    x: &'a mut [Slot<f32>; 24],
    y: &'a mut [Slot<f32>; 24],
    z: &'a mut [Slot<f32>; 24],
    time: &'a mut [Slot<f32>; 24],
    rtype: &'a mut [Slot<u8>; 24],
}

impl Lanes {
    fn new() -> Lanes {
        let (f, u) = ([Slot::uninit(); 24], [Slot::uninit(); 24]);
        Lanes { range: f, intensity: f, x: f, y: f, z: f, time: f, rtype: u }
    }

    fn as_row(&mut self) -> Row<'_> {
        Row {
            range: &mut self.range,
            intensity: &mut self.intensity,
            x: &mut self.x,
            y: &mut self.y,
            z: &mut self.z,
            time: &mut self.time,
            rtype: &mut self.rtype,
        }
    }

    /// Copy columns `lo..hi` into a row of `hi - lo` columns.
    fn copy_to(&self, row: Row<'_>, lo: usize, hi: usize) {
        row.range.copy_from_slice(&self.range[lo..hi]);
        row.intensity.copy_from_slice(&self.intensity[lo..hi]);
        row.x.copy_from_slice(&self.x[lo..hi]);
        row.y.copy_from_slice(&self.y[lo..hi]);
        row.z.copy_from_slice(&self.z[lo..hi]);
        row.time.copy_from_slice(&self.time[lo..hi]);
        row.rtype.copy_from_slice(&self.rtype[lo..hi]);
    }
}

impl<'a> LanesMut<'a> {
    /// The row as consecutive 24-column arrays (a shorter tail is left out).
    fn chunks(row: Row<'a>) -> impl Iterator<Item = LanesMut<'a>> {
        let Row { range, intensity, x, y, z, time, rtype } = row;
        range
            .chunks_exact_mut(24)
            .zip(intensity.chunks_exact_mut(24))
            .zip(x.chunks_exact_mut(24))
            .zip(y.chunks_exact_mut(24))
            .zip(z.chunks_exact_mut(24))
            .zip(time.chunks_exact_mut(24))
            .zip(rtype.chunks_exact_mut(24))
            .filter_map(|((((((range, intensity), x), y), z), time), rtype)| {
                Some(LanesMut {
                    range: range.try_into().ok()?,
                    intensity: intensity.try_into().ok()?,
                    x: x.try_into().ok()?,
                    y: y.try_into().ok()?,
                    z: z.try_into().ok()?,
                    time: time.try_into().ok()?,
                    rtype: rtype.try_into().ok()?,
                })
            })
    }
}

/// The points of one ring over the packet's 24 columns (columns outside the run are computed
/// from stale values and not copied). Simple fixed-length loops: each one vectorises.
/// `OFFSETS`: the calibration has azimuth offsets (else the rotation by 0 is skipped).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // indexed loops over fixed-size arrays vectorise best
fn ring_kernel<const OFFSETS: bool>(
    run: &Run,
    ring: &RingConsts<'_>,
    words: &[u32; 24],
    out: &mut LanesMut<'_>,
) {
    let (oc, os) = ring.off;
    let (ce, se) = ring.el;
    let mut c = [0f32; 24];
    let mut s = [0f32; 24];
    let mut dist = [0u32; 24];
    let mut range = [0f32; 24];
    for j in 0..24 {
        let (cd, sd) = small_cos_sin(run.drad[j] * ring.frac[j]);
        let c1 = run.ca[j] * cd - run.sa[j] * sd;
        let s1 = run.sa[j] * cd + run.ca[j] * sd;
        (c[j], s[j]) = if OFFSETS { (c1 * oc + s1 * os, s1 * oc - c1 * os) } else { (c1, s1) };
    }
    for j in 0..24 {
        dist[j] = words[j] & 0xFFFF;
        range[j] = if dist[j] != 0 { dist[j] as i32 as f32 * DISTANCE_UNIT_M } else { f32::NAN };
    }
    for j in 0..24 {
        let xy = range[j] * ce;
        out.range[j] = Slot::new(range[j]);
        out.x[j] = Slot::new(xy * c[j]);
        out.y[j] = Slot::new(-xy * s[j]);
        out.z[j] = Slot::new(range[j] * se);
    }
    for j in 0..24 {
        let refl = ((words[j] >> 16) & 0xFF) as i32 as f32;
        out.intensity[j] = Slot::new(if dist[j] != 0 { refl } else { 0.0 });
        out.time[j] = Slot::new(run.t_rel[j] + ring.secs[j]);
    }
    let rtype = u32::from(run.rtype);
    for j in 0..24 {
        // 1 where there is a return, by arithmetic (dist ≤ 0xFFFF), so that the narrow store stays
        // a vector operation
        let has = (dist[j] + 0xFFFF) >> 16;
        out.rtype[j] = Slot::new((has.wrapping_neg() & rtype) as u8);
    }
}

/// Any mode (dual return above all), point by point.
fn decode_any(p: &[u8], head: &Header, t_packet: f64, dec: &mut PacketDecoder, out: &mut Vec<Frame>) {
    let dual = head.mode == ReturnMode::Dual;
    let stride = if dual { 2 } else { 1 };
    let groups = BLOCKS / stride;
    let trig = trig_table();
    let single_rt = if head.mode == ReturnMode::Last { rt::LAST } else { rt::STRONGEST };
    for g in 0..groups {
        let b = g * stride;
        let az = azimuth(p, b);
        let mut delta = if g + 1 < groups {
            let next = azimuth(p, b + stride);
            dec.seam_step(az, next, step(az, next))
        } else {
            -1
        };
        if !(0..=MAX_DELTA).contains(&delta) {
            delta = -1;
        }
        let delta = if delta >= 0 {
            if g + 1 < groups {
                dec.set_last_delta(delta as f32);
            }
            delta as f32
        } else {
            dec.last_delta()
        };
        dec.begin_block(az as u16, stride, out);
        let (ca, sa) = trig[az as usize % 36000];
        let drad = delta * (std::f32::consts::PI / 18000.0);
        let t_block = t_packet + g as f64 * BLOCK_US * 1e-6;
        for f in 0..2 {
            let az_col = ros_azimuth_deg(az as f32 + delta * TIMING.frac[f][0]);
            let t_firing = t_block + f as f64 * FIRING_US * 1e-6;
            let (tables, builder) = dec.parts();
            let col = builder.push_column(az_col, t_firing);
            let t_rel = (t_block - builder.t0) as f32;
            let layer1 = 16 * builder.cap();
            let cap = builder.cap();
            let mut cells = builder.cells();
            let base = b * BLOCK_LEN + 4 + f * 48;
            let (Some(last), Some(strong)) = (
                p.get(base..base + 48),
                p.get(base + BLOCK_LEN..base + BLOCK_LEN + 48).or(p.get(base..base + 48)),
            ) else {
                continue;
            };
            for k in 0..16 {
                let (cd, sd) = small_cos_sin(drad * TIMING.frac[f][k]);
                let mut c = ca * cd - sa * sd;
                let mut s = sa * cd + ca * sd;
                if tables.has_offsets {
                    let (oc, os) = (tables.off_cos[k], tables.off_sin[k]);
                    let c2 = c * oc + s * os;
                    s = s * oc - c * os;
                    c = c2;
                }
                let time = t_rel + TIMING.secs[f][k];
                let i = tables.ring[k] * cap + col;
                let (ce, se) = (tables.cos_el[k], tables.sin_el[k]);
                let point = |d: u16, refl: u8, rtype: u8| -> Pt {
                    if d == 0 {
                        return Pt::none(time);
                    }
                    let r = d as f32 * DISTANCE_UNIT_M;
                    let xy = r * ce;
                    Pt { range: r, intensity: refl as f32, x: xy * c, y: -xy * s, z: r * se, time, rtype }
                };
                let (dl, il) = (u16::from_le_bytes([last[3 * k], last[3 * k + 1]]), last[3 * k + 2]);
                if !dual {
                    cells.put(i, point(dl, il, single_rt));
                    continue;
                }
                // dual: block b = last echo, block b + 1 = strongest (or second strongest)
                let (ds, is) = (u16::from_le_bytes([strong[3 * k], strong[3 * k + 1]]), strong[3 * k + 2]);
                let (p0, p1) = if dl == ds || ds == 0 {
                    (point(dl, il, rt::STRONGEST_AND_LAST), Pt::none(time))
                } else if dl == 0 {
                    (point(ds, is, rt::STRONGEST_AND_LAST), Pt::none(time))
                } else if il > is || (il == is && dl < ds) {
                    (point(dl, il, rt::STRONGEST_AND_LAST), point(ds, is, rt::SECOND_STRONGEST))
                } else {
                    (point(ds, is, rt::STRONGEST), point(dl, il, rt::LAST))
                };
                cells.put(i, p0);
                cells.put(i + layer1, p1);
            }
        }
    }
}

/// The single-return kernel in AVX2 intrinsics: [`ring_kernel`]'s operations in the same order
/// (no fused multiply-adds), so the same values, with the lasers' words read by gathers and every
/// intermediate kept in registers.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{RingConsts, Row, Run, BLOCK_LEN, DISTANCE_UNIT_M, LASER_SPAN, PACKET_LEN};
    use std::arch::x86_64::*;

    /// Byte offsets, from the start of laser 0's span, of the words of columns `8v..8v + 8`
    /// (column j is firing j % 2 of block j / 2).
    const fn offsets() -> [[i32; 8]; 3] {
        let mut o = [[0; 8]; 3];
        let mut j = 0;
        while j < 24 {
            o[j / 8][j % 8] = ((j / 2) * BLOCK_LEN + 48 * (j % 2) + 4) as i32;
            j += 1;
        }
        o
    }
    static WORD_OFFSETS: [[i32; 8]; 3] = offsets();

    /// Byte k of entry m is 1 when bit k of m is set: the has-a-return flags of 8 columns from
    /// their bit mask.
    const fn flag_bytes() -> [u64; 256] {
        let mut t = [0u64; 256];
        let mut m = 0;
        while m < 256 {
            let mut k = 0;
            while k < 8 {
                if m & (1 << k) != 0 {
                    t[m] |= 1 << (8 * k);
                }
                k += 1;
            }
            m += 1;
        }
        t
    }
    static FLAGS: [u64; 256] = flag_bytes();

    /// One ring (laser `k`) of consecutive packets (`runs[i]` of `packets[i]`, all 24 columns
    /// of each) into `row`, whose arrays hold 24 columns per packet (shorter rows: nothing is
    /// written).
    #[target_feature(enable = "avx2")]
    pub(super) fn ring_row(
        runs: &[Run],
        packets: &[&[u8; PACKET_LEN]],
        ring: &RingConsts<'_>,
        k: usize,
        offsets: bool,
        row: Row<'_>,
    ) {
        if offsets {
            ring_row_with::<true>(runs, packets, ring, k, row)
        } else {
            ring_row_with::<false>(runs, packets, ring, k, row)
        }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn ring_row_with<const OFFSETS: bool>(
        runs: &[Run],
        packets: &[&[u8; PACKET_LEN]],
        ring: &RingConsts<'_>,
        k: usize,
        row: Row<'_>,
    ) {
        let n = 24 * runs.len().min(packets.len());
        let Row { range, intensity, x, y, z, time, rtype } = row;
        let lens = [range.len(), intensity.len(), x.len(), y.len(), z.len(), time.len(), rtype.len()];
        if lens.iter().any(|&l| l < n) {
            return;
        }
        // MaybeUninit<T> has the layout of T; every store below is at an index < n.
        let out = [range, intensity, x, y, z, time].map(|a| a.as_mut_ptr() as *mut f32);
        let out_rtype = rtype.as_mut_ptr() as *mut u8;
        let ld = |a: &[f32; 24], j0: usize| -> __m256 {
            // SAFETY: j0 ≤ 16, so the 8 floats at j0 lie inside the 24.
            unsafe { _mm256_loadu_ps(a.as_ptr().add(j0)) }
        };
        let (one, half, c24) = (_mm256_set1_ps(1.0), _mm256_set1_ps(0.5), _mm256_set1_ps(1.0 / 24.0));
        let (c6, c120) = (_mm256_set1_ps(1.0 / 6.0), _mm256_set1_ps(1.0 / 120.0));
        let (oc, os) = (_mm256_set1_ps(ring.off.0), _mm256_set1_ps(ring.off.1));
        let (ce, se) = (_mm256_set1_ps(ring.el.0), _mm256_set1_ps(ring.el.1));
        let unit = _mm256_set1_ps(DISTANCE_UNIT_M);
        let nan = _mm256_set1_ps(f32::NAN);
        let sign = _mm256_set1_ps(-0.0);
        let low16 = _mm256_set1_epi32(0xFFFF);
        let low8 = _mm256_set1_epi32(0xFF);
        let idx = WORD_OFFSETS.map(|o| {
            // SAFETY: an [i32; 8] is 32 readable bytes (an unaligned load).
            unsafe { _mm256_loadu_si256(o.as_ptr() as *const __m256i) }
        });
        let k = k % 16;
        for (i, (run, p)) in runs.iter().zip(packets).enumerate() {
            // laser k's words start 3k bytes into the packet; LASER_SPAN bytes from there lie
            // inside it (3 · 15 + LASER_SPAN = 1201 ≤ 1206)
            const _: () = assert!(3 * 15 + LASER_SPAN <= PACKET_LEN);
            // SAFETY: 3k ≤ 45 < PACKET_LEN.
            let base = unsafe { p.as_ptr().add(3 * k) } as *const i32;
            let rtype = u64::from(run.rtype);
            for (v, idx) in idx.iter().enumerate() {
                let j0 = 8 * v;
                // SAFETY: every offset is at most 11 · 100 + 48 + 4 and each read takes 4 bytes,
                // so every read ends inside the LASER_SPAN bytes from `base` (the gather reads
                // unaligned).
                let w = unsafe { _mm256_i32gather_epi32::<1>(base, *idx) };
                let dist = _mm256_and_si256(w, low16);
                let none = _mm256_castsi256_ps(_mm256_cmpeq_epi32(dist, _mm256_setzero_si256()));
                let range = _mm256_blendv_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(dist), unit), nan, none);
                // the laser's azimuth: the block's, turned by the small angle d (small_cos_sin)
                let d = _mm256_mul_ps(ld(&run.drad, j0), ld(ring.frac, j0));
                let d2 = _mm256_mul_ps(d, d);
                let cd = _mm256_sub_ps(one, _mm256_mul_ps(d2, _mm256_sub_ps(half, _mm256_mul_ps(d2, c24))));
                let sd = _mm256_mul_ps(
                    d,
                    _mm256_sub_ps(one, _mm256_mul_ps(d2, _mm256_sub_ps(c6, _mm256_mul_ps(d2, c120)))),
                );
                let (ca, sa) = (ld(&run.ca, j0), ld(&run.sa, j0));
                let mut c = _mm256_sub_ps(_mm256_mul_ps(ca, cd), _mm256_mul_ps(sa, sd));
                let mut s = _mm256_add_ps(_mm256_mul_ps(sa, cd), _mm256_mul_ps(ca, sd));
                if OFFSETS {
                    let c2 = _mm256_add_ps(_mm256_mul_ps(c, oc), _mm256_mul_ps(s, os));
                    s = _mm256_sub_ps(_mm256_mul_ps(s, oc), _mm256_mul_ps(c, os));
                    c = c2;
                }
                let xy = _mm256_mul_ps(range, ce);
                let refl = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32::<16>(w), low8));
                let values = [
                    range,
                    _mm256_andnot_ps(none, refl),
                    _mm256_mul_ps(xy, c),
                    _mm256_mul_ps(_mm256_xor_ps(xy, sign), s),
                    _mm256_mul_ps(range, se),
                    _mm256_add_ps(ld(&run.t_rel, j0), ld(ring.secs, j0)),
                ];
                let o = 24 * i + j0;
                for (ptr, val) in out.iter().zip(values) {
                    // SAFETY: o + 8 ≤ n, within every array's length (checked above).
                    unsafe { _mm256_storeu_ps(ptr.add(o), val) };
                }
                // each flag byte is 0 or 1, so the product holds rtype (< 256) in every flagged byte
                let has = (!_mm256_movemask_ps(none) & 0xFF) as usize;
                let flags = FLAGS[has].wrapping_mul(rtype);
                // SAFETY: o + 8 ≤ n, within the return-type array; an unaligned write of 8 bytes.
                unsafe { std::ptr::write_unaligned(out_rtype.add(o) as *mut u64, flags) };
            }
        }
    }
}
