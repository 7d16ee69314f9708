//! Maps: the log-odds occupancy grid and its map_server files.

pub mod coverage;
pub mod glass_map;
pub mod grid;
pub mod map_server;
pub mod normals;
pub mod raycast;
pub mod scene_map;
pub mod supplement;
