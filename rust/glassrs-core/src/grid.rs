//! Occupancy grids and grid ray casting.
