//! Glass-aware LiDAR, laser-scanner and depth-camera simulator with ground truth.
