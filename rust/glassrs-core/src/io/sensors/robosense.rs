//! RoboSense RS-LiDAR-16 MSOP and DIFOP packets (from the RS-LiDAR-16 user guide and the public
//! rslidar_sdk driver).
//!
//! MSOP, 1248 bytes: 42-byte header (id 55 AA 05 0A 5A A5 50 A0, 12 reserved bytes, time
//! year-2000 / month / day / hour / minute / second / u16 ms / u16 µs, all big-endian), 12 blocks
//! of {FF EE, u16 BE azimuth in 0.01°, 32 × {u16 BE distance in 5 mm, u8 intensity}}, 6-byte tail.
//! Single return: channels 0–15 and 16–31 are two firings (block period 111 µs); dual return:
//! one firing per block (55.5 µs), channels 16–31 the second echo. Channel k of a firing fires
//! k·2.8 µs after its start (rs_driver's table). Elevations are
//! not interleaved: channels 0–7 = −15…−1°, 8–15 = +15…+1°. Ranges outside 0.4–230 m are no
//! return. DIFOP (A5 FF 00 5A 11 11 55 55) byte 300 holds the return mode (0 dual, 1 strongest,
//! 2 last). The lens offset of rs_driver (RX = 3.8 cm) is not applied: points are on the beam
//! from the rotation axis.

use super::rows::{ros_azimuth_deg, small_cos_sin, trig_table, Pt};
use super::{be16, check_blocks, PacketDecoder, ReturnMode};
use crate::error::{Error, Result};
use crate::frame::{return_type as rt, Frame};

/// UDP payload size of MSOP and DIFOP packets.
pub const PACKET_LEN: usize = 1248;
/// Default UDP port of MSOP (point) packets.
pub const MSOP_PORT: u16 = 6699;
/// Default UDP port of DIFOP (device info) packets.
pub const DIFOP_PORT: u16 = 7788;
/// MSOP header id.
pub const MSOP_ID: [u8; 8] = [0x55, 0xAA, 0x05, 0x0A, 0x5A, 0xA5, 0x50, 0xA0];
/// DIFOP header id.
pub const DIFOP_ID: [u8; 8] = [0xA5, 0xFF, 0x00, 0x5A, 0x11, 0x11, 0x55, 0x55];
/// Offset of the return-mode byte in a DIFOP packet.
pub const DIFOP_RETURN_MODE: usize = 300;
/// Bytes before the first block.
pub const HEADER_LEN: usize = 42;
/// Blocks per packet, bytes per block.
pub const BLOCKS: usize = 12;
pub const BLOCK_LEN: usize = 100;
/// Distance unit, metres.
pub const DISTANCE_UNIT_M: f32 = 0.005;
/// Valid range, metres.
pub const MIN_RANGE_M: f32 = 0.4;
pub const MAX_RANGE_M: f32 = 230.0;
/// Microseconds per firing of the 16 channels.
pub const FIRING_US: f64 = 55.5;
/// Firing time of each channel within its firing, µs (rs_driver's table).
pub const CHANNEL_US: [f64; 16] =
    [0.0, 2.8, 5.6, 8.4, 11.2, 14.0, 16.8, 19.6, 22.4, 25.2, 28.0, 30.8, 33.6, 36.4, 39.2, 42.0];
/// Factory elevations by channel.
pub const DEFAULT_ELEVATION_DEG: [f32; 16] =
    [-15.0, -13.0, -11.0, -9.0, -7.0, -5.0, -3.0, -1.0, 15.0, 13.0, 11.0, 9.0, 7.0, 5.0, 3.0, 1.0];
const MAX_DELTA: i32 = 200;

/// What [`check`] learnt of an MSOP packet.
#[derive(Debug, Clone, Copy)]
pub struct Header {
    /// Sensor time of the packet (seconds since 1970, UTC), when the header's date is valid.
    pub sensor_time: Option<f64>,
}

/// Days from 1970-01-01 to a civil date (proleptic Gregorian).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The header time (bytes 20–29), or None when it is not a valid date.
pub fn header_time(p: &[u8]) -> Option<f64> {
    let t = p.get(20..30)?;
    let (y, mo, d, h, mi, s) = (t[0] as i64 + 2000, t[1] as i64, t[2] as i64, t[3], t[4], t[5]);
    let ms = be16(t, 6) as f64;
    let us = be16(t, 8) as f64;
    if !(1..=12).contains(&mo)
        || !(1..=31).contains(&d)
        || h > 23
        || mi > 59
        || s > 60
        || ms >= 1000.0
        || us >= 1000.0
    {
        return None;
    }
    let days = days_from_civil(y, mo, d);
    Some(days as f64 * 86400.0 + h as f64 * 3600.0 + mi as f64 * 60.0 + s as f64 + ms * 1e-3 + us * 1e-6)
}

/// Bytes 20–29 of an MSOP header for absolute time `t` (seconds since 1970, years 2000–2255).
pub fn encode_header_time(t: f64, out: &mut [u8]) {
    let secs = t.floor();
    let frac = t - secs;
    let days = (secs / 86400.0).floor() as i64;
    let sod = (secs as i64 - days * 86400) as u32;
    // civil from days (inverse of days_from_civil)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    let mut us_total = (frac * 1e6).round() as u32;
    if us_total >= 1_000_000 {
        us_total = 999_999;
    }
    out[0] = (y - 2000).clamp(0, 255) as u8;
    out[1] = m as u8;
    out[2] = d as u8;
    out[3] = (sod / 3600) as u8;
    out[4] = (sod / 60 % 60) as u8;
    out[5] = (sod % 60) as u8;
    out[6..8].copy_from_slice(&((us_total / 1000) as u16).to_be_bytes());
    out[8..10].copy_from_slice(&((us_total % 1000) as u16).to_be_bytes());
}

/// Validate a 1248-byte MSOP payload: header id, block flags, azimuths ≤ 36000.
pub fn check(p: &[u8]) -> Result<Header> {
    if p.len() != PACKET_LEN {
        return Err(Error::format(format!(
            "RS-16 MSOP packet: expected {PACKET_LEN} bytes, got {}",
            p.len()
        )));
    }
    if p[..8] != MSOP_ID {
        return Err(Error::format(format!(
            "RS-16 MSOP packet: header id {:02X?}, expected 55 AA 05 0A 5A A5 50 A0",
            &p[..8]
        )));
    }
    check_blocks(p, "RS-16 MSOP packet", HEADER_LEN, BLOCK_LEN, BLOCKS, be16)?;
    Ok(Header { sensor_time: header_time(p) })
}

/// Return mode announced by a DIFOP packet, None when the byte is unknown or the id differs.
pub fn difop_return_mode(p: &[u8]) -> Option<ReturnMode> {
    if p.len() != PACKET_LEN || p[..8] != DIFOP_ID {
        return None;
    }
    match p[DIFOP_RETURN_MODE] {
        0 => Some(ReturnMode::Dual),
        1 => Some(ReturnMode::Strongest),
        2 => Some(ReturnMode::Last),
        _ => None,
    }
}

struct Timing {
    /// fraction of the block's azimuth step, per channel 0..32, single and dual
    frac_single: [f32; 32],
    frac_dual: [f32; 16],
    secs_single: [f32; 32],
    secs_dual: [f32; 16],
}

const fn timing() -> Timing {
    let mut t =
        Timing { frac_single: [0.0; 32], frac_dual: [0.0; 16], secs_single: [0.0; 32], secs_dual: [0.0; 16] };
    let mut c = 0;
    while c < 32 {
        let us = CHANNEL_US[c % 16] + (c / 16) as f64 * FIRING_US;
        t.frac_single[c] = (us / (2.0 * FIRING_US)) as f32;
        t.secs_single[c] = (us * 1e-6) as f32;
        if c < 16 {
            t.frac_dual[c] = (CHANNEL_US[c] / FIRING_US) as f32;
            t.secs_dual[c] = (CHANNEL_US[c] * 1e-6) as f32;
        }
        c += 1;
    }
    t
}

static TIMING: Timing = timing();

#[inline(always)]
fn azimuth(p: &[u8], b: usize) -> i32 {
    be16(p, HEADER_LEN + b * BLOCK_LEN + 2) as i32
}

/// Decode a checked MSOP packet whose first firing happened at `t_packet`.
pub(crate) fn decode(
    p: &[u8],
    mode: ReturnMode,
    t_packet: f64,
    dec: &mut PacketDecoder,
    out: &mut Vec<Frame>,
) {
    let dual = mode == ReturnMode::Dual;
    let returns = if dual { 2 } else { 1 };
    let trig = trig_table();
    let single_rt = if mode == ReturnMode::Last { rt::LAST } else { rt::STRONGEST };
    let block_us = if dual { FIRING_US } else { 2.0 * FIRING_US };
    for b in 0..BLOCKS {
        let az = azimuth(p, b);
        let measured = if b + 1 < BLOCKS {
            let next = azimuth(p, b + 1);
            dec.seam_step(az, next, (next - az).rem_euclid(36000))
        } else {
            -1
        };
        let delta = if (0..=MAX_DELTA).contains(&measured) {
            dec.set_last_delta(measured as f32);
            measured as f32
        } else {
            dec.last_delta()
        };
        dec.begin_block(az as u16, returns, out);
        let (ca, sa) = trig[az as usize % 36000];
        let drad = delta * (std::f32::consts::PI / 18000.0);
        let t_block = t_packet + b as f64 * block_us * 1e-6;
        let firings = if dual { 1 } else { 2 };
        for f in 0..firings {
            let (tables, builder) = dec.parts();
            let frac0 = if dual { 0.0 } else { TIMING.frac_single[f * 16] };
            let col = builder.push_column(
                ros_azimuth_deg(az as f32 + delta * frac0),
                t_block + f as f64 * FIRING_US * 1e-6,
            );
            let t_rel = (t_block - builder.t0) as f32;
            let cap = builder.cap();
            let layer1 = 16 * cap;
            let mut cells = builder.cells();
            for k in 0..16 {
                let c_idx = f * 16 + k;
                let (frac, secs) = if dual {
                    (TIMING.frac_dual[k], TIMING.secs_dual[k])
                } else {
                    (TIMING.frac_single[c_idx], TIMING.secs_single[c_idx])
                };
                let (cd, sd) = small_cos_sin(drad * frac);
                let mut c = ca * cd - sa * sd;
                let mut s = sa * cd + ca * sd;
                if tables.has_offsets {
                    let (oc, os) = (tables.off_cos[k], tables.off_sin[k]);
                    let c2 = c * oc + s * os;
                    s = s * oc - c * os;
                    c = c2;
                }
                let time = t_rel + secs;
                let (ce, se) = (tables.cos_el[k], tables.sin_el[k]);
                let i = tables.ring[k] * cap + col;
                let o = HEADER_LEN + b * BLOCK_LEN + 4 + c_idx * 3;
                let point = |d: u16, inten: u8, rtype: u8| -> Pt {
                    let r = d as f32 * DISTANCE_UNIT_M;
                    if !(MIN_RANGE_M..=MAX_RANGE_M).contains(&r) {
                        return Pt::none(time);
                    }
                    let xy = r * ce;
                    Pt { range: r, intensity: inten as f32, x: xy * c, y: -xy * s, z: r * se, time, rtype }
                };
                if !dual {
                    cells.put(i, point(be16(p, o), p[o + 2], single_rt));
                    continue;
                }
                let o2 = o + 16 * 3;
                let (d1, i1, d2, i2) = (be16(p, o), p[o + 2], be16(p, o2), p[o2 + 2]);
                let v1 = point(d1, i1, rt::STRONGEST);
                let v2 = point(d2, i2, rt::LAST);
                let (p0, p1) = match (v1.range.is_finite(), v2.range.is_finite()) {
                    (true, true) if d1 != d2 => (v1, v2),
                    (true, _) => (Pt { rtype: rt::STRONGEST_AND_LAST, ..v1 }, Pt::none(time)),
                    (false, true) => (Pt { rtype: rt::STRONGEST_AND_LAST, ..v2 }, Pt::none(time)),
                    (false, false) => (Pt::none(time), Pt::none(time)),
                };
                cells.put(i, p0);
                cells.put(i + layer1, p1);
            }
        }
    }
}
