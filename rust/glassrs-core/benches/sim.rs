//! Simulator throughput: one VLP-16 frame (16 × 1808 beams) of a 20-object random room.

use criterion::{criterion_group, criterion_main, Criterion};
use glassrs_core::sim::lidar::simulate_frame;
use glassrs_core::sim::raycast::Tracer;
use glassrs_core::sim::scenes::{builtin, random_scene, RandomSceneParams};
use glassrs_core::sim::{GlassPhysics, LidarModel};
use glassrs_core::Pose;

fn bench(c: &mut Criterion) {
    let model = LidarModel::vlp16();
    let physics = GlassPhysics::default();
    let pose = Pose::translation(0.0, 0.0, 0.9);
    let scene = random_scene(1, &RandomSceneParams { objects: 20, ..Default::default() }).expect("scene");
    let tracer = Tracer::new(&scene);
    let mut frame = 0u64;
    c.bench_function("vlp16_frame_random20", |b| {
        b.iter(|| {
            frame += 1;
            simulate_frame(&tracer, &model, &physics, &pose, 0.0, 0.0, 7, frame).expect("frame")
        })
    });
    let corridor = builtin("glass_corridor").expect("scene");
    let tracer = Tracer::new(&corridor);
    c.bench_function("vlp16_frame_glass_corridor", |b| {
        b.iter(|| {
            frame += 1;
            simulate_frame(&tracer, &model, &physics, &pose, 0.0, 0.0, 7, frame).expect("frame")
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
