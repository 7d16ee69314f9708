//! Depth cameras: repair of depth inside glass masks ([`repair`]), the camera model and the
//! reduction of a depth image to a planar scan ([`camera`]).

mod bitrows;
pub mod camera;
pub mod repair;

pub use camera::{depth_to_scan, CameraModel, PlanarScan, ScanParams};
pub use repair::{repair, DepthPixel, RepairParams, RepairStats};
