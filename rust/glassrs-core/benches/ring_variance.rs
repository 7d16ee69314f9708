//! Criterion benches: rolling std of one VLP-16 frame of ranges (16 × 1800, window 11) and the
//! whole ring-variance filter on a frame with a glass wall. `cargo bench -p glassrs-core`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use glassrs_core::detect::ring_variance::{detect, Config};
use glassrs_core::kernels::rolling::{rolling, Window};

/// The allocator of the Python extension (see `rust/glassrs-py/src/lib.rs`): a frame's output arrays
/// reuse freed pages instead of page-faulting fresh ones in, as in the Python benches.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod common;
use common::glass_room;

fn benches(c: &mut Criterion) {
    let f = glass_room();
    let win = Window::default();
    let mut out = vec![0f32; f.range.len()];
    c.bench_function("rolling_std 16x1800 w11 f32 out", |b| {
        b.iter(|| rolling::<f32, f32>(black_box(&f.range), 16, 1800, &win, None, Some(&mut out)).unwrap())
    });
    let mut out64 = vec![0f64; f.range.len()];
    c.bench_function("rolling_std 16x1800 w11 f64 out", |b| {
        b.iter(|| rolling::<f32, f64>(black_box(&f.range), 16, 1800, &win, None, Some(&mut out64)).unwrap())
    });
    let cfg = Config { threshold_m: 0.03, ..Config::default() };
    c.bench_function("ring_variance detect 16x1800", |b| b.iter(|| detect(black_box(&f), &cfg).unwrap()));
}

criterion_group!(group, benches);
criterion_main!(group);
