//! Criterion: decode one 10 Hz VLP-16 rotation (75 data packets) into a frame.
//! Uses the shared data set when present (../shared/data beside the project), else packets
//! encoded from an analytic frame of the same shape.

use criterion::{criterion_group, criterion_main, Criterion};
use glassrs_core::frame::Frame;
use glassrs_core::io::pcap::CaptureReader;
use glassrs_core::io::sensors::encode::encode_packets;
use glassrs_core::io::sensors::{decode_scan, PacketDecoder, Sensor};
use std::hint::black_box;
use std::path::PathBuf;

// As in the Python extension: freed frame buffers stay mapped (see glassrs-py/src/sensors.rs).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn rotation() -> (Vec<Vec<u8>>, Vec<f64>, &'static str) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/vlp16_pcap_small/rust-lidar-utils_velodyne_vlp16.pcap");
    if let Ok(mut r) = CaptureReader::open(&p) {
        let (mut pk, mut ts) = (Vec::new(), Vec::new());
        while let Ok(Some(d)) = r.next_datagram() {
            if d.dst_port == 2368 && d.payload.len() == 1206 && pk.len() < 75 {
                pk.push(d.payload.to_vec());
                ts.push(d.time);
            }
        }
        if pk.len() == 75 {
            return (pk, ts, "real capture");
        }
    }
    let cal = Sensor::Vlp16.default_calibration();
    let mut f = Frame::new(16, 1800, 1).unwrap();
    f.elevation_deg = cal.ring_elevations();
    for c in 0..1800 {
        f.azimuth_deg[c] = (360.0 - 0.2 * c as f32).rem_euclid(360.0);
        for r in 0..16 {
            f.range[r * 1800 + c] = 2.0 + ((r * 7 + c * 13) % 500) as f32 * 0.1;
            f.intensity[r * 1800 + c] = ((r + c) % 256) as f32;
            f.return_type[r * 1800 + c] = 1;
        }
    }
    let enc = encode_packets(&f, Sensor::Vlp16, None).unwrap();
    let ts = enc.iter().map(|p| p.time).collect();
    (enc.into_iter().map(|p| p.payload).collect(), ts, "synthetic")
}

fn bench(c: &mut Criterion) {
    let (packets, stamps, what) = rotation();
    let slices: Vec<&[u8]> = packets.iter().map(|p| p.as_slice()).collect();
    eprintln!("decoding 75 VLP-16 packets ({what})");
    if std::env::var("GLASSRS_BENCH_SCALING").is_ok() {
        for n in [1usize, 5, 10, 20, 40, 75] {
            let t = std::time::Instant::now();
            for _ in 0..200 {
                black_box(decode_scan(Sensor::Vlp16, None, &slices[..n], &stamps[..n]).unwrap());
            }
            eprintln!("{n} packets: {:.1} µs", t.elapsed().as_secs_f64() / 200.0 * 1e6);
        }
        let t = std::time::Instant::now();
        for _ in 0..200 {
            black_box(PacketDecoder::new(Sensor::Vlp16, None).unwrap());
        }
        eprintln!("new: {:.1} µs", t.elapsed().as_secs_f64() / 200.0 * 1e6);
        // the memory floor: a frame of the same shape allocated and filled
        let mut m = (0..2000)
            .map(|_| {
                let s = std::time::Instant::now();
                black_box(Frame::new(16, 1800, 1).unwrap());
                s.elapsed().as_secs_f64() * 1e6
            })
            .fold(f64::INFINITY, f64::min);
        eprintln!("Frame::new(16, 1800, 1): min {m:.1} µs");
        m = (0..2000)
            .map(|_| {
                let s = std::time::Instant::now();
                black_box(decode_scan(Sensor::Vlp16, None, &slices[..1], &stamps[..1]).unwrap());
                s.elapsed().as_secs_f64() * 1e6
            })
            .fold(f64::INFINITY, f64::min);
        eprintln!("decode_scan of 1 packet: min {m:.1} µs");
    }
    if let Some(n) = std::env::var("GLASSRS_BENCH_CALLS").ok().and_then(|v| v.parse::<usize>().ok()) {
        // a fixed number of decodes and nothing else, for instruction counts (callgrind): the
        // difference of two counts is the steady cost per rotation (GLASSRS_BENCH_STREAM: through
        // the streaming decoder, packet by packet)
        let stream = std::env::var("GLASSRS_BENCH_STREAM").is_ok();
        for _ in 0..n {
            if stream {
                let mut d = PacketDecoder::new(Sensor::Vlp16, None).unwrap();
                for (p, t) in slices.iter().zip(&stamps) {
                    black_box(d.push(p, *t).unwrap());
                }
                black_box(d.finish());
            } else {
                black_box(decode_scan(Sensor::Vlp16, None, &slices, &stamps).unwrap());
            }
        }
        return;
    }
    if std::env::var("GLASSRS_BENCH_MIN").is_ok() {
        // minimum and median of single decodes: the minimum is the steadiest figure on a busy machine
        let mut t: Vec<f64> = (0..3000)
            .map(|_| {
                let s = std::time::Instant::now();
                black_box(decode_scan(Sensor::Vlp16, None, &slices, &stamps).unwrap());
                s.elapsed().as_secs_f64() * 1e6
            })
            .collect();
        t.sort_by(f64::total_cmp);
        eprintln!("decode_scan: min {:.1} µs, median {:.1} µs", t[0], t[t.len() / 2]);
    }
    c.bench_function("vlp16_decode_scan_75_packets", |b| {
        b.iter(|| black_box(decode_scan(Sensor::Vlp16, None, black_box(&slices), &stamps).unwrap()))
    });
    c.bench_function("vlp16_packet_decoder_75_packets", |b| {
        b.iter(|| {
            let mut d = PacketDecoder::new(Sensor::Vlp16, None).unwrap();
            let mut n = 0;
            for (p, t) in slices.iter().zip(&stamps) {
                n += d.push(p, *t).unwrap().len();
            }
            black_box((n, d.finish()))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
