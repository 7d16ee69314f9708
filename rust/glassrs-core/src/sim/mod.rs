//! Glass-aware LiDAR, laser-scanner and depth-camera simulator with ground truth.
//!
//! - [`scene`]: the scene model (walls, floor/ceiling, boxes, pillars, metal frames, glass panes
//!   single/double glazed, framed/frameless, flat/curved) and [`file`] its TOML/JSON form;
//!   [`scenes`] the built-in scenes of the seed papers and a random generator.
//! - [`physics`]: how glass, metal and Lambertian surfaces answer a pulse ([`GlassPhysics`],
//!   [`SensorModel`]); [`beam`] follows one pulse through the scene (grouped slab-test ray casts,
//!   [`raycast`]).
//! - [`lidar`]: VLP-16 / RS-16 frames with per-point truth; [`trajectory`] poses over time (TUM).
//!
//! Every random draw comes from a stream keyed by (seed, frame, beam) ([`rng`]): a simulation
//! gives the same frames for the same seed whatever the thread count.

pub mod beam;
pub mod depth;
pub mod families;
mod fastmath;
pub mod file;
pub mod lidar;
pub mod physics;
pub mod raycast;
pub mod rng;
pub mod scanner2d;
pub mod scene;
pub mod scenes;
pub mod trajectory;

pub use lidar::{simulate, LidarModel, LidarTruth, ReturnMode};
pub use physics::{GlassPhysics, SensorModel};
pub use scene::{MaterialKind, ObjectSpec, Scene, SceneSpec};
pub use trajectory::Trajectory;
#[cfg(test)]
mod tests;
