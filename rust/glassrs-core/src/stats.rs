//! Sliding-window statistics along rings: rolling mean and standard deviation, jumps.
