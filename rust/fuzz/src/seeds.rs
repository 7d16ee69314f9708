//! Writes small seed corpora for the fuzz targets into `corpus/<target>/` (run from this folder:
//! `cargo run --release --bin seeds`). Every seed is a valid input made by the core's own writers
//! (packet encoder, pcap writer, scene writer, ...) or by hand after the format's specification.

use std::fs;
use std::path::Path;

use glassrs_core::detect::METHODS;
use glassrs_core::frame::{return_type as rt, Frame};
use glassrs_core::io::sensors::encode::{encode_packets, rs16_difop, write_pcap};
use glassrs_core::io::sensors::{ReturnMode, Sensor};
use glassrs_core::maps::map_server::encode_pgm;
use glassrs_core::sim::file::{scene_to_json, scene_to_toml};
use glassrs_core::sim::scenes::{builtin, BUILTIN};
use glassrs_core::sim::trajectory::Trajectory;

/// Two rotations' worth of a frame: `cols` columns sweeping 360° clockwise, ranges and intensities
/// in a fixed pattern, `returns` layers.
fn frame(sensor: Sensor, cols: usize, returns: usize) -> Frame {
    let mut f = Frame::new(16, cols, returns).unwrap();
    f.elevation_deg = sensor.default_calibration().ring_elevations();
    for c in 0..cols {
        f.azimuth_deg[c] = (360.0 - 360.0 * c as f32 / cols as f32).rem_euclid(360.0);
    }
    for k in 0..returns {
        for r in 0..16 {
            for c in 0..cols {
                let i = f.index(k, r, c);
                f.range[i] =
                    if (r + c) % 11 == 0 { f32::NAN } else { 1.5 + ((r * 7 + c * 13 + k) % 90) as f32 * 0.2 };
                f.intensity[i] = ((r * 3 + c) % 256) as f32;
                f.return_type[i] = match (returns, k) {
                    (1, _) => rt::STRONGEST,
                    (_, 0) => rt::LAST,
                    _ => rt::STRONGEST,
                };
            }
        }
    }
    f.compute_xyz();
    f
}

fn write(dir: &Path, name: &str, bytes: &[u8]) {
    fs::create_dir_all(dir).unwrap();
    fs::write(dir.join(name), bytes).unwrap();
}

/// `[flags][8-byte time][payload]...` records of the packet targets.
fn packet_seed(flags: u8, packets: &[(f64, Vec<u8>)]) -> Vec<u8> {
    let mut out = vec![flags];
    for (t, p) in packets {
        out.extend_from_slice(&t.to_le_bytes());
        out.extend_from_slice(p);
    }
    out
}

/// A little-endian pcapng: section header, one Ethernet interface (microseconds), one enhanced
/// packet block per payload (Ethernet / IPv4 / UDP to `port`), a simple packet block last.
fn pcapng(payloads: &[Vec<u8>], port: u16) -> Vec<u8> {
    fn block(out: &mut Vec<u8>, kind: u32, body: &[u8]) {
        let pad = (4 - body.len() % 4) % 4;
        let len = (12 + body.len() + pad) as u32;
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(body);
        out.extend(std::iter::repeat_n(0u8, pad));
        out.extend_from_slice(&len.to_le_bytes());
    }
    fn frame(payload: &[u8], port: u16) -> Vec<u8> {
        let mut e = vec![0xff; 6];
        e.extend_from_slice(&[0x60, 0x76, 0x88, 0, 0, 1, 0x08, 0x00]);
        let total = (20 + 8 + payload.len()) as u16;
        let mut ip = vec![0x45, 0, 0, 0, 0, 0, 0x40, 0, 64, 17, 0, 0, 192, 168, 1, 201, 255, 255, 255, 255];
        ip[2..4].copy_from_slice(&total.to_be_bytes());
        e.extend_from_slice(&ip);
        e.extend_from_slice(&port.to_be_bytes());
        e.extend_from_slice(&port.to_be_bytes());
        e.extend_from_slice(&((8 + payload.len()) as u16).to_be_bytes());
        e.extend_from_slice(&[0, 0]);
        e.extend_from_slice(payload);
        e
    }
    let mut out = Vec::new();
    let mut shb = 0x1A2B_3C4Du32.to_le_bytes().to_vec();
    shb.extend_from_slice(&[1, 0, 0, 0]);
    shb.extend_from_slice(&(-1i64).to_le_bytes());
    block(&mut out, 0x0A0D_0D0A, &shb);
    let mut idb = vec![1, 0, 0, 0, 0, 0, 0, 0];
    idb.extend_from_slice(&[9, 0, 1, 0, 6, 0, 0, 0]); // if_tsresol = 6 (µs), end of options
    idb.extend_from_slice(&[0, 0, 0, 0]);
    block(&mut out, 1, &idb);
    for (i, p) in payloads.iter().enumerate() {
        let f = frame(p, port);
        let ts = 1_700_000_000_000_000u64 + 1333 * i as u64;
        let mut epb = 0u32.to_le_bytes().to_vec();
        epb.extend_from_slice(&((ts >> 32) as u32).to_le_bytes());
        epb.extend_from_slice(&(ts as u32).to_le_bytes());
        epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
        epb.extend_from_slice(&(f.len() as u32).to_le_bytes());
        epb.extend_from_slice(&f);
        block(&mut out, 6, &epb);
    }
    if let Some(p) = payloads.first() {
        let f = frame(p, port);
        let mut spb = (f.len() as u32).to_le_bytes().to_vec();
        spb.extend_from_slice(&f);
        block(&mut out, 3, &spb);
    }
    out
}

/// A safetensors file of float32 tensors (8-byte header length, JSON header, data).
fn safetensors(tensors: &[(&str, Vec<usize>, Vec<f32>)]) -> Vec<u8> {
    let mut header = serde_json::Map::new();
    let mut data = Vec::new();
    for (name, shape, v) in tensors {
        let a = data.len();
        data.extend(v.iter().flat_map(|x| x.to_le_bytes()));
        header.insert(
            name.to_string(),
            serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [a, data.len()]}),
        );
    }
    let h = serde_json::to_vec(&serde_json::Value::Object(header)).unwrap();
    let mut out = (h.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&h);
    out.extend_from_slice(&data);
    out
}

fn main() {
    let root = Path::new("corpus");
    // packets: single and dual return, two rotations each; RS-16 with a DIFOP packet first
    for (sensor, target) in [(Sensor::Vlp16, "vlp16"), (Sensor::Rs16, "rs16")] {
        for returns in [1, 2] {
            let f = frame(sensor, 48, returns);
            let mut pk: Vec<(f64, Vec<u8>)> = Vec::new();
            if sensor == Sensor::Rs16 {
                let m = if returns == 2 { ReturnMode::Dual } else { ReturnMode::Strongest };
                pk.push((0.0, rs16_difop(m)));
            }
            for rot in 0..2 {
                for p in encode_packets(&f, sensor, None).unwrap() {
                    pk.push((p.time + 0.1 * rot as f64, p.payload));
                }
            }
            let dir = root.join(target);
            write(&dir, &format!("stream_{returns}"), &packet_seed(0, &pk));
            write(&dir, &format!("scan_{returns}"), &packet_seed(4, &pk[..pk.len() / 2]));
            let mut cal = Vec::new();
            let c = sensor.default_calibration();
            for v in c.elevation_deg.iter().chain(&c.azimuth_offset_deg) {
                cal.extend_from_slice(&v.to_le_bytes());
            }
            let mut s = packet_seed(1, &pk[..3]);
            s.splice(1..1, cal);
            write(&dir, &format!("calibrated_{returns}"), &s);
        }
    }
    // captures: pcap from the writer (both sensors), pcapng by hand
    let cap = root.join("capture");
    for (sensor, name) in [(Sensor::Vlp16, "vlp16.pcap"), (Sensor::Rs16, "rs16.pcap")] {
        let frames = [frame(sensor, 48, 1), frame(sensor, 48, 1)];
        let tmp = std::env::temp_dir().join(format!("glassrs_fuzz_seed_{name}"));
        write_pcap(&tmp, frames.iter(), sensor, None).unwrap();
        let mut b = vec![0u8];
        b.extend_from_slice(&fs::read(&tmp).unwrap());
        fs::remove_file(&tmp).ok();
        write(&cap, name, &b);
    }
    let pk: Vec<Vec<u8>> = encode_packets(&frame(Sensor::Vlp16, 48, 1), Sensor::Vlp16, None)
        .unwrap()
        .into_iter()
        .map(|p| p.payload)
        .collect();
    let mut b = vec![0u8];
    b.extend_from_slice(&pcapng(&pk, 2368));
    write(&cap, "vlp16.pcapng", &b);
    // scenes: every built-in scene, JSON and TOML
    for name in BUILTIN {
        let s = builtin(name).unwrap();
        let mut j = vec![0u8];
        j.extend_from_slice(scene_to_json(&s).unwrap().as_bytes());
        write(&root.join("scene"), &format!("{name}.json"), &j);
        let mut t = vec![1u8];
        t.extend_from_slice(scene_to_toml(&s).unwrap().as_bytes());
        write(&root.join("scene"), &format!("{name}.toml"), &t);
    }
    // map images: binary 8 and 16 bit, ASCII with a comment
    let px: Vec<u8> = (0..6 * 4).map(|i| [0u8, 254, 205, 100][i % 4]).collect();
    let mut p5 = vec![130, 0, 130, 39];
    p5.extend_from_slice(&encode_pgm(&px, 6, 4).unwrap());
    write(&root.join("pgm"), "p5_8bit", &p5);
    let mut p16 = vec![130, 1, 130, 39];
    p16.extend_from_slice(b"P5\n3 2\n65535\n");
    for v in [0u16, 65535, 30000, 1, 40000, 12345] {
        p16.extend_from_slice(&v.to_be_bytes());
    }
    write(&root.join("pgm"), "p5_16bit", &p16);
    let mut p2 = vec![1, 0, 130, 39];
    p2.extend_from_slice(b"P2\n# a comment\n3 2\n100\n0 50 100\n101 7 0\n");
    write(&root.join("pgm"), "p2_raw", &p2);
    // trajectories
    let s = builtin(BUILTIN[0]).unwrap();
    let t = Trajectory::for_scene(&s, 5, 10.0, 1.5).unwrap();
    write(&root.join("tum"), "for_scene.txt", t.to_tum_string().as_bytes());
    write(
        &root.join("tum"),
        "hand.txt",
        b"# t tx ty tz qx qy qz qw\n0 1 2 3 0 0 0 1\n0.1 1e3 -2 3.5 0.5 0.5 0.5 0.5\n\n",
    );
    // classifier: hidden sizes 4 and 3
    let v = |n: usize| (0..n).map(|i| (i as f32 * 0.37).sin()).collect::<Vec<f32>>();
    let st = safetensors(&[
        ("fc1.weight", vec![4, 3], v(12)),
        ("fc1.bias", vec![4], v(4)),
        ("fc2.weight", vec![3, 4], v(12)),
        ("fc2.bias", vec![3], v(3)),
        ("fc3.weight", vec![2, 3], v(6)),
        ("fc3.bias", vec![2], v(2)),
        ("input_mean", vec![3], vec![20.0, 30.0, 5.0]),
        ("input_scale", vec![3], vec![10.0, 15.0, 3.0]),
    ]);
    write(&root.join("safetensors"), "mlp_4_3", &st);
    // detector parameters: every method's defaults and an empty object
    for (i, m) in METHODS.iter().enumerate() {
        let mut b = vec![i as u8];
        b.extend_from_slice(serde_json::to_string(&(m.defaults)()).unwrap().as_bytes());
        write(&root.join("detector_config"), &format!("{}.json", m.name), &b);
        write(&root.join("detector_config"), &format!("{}_empty.json", m.name), &[i as u8, b'{', b'}']);
    }
    println!("seeds written under corpus/");
}
