//! Geometry shared by the methods: plane frames and plane fits, neighbourhoods on the ring × column
//! layout, scalar fields on a plane grid (gradient, divergence), sector histograms and quadratic
//! Bézier curves.
//!
//! Everything here works in `f64` on plain arrays; nothing allocates per point. A spinning LiDAR's
//! frame is already organised by ring and column, so neighbourhoods are windows of that layout
//! ([`neighbourhood`]), not k-d tree queries.

pub mod bezier;
pub mod field;
pub mod neighbourhood;
pub mod plane;
pub mod sector;

pub use bezier::QuadBezier2;
pub use plane::{Plane, PlaneFrame};
