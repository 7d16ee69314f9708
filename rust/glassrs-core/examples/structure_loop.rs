//! The intensity + structure detector on 20 simulated VLP-16 frames of a built-in scene (default
//! the glass parapet: the speed bench's frames), the 20 frames run N times through one detector,
//! for profilers and timings of the core call alone:
//!
//! ```text
//! cargo build --profile fast -p glassrs-core --example structure_loop
//! RAYON_NUM_THREADS=1 target/fast/examples/structure_loop 15 [glass_corridor]
//! ```

use std::time::Instant;

use glassrs_core::detect::intensity_structure::{Config, IntensityStructure};
use glassrs_core::sim::lidar::simulate;
use glassrs_core::sim::scenes::builtin;
use glassrs_core::sim::trajectory::Trajectory;
use glassrs_core::sim::{GlassPhysics, LidarModel};

/// The allocator of the Python extension, as in the benches.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let n: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 10,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("structure_loop N: N must be a count of repeats ({e})");
            std::process::exit(2);
        }
    };
    let run = || -> glassrs_core::Result<()> {
        let name = std::env::args().nth(2).unwrap_or_else(|| "glass_parapet".to_string());
        let scene = builtin(&name)?;
        let traj = Trajectory::for_scene(&scene, 20, 10.0, 0.0)?;
        let (frames, _) = simulate(
            &scene,
            &LidarModel::vlp16(),
            &GlassPhysics::default(),
            &traj.poses,
            &traj.timestamps,
            1,
        )?;
        let mut det = IntensityStructure::new(Config::default())?;
        let (mut planes, mut flagged) = (0usize, 0usize);
        for (f, p) in frames.iter().zip(&traj.poses).take(3) {
            det.detect_frame(f, Some(p))?;
        }
        let t0 = Instant::now();
        for _ in 0..n {
            for (f, p) in frames.iter().zip(&traj.poses) {
                let out = det.detect_frame(std::hint::black_box(f), Some(p))?;
                planes += out.planes.len();
                flagged += out.detection.labels.iter().filter(|&&l| l == 2 || l == 3).count();
            }
        }
        let ms = 1e3 * t0.elapsed().as_secs_f64() / (n * frames.len()) as f64;
        println!(
            "{} frames × {n}: {ms:.3} ms a frame, {planes} planes, {flagged} returns flagged",
            frames.len()
        );
        Ok(())
    };
    if let Err(e) = run() {
        eprintln!("structure_loop: {e}");
        std::process::exit(1);
    }
}
