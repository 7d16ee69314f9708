//! Numeric kernels shared by the methods: rolling statistics along rings, medians, and the one
//! CPU-dispatch helper ([`built_for_the_cpu!`]).

// (first: its macro is seen by the modules after it)
#[macro_use]
mod dispatch;

pub use dispatch::{isa, Isa};

pub mod medians;
pub mod rolling;
