//! A loop for profiling the occupancy grid's update: `N` scans of 1808 beams (a VLP-16 frame's
//! columns) of 1–15 m from the middle of an 800 × 800 grid of 5 cm cells.
//! `cargo build --profile fast -p glassrs-core --example grid_loop`, then run it under
//! `perf stat` or `valgrind --tool=callgrind`.

use glassrs_core::maps::grid::OccupancyGrid;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(200);
    let beams = 1808;
    let mut s = 7u64;
    let ranges: Vec<f32> = (0..beams)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            1.0 + 14.0 * ((s >> 11) as f64 / (1u64 << 53) as f64) as f32
        })
        .collect();
    let inc = std::f64::consts::TAU / beams as f64;
    let mut g = OccupancyGrid::new(0.05, -20.0, -20.0, 800, 800).expect("grid");
    let t = std::time::Instant::now();
    for k in 0..n {
        let yaw = 0.01 * k as f64;
        g.integrate_scan(&ranges, 0.0, inc, [0.3, -0.2, yaw], 0.0, 30.0).expect("scan");
    }
    let dt = t.elapsed().as_secs_f64() / n as f64;
    println!("{:.1} µs per scan of {beams} beams", dt * 1e6);
}
