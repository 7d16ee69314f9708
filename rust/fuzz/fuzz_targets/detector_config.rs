//! Detector parameters as a user writes them (JSON; the stream's `--config FILE.json`): the first
//! input byte picks the method of the registry, the rest is its parameters. A detector that
//! builds detects on a small frame (a wall with a pane of weak, scattered returns, some no
//! returns) and returns one value per point.
#![no_main]

use glassrs_core::detect::METHODS;
use glassrs_core::frame::Frame;
use glassrs_fuzz::check_error;
use libfuzzer_sys::fuzz_target;

fn frame() -> Frame {
    let (rings, cols) = (16usize, 90usize);
    let el: Vec<f32> = (0..rings).map(|r| -15.0 + 2.0 * r as f32).collect();
    let az: Vec<f32> = (0..cols).map(|c| -45.0 + c as f32).collect();
    let mut range = vec![f32::NAN; rings * cols];
    for r in 0..rings {
        for c in 0..cols {
            let a = az[c].to_radians();
            let wall = 4.0 / a.cos();
            range[r * cols + c] = match c {
                30..=50 if (r + c) % 3 == 0 => f32::NAN,
                30..=50 => wall * (1.0 + 0.3 * ((r * 7 + c * 13) % 5) as f32),
                _ => wall,
            };
        }
    }
    let mut f = Frame::from_ranges(range, az, el).expect("a valid frame");
    for (i, v) in f.intensity.iter_mut().enumerate() {
        *v = if (30..=50).contains(&(i % cols)) { 2.0 } else { 40.0 };
    }
    f
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, text)) = data.split_first() else { return };
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(text) else { return };
    let method = &METHODS[pick as usize % METHODS.len()];
    let mut det = match (method.build)(&value) {
        Ok(d) => d,
        Err(e) => return check_error(&e),
    };
    let f = frame();
    for _ in 0..2 {
        match det.detect(&f, None) {
            Ok(d) => {
                let n = f.layer_len();
                assert_eq!((d.labels.len(), d.glass_prob.len(), d.range.len()), (n, n, n));
                assert!(
                    d.glass_prob.iter().all(|p| p.is_nan() || (0.0..=1.0).contains(p)),
                    "probability out of 0 … 1"
                );
            }
            Err(e) => check_error(&e),
        }
    }
});
