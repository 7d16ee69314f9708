//! The one CPU-dispatch helper of the crate.
//!
//! Every kernel is portable Rust that the compiler vectorises. [`built_for_the_cpu!`] builds the
//! same body again with wider vector features enabled and picks the build at run time, so the
//! values are those of the portable build on every CPU.

/// `fn $name(args) -> ret` that runs `$body(args)` built for the instruction set [`isa`] picks
/// (AVX-512 F/BW/VL/DQ, AVX2 + FMA, or the baseline build): the same operations, so the same
/// values, in wider vectors.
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
                #[target_feature(enable = "avx2,fma")]
                fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                match $crate::kernels::isa() {
                    // SAFETY: `isa()` returns Avx512 only where the CPU has every feature enabled
                    // above (F, BW, VL, DQ, AVX2, FMA).
                    $crate::kernels::Isa::Avx512 => return unsafe { avx512($($arg),*) },
                    // SAFETY: `isa()` returns Avx2 only where the CPU has AVX2 and FMA.
                    $crate::kernels::Isa::Avx2 => return unsafe { avx2($($arg),*) },
                    $crate::kernels::Isa::Portable => {}
                }
            }
            $body($($arg),*)
        }
    };
}

use std::sync::OnceLock;

/// The instruction sets a [`built_for_the_cpu!`] kernel can be built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86_64, NEON on aarch64): what every CPU of the target runs.
    Portable,
    /// x86_64 with AVX2 and FMA.
    Avx2,
    /// x86_64 with AVX-512 F, BW, VL and DQ (and AVX2, FMA).
    Avx512,
}

impl Isa {
    /// The name `GLASSRS_ISA` takes for this set.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this CPU runs code built for this set.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                Isa::Avx2.supported()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// The widest set this CPU supports, capped by the environment variable `GLASSRS_ISA`
/// (`portable`, `avx2`, `avx512`; read once, at the first call): the override lets a test or a
/// user run the portable path on any machine. A set the CPU lacks, or an unknown name, falls back
/// to the widest supported set below it.
pub fn isa() -> Isa {
    static ISA: OnceLock<Isa> = OnceLock::new();
    *ISA.get_or_init(|| {
        let cap = match std::env::var("GLASSRS_ISA").as_deref() {
            Ok("portable") => Isa::Portable,
            Ok("avx2") => Isa::Avx2,
            _ => Isa::Avx512,
        };
        [Isa::Avx512, Isa::Avx2, Isa::Portable]
            .into_iter()
            .find(|&s| (s as u8) <= (cap as u8) && s.supported())
            .unwrap_or(Isa::Portable)
    })
}
