//! Velodyne VLP-16 data packets (DESIGN.md §3).
//!
//! 1206 bytes: 12 blocks of 100 bytes (flag FF EE, u16 LE azimuth in 0.01°, 32 × {u16 LE distance
//! in 2 mm, u8 reflectivity}), u32 LE timestamp (µs past the hour), return-mode byte (0x37
//! strongest, 0x38 last, 0x39 dual), product byte (not checked: 0x22 VLP-16, 0x21 seen too).
//! A block holds two firings of the 16 lasers; laser k of firing f fires k·2.304 + f·55.296 µs
//! after the block start and its azimuth is interpolated with the block's azimuth step Δ:
//! α = α_block + Δ·(k·2.304 + f·55.296)/110.592. Dual mode: blocks 2p (last echo) and 2p+1
//! (strongest, or second strongest when the strongest is the last) share one azimuth.

use super::assemble::{ros_azimuth_deg, small_cos_sin, trig_table, Pt};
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

/// Per packet: laser id of each ring lane and the timing tables in ring order.
struct Lanes {
    laser: [usize; 16],
    frac: [[f32; 16]; 2],
    secs: [[f32; 16]; 2],
}

/// Decode a checked packet whose first firing happened at `t_packet` (absolute seconds).
pub(crate) fn decode(p: &[u8], head: &Header, t_packet: f64, dec: &mut PacketDecoder, out: &mut Vec<Frame>) {
    if head.mode != ReturnMode::Dual && p.len() == PACKET_LEN {
        decode_single(p, head, t_packet, dec, out);
    } else {
        decode_any(p, head, t_packet, dec, out);
    }
}

/// Single return, the hot path: per firing the 16 lasers are computed branch-free into a
/// packet-wide tile, which is copied into the frame row by row.
fn decode_single(p: &[u8], head: &Header, t_packet: f64, dec: &mut PacketDecoder, out: &mut Vec<Frame>) {
    let trig = trig_table();
    let rtype = if head.mode == ReturnMode::Last { rt::LAST } else { rt::STRONGEST };
    let mut tile = dec.take_tile();
    tile.n = 0;
    // ring-ordered lane tables, once per packet (not per firing)
    let mut lanes = Lanes { laser: [0; 16], frac: [[0.0; 16]; 2], secs: [[0.0; 16]; 2] };
    {
        let (tables, _) = dec.parts();
        for (r, &k) in tables.laser_of_ring.iter().enumerate() {
            let k = k % 16;
            lanes.laser[r] = k;
            for f in 0..2 {
                lanes.frac[f][r] = TIMING.frac[f][k];
                lanes.secs[f][r] = TIMING.secs[f][k];
            }
        }
    }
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
            let (_, builder) = dec.parts();
            builder.flush(&mut tile);
        }
        dec.begin_block(az as u16, 1, out);
        let (ca, sa) = trig[az as usize % 36000];
        let drad = delta * (std::f32::consts::PI / 18000.0);
        let t_block = t_packet + b as f64 * BLOCK_US * 1e-6;
        let (tables, builder) = dec.parts();
        for f in 0..2 {
            let az_col = ros_azimuth_deg(az as f32 + delta * TIMING.frac[f][0]);
            let col = builder.push_column(az_col, t_block + f as f64 * FIRING_US * 1e-6);
            if tile.n == 0 {
                tile.col0 = col;
            }
            let j = tile.n;
            tile.n += 1;
            let t_rel = (t_block - builder.t0) as f32;
            let base = b * BLOCK_LEN + 4 + f * 48;
            let Some(raw) = p.get(base..base + 48) else { continue };
            // lanes in ring order: ring r is laser laser_of_ring[r]
            let mut dist = [0u16; 16];
            let mut refl = [0u8; 16];
            let (frac, secs) = (&lanes.frac[f], &lanes.secs[f]);
            for (r, &k) in lanes.laser.iter().enumerate() {
                dist[r] = u16::from_le_bytes([raw[3 * k], raw[3 * k + 1]]);
                refl[r] = raw[3 * k + 2];
            }
            let j = j.min(23);
            let (range, inten, xs, ys, zs, time, rts) = (
                &mut tile.range[j],
                &mut tile.intensity[j],
                &mut tile.x[j],
                &mut tile.y[j],
                &mut tile.z[j],
                &mut tile.time[j],
                &mut tile.rtype[j],
            );
            // simple loops over the 16 lasers, each one vectorised: no branches, no scatter
            let mut c = [0f32; 16];
            let mut sn = [0f32; 16];
            for k in 0..16 {
                let d = drad * frac[k];
                let d2 = d * d;
                let cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0));
                let sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)));
                let c1 = ca * cd - sa * sd;
                let s1 = sa * cd + ca * sd;
                c[k] = c1 * tables.off_cos_r[k] + s1 * tables.off_sin_r[k];
                sn[k] = s1 * tables.off_cos_r[k] - c1 * tables.off_sin_r[k];
            }
            let mut r = [0f32; 16];
            for k in 0..16 {
                r[k] = dist[k] as f32 * DISTANCE_UNIT_M;
            }
            for k in 0..16 {
                range[k] = if dist[k] != 0 { r[k] } else { f32::NAN };
            }
            for k in 0..16 {
                let xy = range[k] * tables.cos_el_r[k];
                xs[k] = xy * c[k];
                ys[k] = -xy * sn[k];
                zs[k] = range[k] * tables.sin_el_r[k];
            }
            for k in 0..16 {
                inten[k] = if dist[k] != 0 { refl[k] as f32 } else { 0.0 };
                rts[k] = if dist[k] != 0 { rtype } else { 0 };
                time[k] = t_rel + secs[k];
            }
        }
    }
    let (_, builder) = dec.parts();
    builder.flush(&mut tile);
    dec.put_tile(tile);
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
