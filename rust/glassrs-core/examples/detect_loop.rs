//! The ring-variance filter run N times on the criterion bench's frame (a room whose wall at
//! x = 3 m is glass for |y| < 1.2 m), for profilers and instruction counts:
//!
//! ```text
//! cargo build --release -p glassrs-core --example detect_loop
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/detect_loop 10
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/detect_loop 30
//! ```
//!
//! Instructions per frame = (the second count − the first) / 20 (the set-up cancels out).

use glassrs_core::detect::ring_variance::{detect, Config};

/// The allocator of the Python extension, as in the benches.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[path = "../benches/common/mod.rs"]
mod common;

fn main() {
    let n: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 10,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("detect_loop N: N must be a count of frames ({e})");
            std::process::exit(2);
        }
    };
    let frame = common::glass_room();
    let cfg = Config { threshold_m: 0.03, ..Config::default() };
    let mut spans = 0;
    for _ in 0..n {
        match detect(std::hint::black_box(&frame), &cfg) {
            Ok(d) => spans += d.spans.len(),
            Err(e) => {
                eprintln!("detect_loop: {e}");
                std::process::exit(1);
            }
        }
    }
    println!("{n} frames, {spans} spans");
}
