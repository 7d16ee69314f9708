//! glassrs-core: finds glass in LiDAR, laser-scanner and depth-camera data and repairs the data and
//! the maps. Pure Rust, no Python: every algorithm of glassrs lives here; `glassrs-py` only
//! translates.
//!
//! Conventions (shared by every module):
//! - [`frame::Frame`] is the one organised frame type: `returns × rings × columns`, structure of
//!   arrays, ring 0 = lowest elevation, ROS sensor axes (x forward, y left, z up).
//! - [`labels::Label`] is the one per-point label taxonomy.
//! - [`error::Error`] is the one error type; no public function panics on bad input.

// (first: its macro is seen by the modules after it)
#[macro_use]
pub mod kernels;

pub mod depth;
pub mod detect;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod io;
pub mod labels;
pub mod maps;
pub mod sim;
pub mod stream;

pub use error::{Error, Result};
pub use frame::{Frame, Pose};
pub use labels::Label;
