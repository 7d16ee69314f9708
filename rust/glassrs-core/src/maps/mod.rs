//! Maps: the log-odds occupancy grid and its map_server files.

pub mod grid;
