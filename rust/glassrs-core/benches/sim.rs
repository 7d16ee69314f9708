//! Simulator throughput: one VLP-16 frame (16 × 1808 beams) of a 20-object random room and of
//! the built-in glass corridor.
//!
//! `cargo bench -p glassrs-core --bench sim` runs criterion. With `-- --frames N [random20 |
//! glass_corridor]` the binary only simulates N frames of one scene (seed 7, frames 0..N) and
//! exits: the loop to count instructions with `valgrind --tool=callgrind` (per frame: the
//! difference between N = 4 and N = 1, over 3).

use criterion::Criterion;
use glassrs_core::sim::lidar::simulate_frame;
use glassrs_core::sim::raycast::Tracer;
use glassrs_core::sim::scenes::{builtin, random_scene, RandomSceneParams};
use glassrs_core::sim::{GlassPhysics, LidarModel, Scene};
use glassrs_core::Pose;

fn scene(name: &str) -> Scene {
    match name {
        "random20" => {
            random_scene(1, &RandomSceneParams { objects: 20, ..Default::default() }).expect("scene")
        }
        other => builtin(other).expect("scene"),
    }
}

fn bench(c: &mut Criterion) {
    let model = LidarModel::vlp16();
    let physics = GlassPhysics::default();
    let pose = Pose::translation(0.0, 0.0, 0.9);
    let mut frame = 0u64;
    for name in ["random20", "glass_corridor"] {
        let tracer = Tracer::new(&scene(name));
        c.bench_function(&format!("vlp16_frame_{name}"), |b| {
            b.iter(|| {
                frame += 1;
                simulate_frame(&tracer, &model, &physics, &pose, 0.0, 0.0, 7, frame).expect("frame")
            })
        });
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--frames") {
        let n: u64 = args.get(i + 1).and_then(|s| s.parse().ok()).expect("--frames N");
        let tracer = Tracer::new(&scene(args.get(i + 2).map_or("random20", String::as_str)));
        let (model, physics) = (LidarModel::vlp16(), GlassPhysics::default());
        let pose = Pose::translation(0.0, 0.0, 0.9);
        for f in 0..n {
            let out = simulate_frame(&tracer, &model, &physics, &pose, 0.0, 0.0, 7, f).expect("frame");
            std::hint::black_box(out);
        }
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
