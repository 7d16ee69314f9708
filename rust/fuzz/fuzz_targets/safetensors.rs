//! Confidence-map classifier files: `read_safetensors_f32` and `Mlp::from_safetensors`.
#![no_main]

use glassrs_core::detect::confidence::mlp::{read_safetensors_f32, Mlp};
use glassrs_fuzz::check_error;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match read_safetensors_f32(data, "fuzz.safetensors") {
        Ok(t) => {
            for (shape, v) in t.values() {
                assert_eq!(shape.iter().product::<usize>(), v.len());
            }
        }
        Err(e) => check_error(&e),
    }
    match Mlp::from_safetensors(data, "fuzz.safetensors") {
        Ok(m) => {
            let p = m.prob(10.0, 20.0, 3.0);
            // (finite weights can still overflow to NaN; never a value outside 0 … 1)
            assert!(p.is_nan() || (0.0..=1.0).contains(&p), "probability {p}");
        }
        Err(e) => check_error(&e),
    }
});
