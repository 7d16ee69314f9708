//! Ring-variance glass filter with range correction (Tibebu et al. 2021, seed 001).
