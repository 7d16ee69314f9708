//! Supplementing a LiDAR map with a depth camera's planar scan (Zhang et al. 2024, §3.3, Eq. 6).
//!
//! For each bearing of the scan with a reading d_camera, the map is walked from the camera's
//! position along the bearing (steps of a quarter cell) to the first occupied cell, d_lidar (none
//! within d_camera + ε: no LiDAR obstacle there):
//! - no LiDAR obstacle, or the camera nearer by more than ε: the camera's obstacle is kept (the
//!   nearer one, for a safe plan) — the cell at d_camera becomes occupied;
//! - the LiDAR nearer by more than ε: the map is left as it is;
//! - within ε: the fused distance d = ρ·d_lidar + δ·d_camera (δ = 1 − ρ) is placed in the world,
//!   (x₀ + d cos φ, y₀ + d sin φ), and that cell becomes occupied.
//!
//! Only obstacles are added: bearings without a reading (depth holes, 0) change nothing — unknown,
//! never free. Cells are ROS `OccupancyGrid` values (i8: −1 unknown, 0 free, 100 occupied), row 0
//! the lowest y, as in [`super::coverage`].

use crate::depth::PlanarScan;
use crate::error::{Error, Result};

/// Settings of [`supplement`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupplementParams {
    /// ε, m: distances closer than this are fused, else the nearer is kept.
    pub epsilon_m: f64,
    /// ρ, the weight of the LiDAR distance in the fusion (δ = 1 − ρ).
    pub rho: f64,
    /// Camera readings beyond this are not used, m.
    pub max_range_m: f64,
    /// The value written into supplemented cells.
    pub occupied_value: i8,
}

impl Default for SupplementParams {
    fn default() -> Self {
        SupplementParams { epsilon_m: 0.1, rho: 0.5, max_range_m: 4.0, occupied_value: 100 }
    }
}

/// What [`supplement`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SupplementStats {
    /// Bearings with a camera reading within range.
    pub readings: usize,
    /// Bearings where the camera's obstacle was nearer (or the LiDAR had none).
    pub camera_nearer: usize,
    /// Bearings where the LiDAR's obstacle was nearer.
    pub lidar_nearer: usize,
    /// Bearings fused with Eq. 6.
    pub fused: usize,
    /// Cells that changed to occupied.
    pub cells_added: usize,
}

/// Add the obstacles of `scan` (in the map's frame) to `cells` (`height × width`, resolution and
/// origin of the lower-left corner).
#[allow(clippy::too_many_arguments)]
pub fn supplement(
    cells: &mut [i8],
    width: usize,
    height: usize,
    resolution: f64,
    origin_x: f64,
    origin_y: f64,
    scan: &PlanarScan,
    params: &SupplementParams,
) -> Result<SupplementStats> {
    let n = width
        .checked_mul(height)
        .filter(|&n| n > 0)
        .ok_or_else(|| Error::input("map shape", "a non-empty 2-D grid", format!("{height}×{width}")))?;
    if cells.len() != n {
        return Err(Error::input("map", format!("{n} cells ({height}×{width})"), cells.len()));
    }
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(Error::input("resolution", "a finite value > 0 m", resolution));
    }
    if !(origin_x.is_finite() && origin_y.is_finite()) {
        return Err(Error::input("origin", "finite coordinates", format!("({origin_x}, {origin_y})")));
    }
    if !(params.epsilon_m.is_finite() && params.epsilon_m >= 0.0) {
        return Err(Error::input("epsilon_m", "a finite value ≥ 0 m", params.epsilon_m));
    }
    if !(0.0..=1.0).contains(&params.rho) {
        return Err(Error::input("rho", "a weight in [0, 1]", params.rho));
    }
    if params.max_range_m.is_nan() || params.max_range_m <= 0.0 {
        return Err(Error::input("max_range_m", "a value > 0 m", params.max_range_m));
    }
    if params.occupied_value < 50 {
        return Err(Error::input("occupied_value", "an occupied value (50 … 100)", params.occupied_value));
    }
    if !(scan.origin_x.is_finite()
        && scan.origin_y.is_finite()
        && scan.angle_min.is_finite()
        && scan.angle_increment.is_finite())
    {
        return Err(Error::input("scan", "a finite origin and bearings", "a non-finite value"));
    }
    let cell = |x: f64, y: f64| -> Option<usize> {
        let j = ((x - origin_x) / resolution).floor();
        let i = ((y - origin_y) / resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < height && (j as usize) < width)
            .then(|| i as usize * width + j as usize)
    };
    let (x0, y0) = (scan.origin_x, scan.origin_y);
    let step = resolution / 4.0;
    let mut st = SupplementStats::default();
    let mark = |cells: &mut [i8], d: f64, c: f64, s: f64, st: &mut SupplementStats| {
        if let Some(k) = cell(x0 + d * c, y0 + d * s) {
            if cells[k] < 50 {
                st.cells_added += 1;
            }
            cells[k] = params.occupied_value;
        }
    };
    for (b, &r) in scan.ranges.iter().enumerate() {
        let d_cam = r as f64;
        if !(d_cam.is_finite() && d_cam > 0.0 && d_cam <= params.max_range_m) {
            continue;
        }
        st.readings += 1;
        let phi = scan.angle_min + b as f64 * scan.angle_increment;
        let (c, s) = (phi.cos(), phi.sin());
        // the first occupied cell along the bearing, up to d_camera + ε
        let reach = d_cam + params.epsilon_m;
        let mut d_lidar = None;
        let mut last = usize::MAX;
        let steps = (reach / step).floor() as usize;
        for idx in 0..=steps {
            let t = idx as f64 * step;
            if let Some(k) = cell(x0 + t * c, y0 + t * s) {
                if k != last && cells[k] >= 50 {
                    d_lidar = Some(t);
                    break;
                }
                last = k;
            }
        }
        match d_lidar {
            Some(dl) if (dl - d_cam).abs() <= params.epsilon_m => {
                st.fused += 1;
                let d = params.rho * dl + (1.0 - params.rho) * d_cam;
                mark(cells, d, c, s, &mut st);
            }
            Some(dl) if dl < d_cam => st.lidar_nearer += 1,
            _ => {
                st.camera_nearer += 1;
                mark(cells, d_cam, c, s, &mut st);
            }
        }
    }
    Ok(st)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(r: Vec<f32>) -> PlanarScan {
        PlanarScan { origin_x: 0.05, origin_y: 0.05, angle_min: 0.0, angle_increment: 0.0, ranges: r }
    }

    #[test]
    fn the_three_cases() {
        // a 40 × 3 corridor of 0.1 m cells, free; the LiDAR saw a wall at x = 2.0 m (column 20)
        let (w, h) = (40, 3);
        let mut m = vec![0i8; w * h];
        m[20] = 100;
        let p = SupplementParams { epsilon_m: 0.15, rho: 0.5, ..Default::default() };
        // camera 1.0 m: nearer by far more than ε → occupied at x = 1.05 (column 10)
        let mut a = m.clone();
        let st = supplement(&mut a, w, h, 0.1, 0.0, 0.0, &scan(vec![1.0]), &p).unwrap();
        assert_eq!((st.camera_nearer, st.cells_added), (1, 1));
        assert_eq!(a[10], 100);
        // camera 3.0 m: the LiDAR is nearer → nothing added
        let mut a = m.clone();
        let st = supplement(&mut a, w, h, 0.1, 0.0, 0.0, &scan(vec![3.0]), &p).unwrap();
        assert_eq!((st.lidar_nearer, st.cells_added), (1, 0));
        assert_eq!(a, m);
        // camera 1.85 m vs the LiDAR's 1.95 m (the entry into column 20, from x = 0.05): fused
        // d = (1.95 + 1.85)/2 = 1.90 → x = 1.95, column 19
        let mut a = m.clone();
        let st = supplement(&mut a, w, h, 0.1, 0.0, 0.0, &scan(vec![1.85]), &p).unwrap();
        assert_eq!(st.fused, 1);
        assert_eq!(a[19], 100);
        // no reading: unknown, nothing changes
        let mut a = m.clone();
        let st = supplement(&mut a, w, h, 0.1, 0.0, 0.0, &scan(vec![f32::NAN, 0.0]), &p).unwrap();
        assert_eq!(st, SupplementStats::default());
        assert_eq!(a, m);
    }
}
