//! Decoder tests against published values (VeloView, gadomski/velodyne) and analytic cases.

use std::path::PathBuf;

use super::*;
use crate::frame::return_type as rt;
use crate::frame::Frame;
use crate::io::pcap::CaptureFrames;

/// The shared data set, or None (test skipped with a printed reason).
fn data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: shared data {} is absent", p.display());
        None
    }
}

#[test]
fn veloview_frames_and_points() {
    let Some(p) = data("veloview_vlp16/vlp-16-test-90deg-1-50-frames.pcap") else { return };
    let frames: Vec<Frame> = CaptureFrames::open(&p, None, None, None).unwrap().map(|f| f.unwrap()).collect();
    let counts: Vec<usize> = frames.iter().map(|f| f.valid_points()).collect();
    eprintln!("{} frames, counts {:?}", frames.len(), &counts);
    assert_eq!(frames.len(), 52);
    assert_eq!(counts[0], 5736);
    assert_eq!(counts[2], 13898);
    assert_eq!(counts[16], 13860);
    assert_eq!(counts[51], 274);
    assert!(frames[0].partial && frames[51].partial && !frames[16].partial);
    // VeloView prints the manual frame: x_vv = -y_ros, y_vv = x_ros
    let f = &frames[16];
    let ring = Sensor::Vlp16.default_calibration().rings();
    let pts: Vec<(usize, usize)> = (0..f.columns)
        .flat_map(|c| (0..16).map(move |k| (c, k)))
        .filter(|&(c, k)| f.range[f.index(0, ring[k], c)].is_finite())
        .collect();
    assert_eq!(pts.len(), 13860);
    let check = |(c, k): (usize, usize), xv: f32, yv: f32, zv: f32, inten: f32| {
        let i = f.index(0, ring[k], c);
        assert!((-f.y[i] - xv).abs() < 5e-6 * xv.abs().max(1.0), "x {} vs {xv}", -f.y[i]);
        assert!((f.x[i] - yv).abs() < 1e-5 * yv.abs().max(1.0), "y {} vs {yv}", f.x[i]);
        assert!((f.z[i] - zv).abs() < 1e-5 * zv.abs().max(1.0), "z {} vs {zv}", f.z[i]);
        assert_eq!(f.intensity[i], inten);
        assert_eq!(f.return_type[i], rt::STRONGEST);
    };
    assert_eq!(pts[0].1, 0);
    check(pts[0], 0.0801272, 6.04037, -1.61865, 4.0);
    // Point 13,859 (laser 15, last firing of the frame): VeloView prints it on the firing's base
    // azimuth, glassrs interpolates laser 15 (0.3125 of the block step later): range, z and
    // intensity agree to the printed precision, the azimuth to within one block step.
    let (c, k) = pts[13859];
    let i = f.index(0, ring[k], c);
    assert_eq!((k, c, f.intensity[i]), (15, f.columns - 1, 29.0));
    assert!((f.z[i] - 1.31687).abs() < 1e-5);
    let r_vv = (0.0308793f32.powi(2) + 4.91453f32.powi(2) + 1.31687f32.powi(2)).sqrt();
    assert!((f.range[i] - r_vv).abs() < 1e-5);
    let az_vv = (-(-0.0308793f32).atan2(4.91453)).to_degrees(); // ROS azimuth of VeloView's point
    assert!((az_vv - f.azimuth_deg[c]).abs() < 1e-3, "VeloView's point sits on the firing azimuth");
}

fn le32(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// UDP payloads (with capture times) of a capture's datagrams to `port`.
fn payloads(path: &std::path::Path, port: u16) -> Vec<(f64, Vec<u8>)> {
    let mut r = crate::io::pcap::CaptureReader::open(path).unwrap();
    let mut out = Vec::new();
    while let Some(d) = r.next_datagram().unwrap() {
        if d.dst_port == port {
            out.push((d.time, d.payload.to_vec()));
        }
    }
    out
}

#[test]
fn encoder_reproduces_real_packets() {
    // decode whole packets into one frame, encode it again: the packets come back byte for byte
    // (product byte aside; reflectivity of no-return slots is not kept; time within 1 µs)
    let Some(p) = data("veloview_vlp16/vlp-16-test-90deg-1-50-frames.pcap") else { return };
    let pk = payloads(&p, 2368);
    let slices: Vec<&[u8]> = pk.iter().map(|(_, b)| b.as_slice()).collect();
    let stamps: Vec<f64> = pk.iter().map(|(t, _)| *t).collect();
    let frame = decode_scan(Sensor::Vlp16, None, &slices[..300], &stamps[..300]).unwrap();
    assert_eq!(frame.columns, 300 * 24);
    let enc = encode::encode_packets(&frame, Sensor::Vlp16, None).unwrap();
    assert_eq!(enc.len(), 300);
    for (n, (e, (_, o))) in enc.iter().zip(&pk).enumerate() {
        let (e, o) = (&e.payload, o);
        for b in 0..12 {
            let q = b * 100;
            let az_o = le16(o, q + 2) % 36000;
            assert_eq!(&e[q..q + 2], &o[q..q + 2]);
            assert_eq!(le16(e, q + 2), az_o, "packet {n} block {b}");
            for s in 0..32 {
                let i = q + 4 + 3 * s;
                assert_eq!(&e[i..i + 2], &o[i..i + 2], "packet {n} block {b} slot {s}");
                if le16(o, i) != 0 {
                    assert_eq!(e[i + 2], o[i + 2]);
                }
            }
        }
        let (te, to) = (
            u32::from_le_bytes(e[1200..1204].try_into().unwrap()),
            u32::from_le_bytes(o[1200..1204].try_into().unwrap()),
        );
        // the capture's sensor clock is not synced (frames are on the capture clock), so compare
        // the packet spacing
        let (e0, o0) = (le32(&enc[0].payload, 1200), le32(&pk[0].1, 1200));
        assert!((te as i64 - e0 as i64 - (to as i64 - o0 as i64)).abs() <= 1, "packet {n}: toh {te} vs {to}");
        assert_eq!(e[1204], o[1204]);
    }
}

#[allow(clippy::needless_range_loop)]
/// A frame whose columns follow the VLP-16 firing timing at 10 Hz, with analytic ranges.
fn synthetic_vlp16(columns: usize, dual: bool, seed: u64) -> Frame {
    let cal = Sensor::Vlp16.default_calibration();
    let mut f = Frame::new(16, columns, if dual { 2 } else { 1 }).unwrap();
    f.elevation_deg = cal.ring_elevations();
    f.timestamp = 1_700_000_000.25;
    let mut s = seed;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let block_step = 0.2 * 2.0; // degrees per block (two firings of 0.2°)
    let mut laser_of_ring = [0usize; 16];
    for (k, &r) in cal.rings().iter().enumerate() {
        laser_of_ring[r] = k;
    }
    for c in 0..columns {
        let (pair, firing) = (c / 2, c % 2);
        let alpha = (123.45 + pair as f64 * block_step + firing as f64 * block_step / 2.0).rem_euclid(360.0);
        f.azimuth_deg[c] = ((360.0 - alpha).rem_euclid(360.0)) as f32;
        for r in 0..16 {
            let t = (pair as f64 * velodyne::BLOCK_US
                + firing as f64 * velodyne::FIRING_US
                + laser_of_ring[r] as f64 * velodyne::LASER_US)
                * 1e-6;
            for layer in 0..f.returns {
                let i = f.index(layer, r, c);
                f.time_offset[i] = t as f32;
                let v = rnd();
                if v < 0.1 && layer == 0 {
                    continue; // no return
                }
                let range = 0.5 + 100.0 * rnd();
                f.range[i] = range as f32;
                f.intensity[i] = (rnd() * 255.0).floor() as f32;
                f.return_type[i] = if dual {
                    if layer == 0 {
                        rt::STRONGEST
                    } else {
                        rt::LAST
                    }
                } else {
                    rt::STRONGEST
                };
            }
            if dual {
                let (i0, i1) = (f.index(0, r, c), f.index(1, r, c));
                if f.range[i0].is_nan() {
                    f.range[i1] = f32::NAN;
                    f.intensity[i1] = 0.0;
                    f.return_type[i1] = 0;
                } else if f.intensity[i1] >= f.intensity[i0] {
                    f.intensity[i1] = (f.intensity[i0] - 1.0).max(0.0); // layer 0 is the strongest
                    if f.intensity[i0] == 0.0 {
                        f.intensity[i0] = 1.0;
                    }
                }
            }
        }
    }
    f
}

/// Every array of two frames, bit for bit (NaN included).
fn assert_same_bits(a: &Frame, b: &Frame) {
    assert_eq!((a.rings, a.columns, a.returns), (b.rings, b.columns, b.returns));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (name, x, y) in [
        ("range", &a.range, &b.range),
        ("intensity", &a.intensity, &b.intensity),
        ("x", &a.x, &b.x),
        ("y", &a.y, &b.y),
        ("z", &a.z, &b.z),
        ("time_offset", &a.time_offset, &b.time_offset),
        ("azimuth_deg", &a.azimuth_deg, &b.azimuth_deg),
    ] {
        assert!(bits(x) == bits(y), "{name} differs");
    }
    assert_eq!(a.return_type, b.return_type);
    assert_eq!(a.timestamp.to_bits(), b.timestamp.to_bits());
}

/// VLP-16 packets decoded as one scan and streamed (the packets that fail are skipped), through
/// the reference path (blocks planned one by one, the portable kernel) or the fast one.
fn decode_both_ways(
    packets: &[&[u8]],
    stamps: &[f64],
    cal: Option<Calibration>,
    reference: bool,
) -> (Result<Frame>, Vec<Frame>) {
    velodyne::REFERENCE_PATH.with(|c| c.set(reference));
    let scan = decode_scan(Sensor::Vlp16, cal.clone(), packets, stamps);
    let mut dec = PacketDecoder::new(Sensor::Vlp16, cal).unwrap();
    let mut frames = Vec::new();
    for (p, t) in packets.iter().zip(stamps) {
        frames.extend(dec.push(p, *t).unwrap_or_default());
    }
    frames.extend(dec.finish());
    velodyne::REFERENCE_PATH.with(|c| c.set(false));
    (scan, frames)
}

/// The fast single-return path (whole packets planned at once, the AVX2 kernel) computes what the
/// reference path (blocks planned one by one, the portable kernel) does, bit for bit, with and
/// without azimuth offsets, for a whole scan and for the streaming decoder.
#[test]
fn vlp16_fast_and_reference_paths_agree() {
    let f = synthetic_vlp16(1800 * 2 + 96, false, 21);
    let packets = encode::encode_packets(&f, Sensor::Vlp16, None).unwrap();
    let slices: Vec<&[u8]> = packets.iter().map(|p| p.payload.as_slice()).collect();
    let stamps: Vec<f64> = packets.iter().map(|p| p.time).collect();
    let mut off = Sensor::Vlp16.default_calibration();
    off.azimuth_offset_deg = (0..16).map(|k| (k as f32 - 7.5) * 0.37).collect();
    for cal in [None, Some(off)] {
        let run = |reference: bool| decode_both_ways(&slices, &stamps, cal.clone(), reference);
        let ((scan_a, frames_a), (scan_b, frames_b)) = (run(false), run(true));
        assert_same_bits(&scan_a.unwrap(), &scan_b.unwrap());
        assert!(frames_a.len() >= 3, "the stream crosses the wrap twice");
        assert_eq!(frames_a.len(), frames_b.len());
        for (a, b) in frames_a.iter().zip(&frames_b) {
            assert_same_bits(a, b);
        }
    }
}

#[test]
fn vlp16_round_trip_within_quantisation() {
    for dual in [false, true] {
        let f = synthetic_vlp16(if dual { 120 } else { 240 }, dual, 7);
        let enc = encode::encode_packets(&f, Sensor::Vlp16, None).unwrap();
        let slices: Vec<&[u8]> = enc.iter().map(|p| p.payload.as_slice()).collect();
        let stamps: Vec<f64> = enc.iter().map(|p| p.time + 1.3e-3).collect();
        let g = decode_scan(Sensor::Vlp16, None, &slices, &stamps).unwrap();
        assert_eq!((g.columns, g.returns), (f.columns, f.returns));
        assert!((g.timestamp - f.timestamp).abs() < 2e-6);
        for c in 0..f.columns {
            assert!((g.azimuth_deg[c] - f.azimuth_deg[c]).abs() < 0.006, "col {c}");
        }
        for i in 0..f.range.len() {
            let (a, b) = (f.range[i], g.range[i]);
            assert_eq!(a.is_nan(), b.is_nan(), "point {i}");
            if a.is_finite() {
                assert!((a - b).abs() <= 0.001 + 1e-5, "{a} vs {b}");
                assert_eq!(f.intensity[i], g.intensity[i]);
                // x/y/z: analytic position of laser k at its interpolated azimuth
                let r = (i % (16 * f.columns)) / f.columns;
                let c = i % f.columns;
                let el = (g.elevation_deg[r] as f64).to_radians();
                assert!((g.z[i] as f64 - b as f64 * el.sin()).abs() < 1e-4);
                let xy = (g.x[i] as f64).hypot(g.y[i] as f64);
                assert!((xy - b as f64 * el.cos()).abs() < 1e-4);
                let az = (g.y[i] as f64).atan2(g.x[i] as f64).to_degrees().rem_euclid(360.0);
                let lag = ((g.azimuth_deg[c] as f64 - az + 540.0).rem_euclid(360.0)) - 180.0;
                assert!((-1e-3..=0.2 * 15.0 * 2.304 / 55.296 + 1e-3).contains(&lag), "lag {lag}");
            }
            assert!((f.time_offset[i] - g.time_offset[i]).abs() < 2e-6);
        }
        if dual {
            assert!(g.return_type.iter().all(|&t| [0, rt::STRONGEST, rt::LAST].contains(&t)));
        }
    }
}

#[test]
fn rs16_analytic_packet_and_round_trip() {
    // hand-built MSOP packet: block b at azimuth 100.00° + 0.2°·b, channel k at 2 m + 0.25 m·k
    let mut p = vec![0u8; robosense::PACKET_LEN];
    p[..8].copy_from_slice(&robosense::MSOP_ID);
    p[20..30].copy_from_slice(&[24, 5, 17, 10, 30, 15, 0x01, 0xF4, 0x00, 0x0A]); // 2024-05-17 10:30:15.500010
    for b in 0..12 {
        let o = 42 + b * 100;
        p[o] = 0xFF;
        p[o + 1] = 0xEE;
        p[o + 2..o + 4].copy_from_slice(&(10000u16 + 20 * b as u16).to_be_bytes());
        for ch in 0..32 {
            let d = ((2.0 + 0.25 * (ch % 16) as f64) / 0.005) as u16;
            p[o + 4 + 3 * ch..o + 6 + 3 * ch].copy_from_slice(&d.to_be_bytes());
            p[o + 6 + 3 * ch] = ch as u8;
        }
    }
    let f = decode_scan(Sensor::Rs16, None, &[&p], &[]).unwrap();
    assert_eq!((f.columns, f.returns), (24, 1));
    let t = 1_715_941_815.0 + 0.500_010; // seconds since 1970 of the header time
    assert!((f.timestamp - t).abs() < 1e-6, "{}", f.timestamp);
    assert_eq!(f.elevation_deg, (0..16).map(|r| -15.0 + 2.0 * r as f32).collect::<Vec<_>>());
    for k in 0..16 {
        let ring = if k < 8 { k } else { 23 - k };
        let i = f.index(0, ring, 0);
        let r = 2.0 + 0.25 * k as f32;
        assert!((f.range[i] - r).abs() < 1e-5);
        let el = robosense::DEFAULT_ELEVATION_DEG[k].to_radians();
        let alpha = (100.0 + 0.2 * robosense::CHANNEL_US[k] as f32 / 111.0).to_radians();
        assert!((f.x[i] - r * el.cos() * alpha.cos()).abs() < 1e-4);
        assert!((f.y[i] + r * el.cos() * alpha.sin()).abs() < 1e-4);
        assert!((f.z[i] - r * el.sin()).abs() < 1e-5);
        assert_eq!(f.intensity[i], k as f32);
    }
    assert!((f.azimuth_deg[0] - 260.0).abs() < 1e-4 && (f.azimuth_deg[1] - 259.9).abs() < 1e-4);
    // and back
    let enc = encode::encode_packets(&f, Sensor::Rs16, None).unwrap();
    assert_eq!(enc.len(), 1);
    assert_eq!(&enc[0].payload[42..42 + 1200], &p[42..42 + 1200]);
    assert_eq!(&enc[0].payload[20..30], &p[20..30]);
}

#[test]
fn rs16_dual_through_pcap_with_difop() {
    let cal = Sensor::Rs16.default_calibration();
    let mut f = Frame::new(16, 36, 2).unwrap();
    f.elevation_deg = cal.ring_elevations();
    f.timestamp = 1_700_000_000.0;
    for c in 0..36 {
        f.azimuth_deg[c] = (300.0 - 0.1 * c as f32).rem_euclid(360.0);
        for r in 0..16 {
            let (i0, i1) = (f.index(0, r, c), f.index(1, r, c));
            f.range[i0] = 3.0 + 0.01 * (r * 36 + c) as f32;
            f.intensity[i0] = 50.0;
            if (r + c) % 3 != 0 {
                f.range[i1] = f.range[i0] + 1.5;
                f.intensity[i1] = 20.0;
            }
            f.time_offset[i0] = c as f32 * 55.5e-6;
            f.time_offset[i1] = f.time_offset[i0];
        }
    }
    let dir = std::env::temp_dir().join(format!("glassrs-rs16-{}.pcap", std::process::id()));
    let n = encode::write_pcap(&dir, [&f], Sensor::Rs16, None).unwrap();
    assert_eq!(n, 3);
    let frames: Vec<Frame> =
        CaptureFrames::open(&dir, None, None, None).unwrap().map(|x| x.unwrap()).collect();
    let _ = std::fs::remove_file(&dir);
    assert_eq!(frames.len(), 1);
    let g = &frames[0];
    assert_eq!((g.columns, g.returns), (36, 2));
    for i in 0..f.range.len() {
        let (a, b) = (f.range[i], g.range[i]);
        assert_eq!(a.is_nan(), b.is_nan(), "{i}");
        if a.is_finite() {
            assert!((a - b).abs() <= 0.0025 + 1e-5);
        }
    }
    let l0 = &g.return_type[..g.layer_len()];
    assert!(l0.contains(&rt::STRONGEST) && l0.contains(&rt::STRONGEST_AND_LAST));
}

/// A classic pcap with one record per payload and the given link type / header bytes.
fn pcap_of(linktype: u32, records: &[Vec<u8>]) -> Vec<u8> {
    let mut v = Vec::new();
    v.extend_from_slice(&0xA1B2C3D4u32.to_le_bytes());
    v.extend_from_slice(&2u16.to_le_bytes());
    v.extend_from_slice(&4u16.to_le_bytes());
    v.extend_from_slice(&[0; 8]);
    v.extend_from_slice(&65535u32.to_le_bytes());
    v.extend_from_slice(&linktype.to_le_bytes());
    for (n, r) in records.iter().enumerate() {
        v.extend_from_slice(&(100 + n as u32).to_le_bytes());
        v.extend_from_slice(&0u32.to_le_bytes());
        v.extend_from_slice(&(r.len() as u32).to_le_bytes());
        v.extend_from_slice(&(r.len() as u32).to_le_bytes());
        v.extend_from_slice(r);
    }
    v
}

fn ipv4_udp(dst_port: u16, payload: &[u8]) -> Vec<u8> {
    let mut ip = vec![0x45, 0, 0, 0, 0, 0, 0x40, 0, 64, 17, 0, 0, 10, 0, 0, 1, 10, 0, 0, 2];
    let total = (28 + payload.len()) as u16;
    ip[2..4].copy_from_slice(&total.to_be_bytes());
    ip.extend_from_slice(&2368u16.to_be_bytes());
    ip.extend_from_slice(&dst_port.to_be_bytes());
    ip.extend_from_slice(&((8 + payload.len()) as u16).to_be_bytes());
    ip.extend_from_slice(&[0, 0]);
    ip.extend_from_slice(payload);
    ip
}

#[test]
fn link_types_and_counted_skips() {
    let pkt = encode::encode_packets(&synthetic_vlp16(24, false, 3), Sensor::Vlp16, None)
        .unwrap()
        .remove(0)
        .payload;
    let ip = ipv4_udp(2368, &pkt);
    let eth = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ip.clone()].concat();
    let vlan = [vec![0xFF; 6], vec![2; 6], vec![0x81, 0x00, 0, 5, 0x08, 0x00], ip.clone()].concat();
    let sll = [vec![0; 14], vec![0x08, 0x00], ip.clone()].concat();
    let sll2 = [vec![0x08, 0x00], vec![0; 18], ip.clone()].concat();
    let null = [2u32.to_le_bytes().to_vec(), ip.clone()].concat();
    let mut ip6 = vec![0x60, 0, 0, 0];
    ip6.extend_from_slice(&((8 + pkt.len()) as u16).to_be_bytes());
    ip6.extend_from_slice(&[17, 64]);
    ip6.extend_from_slice(&[0; 32]);
    ip6.extend_from_slice(&ipv4_udp(2368, &pkt)[20..]);
    for (lt, rec) in [
        (1, eth.clone()),
        (1, vlan),
        (113, sll),
        (276, sll2),
        (0, null),
        (101, ip.clone()),
        (228, ip.clone()),
        (229, ip6),
    ] {
        let bytes = pcap_of(lt, &[rec.clone(), rec]);
        let r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bytes)).unwrap();
        let mut it = CaptureFrames::new(r, None, None, None).unwrap();
        let frames: Vec<Frame> = it.by_ref().map(|f| f.unwrap()).collect();
        assert_eq!(it.stats().packets, 2, "link type {lt}");
        assert_eq!(frames.iter().map(|f| f.columns).sum::<usize>(), 48);
    }
    // skips: ARP, other port, wrong size, truncated record, garbage payload, cut file tail
    let arp = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x06], vec![0; 28]].concat();
    let other = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(8308, &[0; 512])].concat();
    let small = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(2368, &pkt[..1000])].concat();
    let garbage = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(2368, &[0xAB; 1206])].concat();
    let cut = eth[..60].to_vec();
    let mut bytes = pcap_of(1, &[eth.clone(), arp, other, small, garbage, cut, eth.clone()]);
    bytes.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7]); // a record header cut short
    let r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bytes)).unwrap();
    let mut it = CaptureFrames::new(r, Some(Sensor::Vlp16), None, None).unwrap();
    let n: usize = it.by_ref().map(|f| f.unwrap().columns).sum();
    let s = it.stats();
    assert_eq!(n, 48);
    assert_eq!(
        (s.packets, s.non_udp, s.other_port, s.wrong_size, s.bad_packets, s.truncated),
        (2, 1, 1, 1, 1, 2)
    );
}

#[test]
fn pcapng_sections_and_resolutions() {
    let pkt = encode::encode_packets(&synthetic_vlp16(24, false, 5), Sensor::Vlp16, None)
        .unwrap()
        .remove(0)
        .payload;
    let eth = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(2368, &pkt)].concat();
    let block = |t: u32, body: &[u8]| -> Vec<u8> {
        let len = (12 + body.len()) as u32;
        [t.to_le_bytes().to_vec(), len.to_le_bytes().to_vec(), body.to_vec(), len.to_le_bytes().to_vec()]
            .concat()
    };
    let shb = block(
        0x0A0D0D0A,
        &[0x4D, 0x3C, 0x2B, 0x1A, 1, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF],
    );
    // interface with nanosecond resolution (if_tsresol = 9)
    let idb = block(1, &[1, 0, 0, 0, 0, 0, 0, 0, 9, 0, 1, 0, 9, 0, 0, 0, 0, 0, 0, 0]);
    let ts: u64 = 1_600_000_000_123_456_789;
    let mut epb_body = Vec::new();
    epb_body.extend_from_slice(&0u32.to_le_bytes());
    epb_body.extend_from_slice(&((ts >> 32) as u32).to_le_bytes());
    epb_body.extend_from_slice(&(ts as u32).to_le_bytes());
    epb_body.extend_from_slice(&(eth.len() as u32).to_le_bytes());
    epb_body.extend_from_slice(&(eth.len() as u32).to_le_bytes());
    epb_body.extend_from_slice(&eth);
    while epb_body.len() % 4 != 0 {
        epb_body.push(0);
    }
    let epb = block(6, &epb_body);
    let stats = block(5, &[0; 20]);
    let bytes = [shb.clone(), idb, stats, epb.clone(), epb].concat();
    let mut r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bytes)).unwrap();
    let d = r.next_datagram().unwrap().unwrap();
    assert_eq!(d.payload, &pkt[..]);
    assert!((d.time - 1_600_000_000.0 - 0.123_456_789).abs() < 1e-6);
    assert!(r.next_datagram().unwrap().is_some());
    assert!(r.next_datagram().unwrap().is_none());
    // a packet block naming an interface that was never described is a counted skip
    let bad = [shb.clone(), block(6, &epb_body)].concat();
    let mut r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bad)).unwrap();
    assert!(r.next_datagram().unwrap().is_none());
    assert_eq!(r.stats.non_udp, 1);
    // a block whose trailing length disagrees with its leading one: the file is corrupt
    let mut torn = block(6, &epb_body);
    let n = torn.len();
    torn[n - 4..].copy_from_slice(&((n + 4) as u32).to_le_bytes());
    let bytes = [shb, block(1, &[1, 0, 0, 0, 0, 0, 0, 0]), torn].concat();
    let mut r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bytes)).unwrap();
    let e = r.next_datagram().unwrap_err().to_string();
    assert!(e.contains("trailing length") && e.contains("disagree"), "{e}");
}

#[test]
fn auto_detection_counts_unknown_sizes_on_a_data_port_as_wrong_size() {
    // another protocol on the VLP-16 port: not a position packet of another port
    let junk = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(2368, &[7; 500])].concat();
    let pos = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], ipv4_udp(8308, &[0; 512])].concat();
    let bytes = pcap_of(1, &[junk.clone(), junk, pos]);
    let r = crate::io::pcap::CaptureReader::new(std::io::Cursor::new(bytes)).unwrap();
    let mut it = CaptureFrames::new(r, None, None, None).unwrap();
    assert!(it.by_ref().next().is_none());
    let s = it.stats();
    assert_eq!((s.wrong_size, s.other_port, s.packets), (2, 1, 0));
}

#[test]
fn broken_headers_are_format_errors() {
    use crate::io::pcap::CaptureReader;
    let e = |b: &[u8]| CaptureReader::new(std::io::Cursor::new(b.to_vec())).err().map(|e| e.to_string());
    assert!(e(b"").unwrap().contains("empty"));
    assert!(e(b"\xd4\xc3").unwrap().contains("cut"));
    assert!(e(b"GIF89a........................").unwrap().contains("magic"));
    assert!(e(b"\xd4\xc3\xb2\xa1\x02\x00").unwrap().contains("cut"));
    assert!(e(b"\xd4\xc3\xb2\xa1\x07\x00\x04\x00\0\0\0\0\0\0\0\0\xff\xff\0\0\x01\0\0\0")
        .unwrap()
        .contains("version"));
    // a record claiming 1 GiB is refused, not allocated
    let mut v = pcap_of(1, &[]);
    v.extend_from_slice(&[0; 8]);
    v.extend_from_slice(&(1u32 << 30).to_le_bytes());
    v.extend_from_slice(&(1u32 << 30).to_le_bytes());
    let mut r = CaptureReader::new(std::io::Cursor::new(v)).unwrap();
    assert!(matches!(r.next_datagram(), Err(Error::Format(_))));
    assert!(matches!(CaptureFrames::open("/nonexistent/x.pcap", None, None, None), Err(Error::Io { .. })));
}

#[test]
fn absurd_capture_times_are_unknown_times() {
    // issue 21 (fuzz target rs16): an RS-16 packet without a valid header date took its capture
    // time as is, and 6e101 s became an infinite float32 time offset in the frame; VLP-16 packets
    // placed 6e101 s lost every digit of the hour (offsets 0 or inf)
    let cal = Sensor::Rs16.default_calibration();
    let mut f = Frame::new(16, 48, 1).unwrap();
    f.elevation_deg = cal.ring_elevations();
    for c in 0..48 {
        f.azimuth_deg[c] = (360.0 - 7.5 * c as f32).rem_euclid(360.0);
    }
    f.range.iter_mut().for_each(|r| *r = 3.0);
    f.return_type.iter_mut().for_each(|t| *t = crate::frame::return_type::STRONGEST);
    let mut rs: Vec<Vec<u8>> =
        encode::encode_packets(&f, Sensor::Rs16, None).unwrap().into_iter().map(|p| p.payload).collect();
    for p in &mut rs {
        p[21] = 13; // month 13: no header date
    }
    let vlp: Vec<Vec<u8>> = encode::encode_packets(&synthetic_vlp16(48, false, 3), Sensor::Vlp16, None)
        .unwrap()
        .into_iter()
        .map(|p| p.payload)
        .collect();
    for (sensor, packets) in [(Sensor::Rs16, &rs), (Sensor::Vlp16, &vlp)] {
        for times in [[0.0, 6e101], [1e300, -1e300], [f64::INFINITY, 1.0], [1.7e9, 1e200]] {
            let mut d = PacketDecoder::new(sensor, None).unwrap();
            let mut frames = Vec::new();
            for (k, p) in packets.iter().cycle().take(2 * packets.len()).enumerate() {
                frames.extend(d.push(p, times[k % 2]).unwrap());
            }
            frames.extend(d.finish());
            assert!(!frames.is_empty());
            for f in &frames {
                assert!(f.timestamp.is_finite(), "{sensor:?} {times:?}: timestamp {}", f.timestamp);
                assert!(f.time_offset.iter().all(|t| t.is_finite()), "{sensor:?} {times:?}: time offsets");
            }
        }
    }
}

mod fuzz {
    use super::super::*;
    use crate::io::pcap::{CaptureFrames, CaptureReader};
    use proptest::prelude::*;

    fn valid_packet() -> Vec<u8> {
        let f = super::synthetic_vlp16(24, false, 11);
        encode::encode_packets(&f, Sensor::Vlp16, None).unwrap().remove(0).payload
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(1024)
        ))]

        #[test]
        fn decoder_never_panics_on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..1400), rs in any::<bool>()) {
            let mut d = PacketDecoder::new(if rs { Sensor::Rs16 } else { Sensor::Vlp16 }, None).unwrap();
            let _ = d.push(&bytes, 0.0);
            let _ = d.finish();
        }

        /// Scans whose block azimuths jump (frame cuts, steps out of range, the wrap) and whose
        /// packets switch return modes: the fast path decodes them as the reference path does,
        /// bit for bit, in a whole scan and streamed.
        #[test]
        fn fast_path_matches_reference_on_irregular_scans(
            n in 2usize..12,
            azimuths in proptest::collection::vec((0usize..12, 0usize..12, 0u16..=36000), 0..6),
            modes in proptest::collection::vec((0usize..12, prop_oneof![Just(0x37u8), Just(0x38), Just(0x39)]), 0..3),
            words in proptest::collection::vec((0usize..12, 0usize..1200, any::<u8>()), 0..30),
        ) {
            let f = super::synthetic_vlp16(24 * n, false, 5);
            let mut packets: Vec<Vec<u8>> =
                encode::encode_packets(&f, Sensor::Vlp16, None).unwrap().into_iter().map(|p| p.payload).collect();
            let stamps: Vec<f64> = (0..packets.len()).map(|i| 10.0 + i as f64 * 1.3e-3).collect();
            let n = packets.len();
            for (i, b, az) in azimuths {
                packets[i % n][100 * b + 2..100 * b + 4].copy_from_slice(&az.to_le_bytes());
            }
            for (i, m) in modes {
                packets[i % n][1204] = m;
            }
            for (i, o, v) in words {
                // distance and reflectivity bytes only (the block flags and azimuths stay valid)
                let (b, k) = (o / 100, o % 100);
                if k >= 4 { packets[i % n][100 * b + k] = v; }
            }
            let slices: Vec<&[u8]> = packets.iter().map(|p| p.as_slice()).collect();
            let run = |reference: bool| super::decode_both_ways(&slices, &stamps, None, reference);
            let ((scan_a, frames_a), (scan_b, frames_b)) = (run(false), run(true));
            match (&scan_a, &scan_b) {
                (Ok(a), Ok(b)) => { prop_assert!(a.validate().is_ok()); super::assert_same_bits(a, b) }
                (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                _ => prop_assert!(false, "one path failed: {:?} / {:?}", scan_a.is_ok(), scan_b.is_ok()),
            }
            prop_assert_eq!(frames_a.len(), frames_b.len());
            for (a, b) in frames_a.iter().zip(&frames_b) {
                prop_assert!(a.validate().is_ok());
                super::assert_same_bits(a, b);
            }
        }

        #[test]
        fn decoder_never_panics_on_mutated_packets(
            edits in proptest::collection::vec((0usize..1206, any::<u8>()), 1..40),
            t in prop_oneof![Just(f64::NAN), -1e12f64..1e12],
            dual in any::<bool>(),
        ) {
            let mut p = valid_packet();
            if dual { p[1204] = 0x39; }
            for (i, v) in edits { p[i] = v; }
            let mut d = PacketDecoder::new(Sensor::Vlp16, None).unwrap();
            for _ in 0..3 {
                if let Ok(frames) = d.push(&p, t) {
                    for f in frames { prop_assert!(f.validate().is_ok()); }
                }
            }
            if let Some(f) = d.finish() { prop_assert!(f.validate().is_ok()); }
        }

        #[test]
        fn rs16_never_panics_on_mutated_packets(edits in proptest::collection::vec((0usize..1248, any::<u8>()), 0..40), difop in any::<bool>()) {
            let mut p = vec![0u8; robosense::PACKET_LEN];
            p[..8].copy_from_slice(if difop { &robosense::DIFOP_ID } else { &robosense::MSOP_ID });
            for b in 0..12 { p[42 + 100 * b] = 0xFF; p[43 + 100 * b] = 0xEE; }
            for (i, v) in edits { p[i] = v; }
            let mut d = PacketDecoder::new(Sensor::Rs16, None).unwrap();
            let _ = d.push(&p, 1.0);
            if let Some(f) = d.finish() { prop_assert!(f.validate().is_ok()); }
        }

        #[test]
        fn pcap_reader_never_panics(
            head in 0usize..3,
            cut in 0usize..3000,
            edits in proptest::collection::vec((0usize..3000, any::<u8>()), 0..30),
        ) {
            let pkt = valid_packet();
            let rec = [vec![0xFF; 6], vec![2; 6], vec![0x08, 0x00], super::ipv4_udp(2368, &pkt)].concat();
            let lt = [1u32, 113, 101][head];
            let mut bytes = super::pcap_of(lt, &[rec.clone(), rec]);
            for (i, v) in edits { if i < bytes.len() { bytes[i] = v; } }
            bytes.truncate(cut.max(1));
            if let Ok(r) = CaptureReader::new(std::io::Cursor::new(bytes)) {
                if let Ok(it) = CaptureFrames::new(r, None, None, None) {
                    for f in it.take(10).flatten() { prop_assert!(f.validate().is_ok()); }
                }
            }
        }

        #[test]
        fn pcapng_reader_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut v = vec![0x0A, 0x0D, 0x0D, 0x0A, 28, 0, 0, 0, 0x4D, 0x3C, 0x2B, 0x1A, 1, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 28, 0, 0, 0];
            v.extend_from_slice(&bytes);
            if let Ok(mut r) = CaptureReader::new(std::io::Cursor::new(v)) {
                for _ in 0..50 { match r.next_datagram() { Ok(Some(_)) => {}, _ => break } }
            }
        }
    }
}
