//! glassrs-core: finds glass in LiDAR, laser-scanner and depth-camera data and repairs the data and
//! the maps. Pure Rust, no Python: every algorithm of glassrs lives here; `glassrs-py` only
//! translates.
//!
//! Conventions (shared by every module):
//! - [`frame::Frame`] is the one organised frame type: `returns × rings × columns`, structure of
//!   arrays, ring 0 = lowest elevation, ROS sensor axes (x forward, y left, z up).
//! - [`labels::Label`] is the one per-point label taxonomy.
//! - [`error::Error`] is the one error type; no public function panics on bad input.

// (before the modules: a macro is seen by the code after it)
/// `fn $name(args) -> ret` that runs `$body(args)` built for AVX-512 (F, BW, VL, DQ) or for AVX2
/// where the CPU has them, else the baseline build: the same operations, so the same values, in
/// wider vectors.
macro_rules! built_for_the_cpu {
    ($(#[$doc:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty => $body:ident) => {
        $(#[$doc])*
        fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq,avx2,fma")]
                fn avx512($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                {
                    // SAFETY: the CPU has AVX-512 F and BW.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

pub mod error;
pub mod frame;
pub mod grid;
pub mod labels;
pub mod organize;
pub mod ring_variance;
pub mod sensors;
pub mod sim;
pub mod stats;
pub mod udp;

pub use error::{Error, Result};
pub use frame::{Frame, Pose};
pub use labels::Label;
