//! The inverse of the decoders: a [`Frame`] back into VLP-16 data packets or RS-16 MSOP packets
//! (and a pcap of them), exact within the distance quantisation (2 mm VLP-16, 5 mm RS-16).
//!
//! What the frame must be: 16 rings whose elevations are the calibration's (within 0.05°); columns
//! that follow the sensor's firing order (VLP-16: two firings per block, the second one Δ/2 after
//! the first; RS-16 single return likewise, dual: one firing per block); column azimuths in ROS
//! degrees. Only ranges, intensities, column azimuths and times are written: the decoder
//! recomputes x/y/z by its per-laser azimuth interpolation. Per packet: 24 columns (single
//! return) or 12 (dual, `returns = 2`). [`write_pcap`] streams consecutive frames' firings
//! continuously (packets straddle frame boundaries; only the capture's last packet is padded);
//! [`encode_packets`] encodes one frame and pads its own last packet. Padding firings are no
//! return. The packet time is the timestamp of the frame of the packet's first column plus that
//! column's time offset (ring of laser 0). Dual frames: layer 0 holds the
//! strongest echo, layer 1 the other one (NaN when there is a single echo), as the decoder writes.

use std::path::Path;

use super::{robosense, velodyne, Calibration, ReturnMode, Sensor};
use crate::error::{Error, Result};
use crate::frame::{return_type as rt, Frame};
use crate::io::pcap::PcapWriter;

/// One encoded packet: the time of its first firing (seconds, absolute like the frame timestamp)
/// and its UDP payload.
#[derive(Debug, Clone)]
pub struct Packet {
    pub time: f64,
    pub payload: Vec<u8>,
}

fn check_frame(frame: &Frame, cal: &Calibration) -> Result<()> {
    frame.validate()?;
    if frame.rings != 16 {
        return Err(Error::input("frame.rings", "16 (VLP-16 / RS-16)", frame.rings));
    }
    let want = cal.ring_elevations();
    for (r, (&a, &b)) in frame.elevation_deg.iter().zip(&want).enumerate() {
        if (a - b).abs() > 0.05 {
            return Err(Error::input(
                &format!("frame.elevation_deg[{r}]"),
                format!("the sensor's elevation {b}° (within 0.05°)"),
                a,
            ));
        }
    }
    if frame.columns == 0 {
        return Err(Error::input("frame.columns", "at least 1", 0));
    }
    Ok(())
}

/// Sensor azimuth (clockwise, 0.01° units) of every column of `cols`, padded to `n` columns with
/// the last step. `wrap`: the padding may pass 360° (one frame); otherwise it stops just before
/// the wrap (a stream: no azimuth decrease, so the decoder starts no frame in the padding).
fn column_alphas(frames: &[&Frame], cols: &[(usize, usize)], n: usize, wrap: bool) -> Vec<f64> {
    let mut a: Vec<f64> = cols
        .iter()
        .map(|&(f, c)| (360.0 - frames[f].azimuth_deg[c] as f64).rem_euclid(360.0) * 100.0)
        .collect();
    let step = if a.len() >= 2 { (a[a.len() - 1] - a[a.len() - 2]).rem_euclid(36000.0) } else { 20.0 };
    let step = if step > 200.0 { 20.0 } else { step };
    while a.len() < n {
        let last = a[a.len() - 1];
        let next = last + step;
        a.push(if wrap {
            next.rem_euclid(36000.0)
        } else if next.round() < 36000.0 {
            next
        } else {
            last
        });
    }
    a
}

fn quantise(range: f32, unit: f32) -> u16 {
    if !(range.is_finite() && range > 0.0) {
        return 0;
    }
    (range / unit).round().clamp(1.0, 65535.0) as u16
}

fn intensity_u8(v: f32) -> u8 {
    if v.is_finite() {
        v.round().clamp(0.0, 255.0) as u8
    } else {
        0
    }
}

struct Cell {
    d: u16,
    i: u8,
}

/// Encode `frame` as data packets of `sensor` (factory calibration unless given). A last
/// incomplete packet is padded with no-return firings whose azimuth continues the last step (past
/// 360° if need be): decoded on its own with `decode_scan` the frame gets those extra columns.
pub fn encode_packets(
    frame: &Frame,
    sensor: Sensor,
    calibration: Option<&Calibration>,
) -> Result<Vec<Packet>> {
    encode_stream(&[frame], sensor, calibration, true, 0)
}

/// Encode consecutive `frames` (same return mode) as one continuous stream of firings chunked
/// into packets: a packet may hold the end of one frame and the start of the next, as a real
/// sensor sends them. Only the last packet is padded (see [`column_alphas`] for `wrap`); `counter`
/// is the RS-16 packet counter of the first packet.
#[allow(clippy::needless_range_loop)]
fn encode_stream(
    frames: &[&Frame],
    sensor: Sensor,
    calibration: Option<&Calibration>,
    wrap: bool,
    counter: usize,
) -> Result<Vec<Packet>> {
    let default = sensor.default_calibration();
    let cal = calibration.unwrap_or(&default);
    cal.validate()?;
    for f in frames {
        check_frame(f, cal)?;
    }
    let Some(frame0) = frames.first() else {
        return Ok(Vec::new());
    };
    let dual = frame0.returns == 2;
    let mode = if dual {
        ReturnMode::Dual
    } else if frame0.return_type.contains(&rt::LAST) {
        ReturnMode::Last
    } else {
        ReturnMode::Strongest
    };
    let cols: Vec<(usize, usize)> =
        frames.iter().enumerate().flat_map(|(i, f)| (0..f.columns).map(move |c| (i, c))).collect();
    let total = cols.len();
    let per_packet = if dual { 12 } else { 24 };
    let packets = total.div_ceil(per_packet);
    let alphas = column_alphas(frames, &cols, packets * per_packet, wrap);
    let laser_ring = cal.rings();
    let laser0_ring = laser_ring[0];
    let unit = match sensor {
        Sensor::Vlp16 => velodyne::DISTANCE_UNIT_M,
        Sensor::Rs16 => robosense::DISTANCE_UNIT_M,
    };
    let cell = |layer: usize, laser: usize, gcol: usize| -> Cell {
        let Some(&(fi, col)) = cols.get(gcol) else {
            return Cell { d: 0, i: 0 };
        };
        let frame = frames[fi];
        if layer >= frame.returns {
            return Cell { d: 0, i: 0 };
        }
        let i = frame.index(layer, laser_ring[laser], col);
        let d = quantise(frame.range[i], unit);
        Cell { d, i: if d == 0 { 0 } else { intensity_u8(frame.intensity[i]) } }
    };
    let time_of = |gcol: usize| -> f64 {
        let (fi, c) = cols[gcol.min(total - 1)];
        let frame = frames[fi];
        let t = frame.time_offset[frame.index(0, laser0_ring, c)] as f64;
        frame.timestamp + if t.is_finite() { t } else { 0.0 }
    };
    let mut out = Vec::with_capacity(packets);
    for pk in 0..packets {
        let c0 = pk * per_packet;
        let time = time_of(c0);
        let payload = match sensor {
            Sensor::Vlp16 => {
                let mut p = vec![0u8; velodyne::PACKET_LEN];
                for b in 0..velodyne::BLOCKS {
                    // single: block b = columns c0+2b, c0+2b+1; dual: pair b/2 = columns c0+2(b/2)+{0,1}
                    let cb = if dual { c0 + 2 * (b / 2) } else { c0 + 2 * b };
                    let o = b * velodyne::BLOCK_LEN;
                    p[o] = 0xFF;
                    p[o + 1] = 0xEE;
                    let az = (alphas[cb].round() as u32 % 36000) as u16;
                    p[o + 2..o + 4].copy_from_slice(&az.to_le_bytes());
                    for f in 0..2 {
                        for k in 0..16 {
                            let c = cb + f;
                            let v = if !dual {
                                cell(0, k, c)
                            } else {
                                let (s0, s1) = (cell(0, k, c), cell(1, k, c));
                                let strongest_is_last = cols.get(c).is_some_and(|&(fi, cc)| {
                                    let fr = frames[fi];
                                    fr.return_type[fr.index(0, laser_ring[k], cc)] == rt::STRONGEST_AND_LAST
                                });
                                let (last, strong) = if s1.d == 0 {
                                    (Cell { d: s0.d, i: s0.i }, s0)
                                } else if strongest_is_last {
                                    (s0, s1)
                                } else {
                                    (s1, s0)
                                };
                                if b % 2 == 0 {
                                    last
                                } else {
                                    strong
                                }
                            };
                            let q = o + 4 + (f * 16 + k) * 3;
                            p[q..q + 2].copy_from_slice(&v.d.to_le_bytes());
                            p[q + 2] = v.i;
                        }
                    }
                }
                let toh = (time.rem_euclid(3600.0) * 1e6).floor().min(3_599_999_999.0) as u32;
                p[1200..1204].copy_from_slice(&toh.to_le_bytes());
                p[1204] = match mode {
                    ReturnMode::Strongest => velodyne::MODE_STRONGEST,
                    ReturnMode::Last => velodyne::MODE_LAST,
                    ReturnMode::Dual => velodyne::MODE_DUAL,
                };
                p[1205] = velodyne::PRODUCT_VLP16;
                p
            }
            Sensor::Rs16 => {
                let mut p = vec![0u8; robosense::PACKET_LEN];
                p[..8].copy_from_slice(&robosense::MSOP_ID);
                if time >= 946_684_800.0 {
                    robosense::encode_header_time(time, &mut p[20..30]);
                }
                for b in 0..robosense::BLOCKS {
                    let o = robosense::HEADER_LEN + b * robosense::BLOCK_LEN;
                    p[o] = 0xFF;
                    p[o + 1] = 0xEE;
                    let cb = if dual { c0 + b } else { c0 + 2 * b };
                    let az = (alphas[cb].round() as u32 % 36000) as u16;
                    p[o + 2..o + 4].copy_from_slice(&az.to_be_bytes());
                    for ch in 0..32 {
                        let v = if dual {
                            let (s0, s1) = (cell(0, ch % 16, cb), cell(1, ch % 16, cb));
                            if ch < 16 || s1.d == 0 {
                                s0
                            } else {
                                s1
                            }
                        } else {
                            cell(0, ch % 16, cb + ch / 16)
                        };
                        let q = o + 4 + ch * 3;
                        p[q..q + 2].copy_from_slice(&v.d.to_be_bytes());
                        p[q + 2] = v.i;
                    }
                }
                let tail = robosense::PACKET_LEN - 6;
                p[tail..tail + 4].copy_from_slice(&((counter + pk) as u32).to_be_bytes());
                p[tail + 5] = 0xFF;
                p
            }
        };
        out.push(Packet { time, payload });
    }
    Ok(out)
}

/// An RS-16 DIFOP packet announcing `mode` (every other field zero).
pub fn rs16_difop(mode: ReturnMode) -> Vec<u8> {
    let mut p = vec![0u8; robosense::PACKET_LEN];
    p[..8].copy_from_slice(&robosense::DIFOP_ID);
    p[robosense::DIFOP_RETURN_MODE] = match mode {
        ReturnMode::Dual => 0,
        ReturnMode::Strongest => 1,
        ReturnMode::Last => 2,
    };
    p[robosense::PACKET_LEN - 2] = 0x0F;
    p[robosense::PACKET_LEN - 1] = 0xF0;
    p
}

/// Write `frames` as a pcap of `sensor` packets (Ethernet/IPv4/UDP, ports 2368 or 6699, an RS-16
/// DIFOP packet on 7788 before the first frame). Record times are the packets' end times
/// (first firing + packet duration), never before 0.
///
/// The frames are one continuous stream of firings (as a sensor sends them): packets straddle
/// frame boundaries and the decoder cuts the frames again at the azimuth wrap. Only the last
/// packet of the capture (or of a run of frames in one return mode) is padded, with no-return
/// firings whose azimuth continues the last step but never wraps: they become trailing no-return
/// columns of the last decoded frame (at most 23, single return, or 11, dual), not a new frame.
pub fn write_pcap<'a>(
    path: impl AsRef<Path>,
    frames: impl IntoIterator<Item = &'a Frame>,
    sensor: Sensor,
    calibration: Option<&Calibration>,
) -> Result<u64> {
    let frames: Vec<&Frame> = frames.into_iter().collect();
    let mode_of = |f: &Frame| (f.returns, f.returns == 1 && f.return_type.contains(&rt::LAST));
    let mut w = PcapWriter::create(path)?;
    let mut n = 0u64;
    let mut first = true;
    let mut start = 0;
    while start < frames.len() {
        // one continuous stream per run of frames in the same return mode
        let m = mode_of(frames[start]);
        let end = (start..frames.len()).find(|&i| mode_of(frames[i]) != m).unwrap_or(frames.len());
        let packets = encode_stream(&frames[start..end], sensor, calibration, false, n as usize)?;
        let dual = frames[start].returns == 2;
        start = end;
        for p in packets {
            match sensor {
                Sensor::Vlp16 => {
                    let t = (p.time + velodyne::BLOCKS as f64 * velodyne::BLOCK_US * 1e-6).max(0.0);
                    w.write_udp(
                        t,
                        [192, 168, 1, 201],
                        [255, 255, 255, 255],
                        2368,
                        velodyne::DATA_PORT,
                        &p.payload,
                    )?;
                }
                Sensor::Rs16 => {
                    let dur =
                        robosense::BLOCKS as f64 * robosense::FIRING_US * 1e-6 * if dual { 1.0 } else { 2.0 };
                    let t = (p.time + dur).max(0.0);
                    if first {
                        let mode = if dual { ReturnMode::Dual } else { ReturnMode::Strongest };
                        w.write_udp(
                            p.time.max(0.0),
                            [192, 168, 1, 200],
                            [192, 168, 1, 102],
                            robosense::DIFOP_PORT,
                            robosense::DIFOP_PORT,
                            &rs16_difop(mode),
                        )?;
                    }
                    w.write_udp(
                        t,
                        [192, 168, 1, 200],
                        [192, 168, 1, 102],
                        6699,
                        robosense::MSOP_PORT,
                        &p.payload,
                    )?;
                }
            }
            first = false;
            n += 1;
        }
    }
    w.finish()?;
    Ok(n)
}
