//! The frame the filter's benches and the profiling example run on.

use glassrs_core::Frame;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// A full rotation of 16 rings in a room whose wall at x = 3 m is glass for |y| < 1.2 m.
pub fn glass_room() -> Frame {
    let (rings, cols) = (16, 1800);
    let mut seed = 1;
    let az: Vec<f32> = (0..cols).map(|c| c as f32 * 0.2).collect();
    let el: Vec<f32> = (0..rings).map(|r| -15.0 + 2.0 * r as f32).collect();
    let mut range = vec![0f32; rings * cols];
    let mut inten = vec![0f32; rings * cols];
    for r in 0..rings {
        let ce = (el[r] as f64).to_radians().cos();
        for c in 0..cols {
            let a = (az[c] as f64).to_radians();
            let (s, co) = a.sin_cos();
            // distance along the beam's horizontal direction to the walls at +pos and −neg
            let wall = |v: f64, pos: f64, neg: f64| {
                if v > 0.0 {
                    pos / v
                } else if v < 0.0 {
                    -neg / v
                } else {
                    f64::INFINITY
                }
            };
            let (tx, ty) = (wall(co, 3.0, 4.0), wall(s, 3.0, 3.0));
            let through = co > 0.0 && tx <= ty && (3.0 * a.tan()).abs() < 1.2;
            let rho = if through { 7.0 / co } else { tx.min(ty) };
            let noise = if through { 0.05 } else { 0.005 };
            range[r * cols + c] = (rho / ce + noise * (lcg(&mut seed) - 0.5) * 3.4) as f32;
            inten[r * cols + c] = if through { 8.0 } else { 40.0 };
        }
    }
    let mut f = Frame::from_ranges(range, az, el).expect("valid frame");
    f.intensity = inten;
    f
}
