//! Glass detectors: one folder per method.

pub mod ring_variance;
