//! Unordered point clouds (PointCloud2, numpy) organised into frames by ring and azimuth bin.
