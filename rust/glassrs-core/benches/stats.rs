//! Criterion benches of the rolling statistics on one VLP-16-sized frame (16 × 1800 float32
//! ranges): rolling std with window 11 (centred 5 + 1 + 5, and trailing as bottleneck's
//! move_std), float32 and float64 out, dense and with missing returns; and the floor of any
//! rolling std on this CPU: the roots alone (one per output, no window sums).
//! `cargo bench -p glassrs-core --bench stats`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use glassrs_core::kernels::rolling::{rolling, Window};

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// The floor of any rolling std with float32 out: one float32 root per output of a float64 value
/// (what every output needs however its window sums are formed), vectorised for this CPU.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
fn roots_f32(x: &[f32], out: &mut [f32]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = (f64::from(v) as f32).sqrt();
    }
}

/// The same with float64 out: one float64 root per output.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
fn roots_f64(x: &[f32], out: &mut [f64]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = f64::from(v).sqrt();
    }
}

fn benches(c: &mut Criterion) {
    let (rows, cols) = (16, 1800);
    let mut seed = 1;
    let dense: Vec<f32> = (0..rows * cols).map(|_| (0.5 + 29.5 * lcg(&mut seed)) as f32).collect();
    let mut holes = dense.clone();
    for v in holes.iter_mut() {
        if lcg(&mut seed) < 0.1 {
            *v = f32::NAN;
        }
    }
    let centred = Window::default();
    let trailing = Window { before: 10, after: 0, min_count: 11, ..Window::default() };
    let mut o32 = vec![0f32; rows * cols];
    let mut o64 = vec![0f64; rows * cols];
    for (name, data) in [("dense", &dense), ("10% NaN", &holes)] {
        for (wname, win) in [("trailing", &trailing), ("centred", &centred)] {
            c.bench_function(&format!("rolling_std 16x1800 w11 {wname} {name} f32 out"), |b| {
                b.iter(|| {
                    rolling::<f32, f32>(black_box(data), rows, cols, win, None, Some(&mut o32)).unwrap()
                })
            });
            c.bench_function(&format!("rolling_std 16x1800 w11 {wname} {name} f64 out"), |b| {
                b.iter(|| {
                    rolling::<f32, f64>(black_box(data), rows, cols, win, None, Some(&mut o64)).unwrap()
                })
            });
        }
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl") {
        // SAFETY (both): the CPU has AVX-512F/VL (checked above).
        c.bench_function("floor: roots only 16x1800 f32 out", |b| {
            b.iter(|| unsafe { roots_f32(black_box(&dense), &mut o32) })
        });
        c.bench_function("floor: roots only 16x1800 f64 out", |b| {
            b.iter(|| unsafe { roots_f64(black_box(&dense), &mut o64) })
        });
    }
    let mut m64 = vec![0f64; rows * cols];
    c.bench_function("rolling_mean_std 16x1800 w11 centred 10% NaN f64 out", |b| {
        b.iter(|| {
            rolling::<f32, f64>(black_box(&holes), rows, cols, &centred, Some(&mut m64), Some(&mut o64))
                .unwrap()
        })
    });
}

criterion_group! {
    name = group;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(group);
