//! The organised frame of a spinning multi-beam LiDAR.
//!
//! Layout: structure of arrays, each per-point array holds `returns × rings × columns` values in
//! row-major order (`index = (k * rings + ring) * columns + column`). Ring 0 is the lowest elevation.
//! A 2-D laser scan is a frame with one ring. Coordinates are in the sensor frame with ROS axes
//! (x forward, y left, z up). `range` is NaN where there is no return (REP 117: NaN = invalid).

pub mod organize;

use crate::error::{Error, Result};

/// Rigid transform sensor → world.
pub type Pose = nalgebra::Isometry3<f64>;

/// Return type codes stored per point in [`Frame::return_type`].
pub mod return_type {
    /// Unknown (built from arrays without return information).
    pub const UNKNOWN: u8 = 0;
    /// The strongest echo of the pulse.
    pub const STRONGEST: u8 = 1;
    /// The last echo of the pulse.
    pub const LAST: u8 = 2;
    /// The strongest echo is also the last (dual-return sensors report it once).
    pub const STRONGEST_AND_LAST: u8 = 3;
    /// The second-strongest echo (dual return when strongest and last coincide).
    pub const SECOND_STRONGEST: u8 = 4;
}

/// One organised frame. Construct it with [`Frame::new`] (all no-return) or
/// [`Frame::from_ranges`], then fill the arrays; [`Frame::validate`] checks the invariants.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Number of rings (beams), ring 0 lowest.
    pub rings: usize,
    /// Number of columns (firings) in acquisition order.
    pub columns: usize,
    /// Returns per pulse kept: 1, or 2 for dual return (layer 0 strongest, layer 1 last).
    pub returns: usize,
    /// Range in metres, NaN = no return.
    pub range: Vec<f32>,
    /// Intensity on the sensor's own scale (VLP-16: calibrated reflectivity 0–255; RS-16: 0–255).
    pub intensity: Vec<f32>,
    /// x in metres (sensor frame, forward).
    pub x: Vec<f32>,
    /// y in metres (sensor frame, left).
    pub y: Vec<f32>,
    /// z in metres (sensor frame, up).
    pub z: Vec<f32>,
    /// Seconds from the frame's timestamp to the firing of this point.
    pub time_offset: Vec<f32>,
    /// Return type code per point, see [`return_type`].
    pub return_type: Vec<u8>,
    /// Per column: azimuth in degrees, counter-clockwise from +x about +z (ROS), in [0, 360).
    pub azimuth_deg: Vec<f32>,
    /// Per ring: elevation in degrees, ascending.
    pub elevation_deg: Vec<f32>,
    /// Seconds (sensor clock or epoch) of the frame start.
    pub timestamp: f64,
    /// Sensor → world, when known.
    pub pose: Option<Pose>,
    /// True when the frame does not cover a whole rotation (first or last frame of a capture).
    pub partial: bool,
}

impl Frame {
    /// A frame of the given shape with no returns (range NaN, everything else zero).
    pub fn new(rings: usize, columns: usize, returns: usize) -> Result<Frame> {
        if rings == 0 {
            return Err(Error::input("rings", "at least 1", rings));
        }
        if !(1..=2).contains(&returns) {
            return Err(Error::input("returns", "1 or 2", returns));
        }
        let n = rings.checked_mul(columns).and_then(|v| v.checked_mul(returns)).ok_or_else(|| {
            Error::input("frame size", "rings*columns*returns to fit in memory", "overflow")
        })?;
        Ok(Frame {
            rings,
            columns,
            returns,
            range: vec![f32::NAN; n],
            intensity: vec![0.0; n],
            x: vec![f32::NAN; n],
            y: vec![f32::NAN; n],
            z: vec![f32::NAN; n],
            time_offset: vec![0.0; n],
            return_type: vec![return_type::UNKNOWN; n],
            azimuth_deg: vec![0.0; columns],
            elevation_deg: vec![0.0; rings],
            timestamp: 0.0,
            pose: None,
            partial: false,
        })
    }

    /// A single-return frame from ranges (`rings × columns`), column azimuths and ring elevations;
    /// x/y/z are computed with [`Frame::compute_xyz`].
    pub fn from_ranges(range: Vec<f32>, azimuth_deg: Vec<f32>, elevation_deg: Vec<f32>) -> Result<Frame> {
        let rings = elevation_deg.len();
        let columns = azimuth_deg.len();
        if range.len() != rings * columns {
            return Err(Error::input(
                "range",
                format!("{rings}×{columns} = {} values (rings × columns)", rings * columns),
                format!("{} values", range.len()),
            ));
        }
        let mut f = Frame::new(rings, columns, 1)?;
        f.range = range;
        f.azimuth_deg = azimuth_deg;
        f.elevation_deg = elevation_deg;
        f.compute_xyz();
        f.validate()?;
        Ok(f)
    }

    /// Values per return layer (`rings × columns`).
    #[inline]
    pub fn layer_len(&self) -> usize {
        self.rings * self.columns
    }

    /// Flat index of (return layer, ring, column).
    #[inline]
    pub fn index(&self, layer: usize, ring: usize, column: usize) -> usize {
        (layer * self.rings + ring) * self.columns + column
    }

    /// Number of points with a return (finite range), all layers.
    pub fn valid_points(&self) -> usize {
        self.range.iter().filter(|r| r.is_finite()).count()
    }

    /// Recompute x/y/z of every point from range, column azimuth and ring elevation
    /// (x = r cos el cos az, y = r cos el sin az, z = r sin el). Points without a return get NaN.
    pub fn compute_xyz(&mut self) {
        let (rings, cols) = (self.rings, self.columns);
        for k in 0..self.returns {
            for r in 0..rings {
                let el = (self.elevation_deg[r] as f64).to_radians();
                let (se, ce) = el.sin_cos();
                for c in 0..cols {
                    let az = (self.azimuth_deg[c] as f64).to_radians();
                    let (sa, ca) = az.sin_cos();
                    let i = (k * rings + r) * cols + c;
                    let d = self.range[i] as f64;
                    self.x[i] = (d * ce * ca) as f32;
                    self.y[i] = (d * ce * sa) as f32;
                    self.z[i] = (d * se) as f32;
                }
            }
        }
    }

    /// Check every invariant: array lengths, `returns` in 1..=2, finite azimuths and elevations,
    /// elevations ascending, ranges NaN/±Inf or ≥ 0.
    pub fn validate(&self) -> Result<()> {
        if self.rings == 0 {
            return Err(Error::input("rings", "at least 1", self.rings));
        }
        if !(1..=2).contains(&self.returns) {
            return Err(Error::input("returns", "1 or 2", self.returns));
        }
        let n = self.returns * self.layer_len();
        let shape = || {
            format!(
                "{}×{}×{} = {n} values (returns × rings × columns)",
                self.returns, self.rings, self.columns
            )
        };
        for (name, len) in [
            ("range", self.range.len()),
            ("intensity", self.intensity.len()),
            ("x", self.x.len()),
            ("y", self.y.len()),
            ("z", self.z.len()),
            ("time_offset", self.time_offset.len()),
            ("return_type", self.return_type.len()),
        ] {
            if len != n {
                return Err(Error::input(name, shape(), format!("{len} values")));
            }
        }
        if self.azimuth_deg.len() != self.columns {
            return Err(Error::input(
                "azimuth_deg",
                format!("{} values (one per column)", self.columns),
                self.azimuth_deg.len(),
            ));
        }
        if self.elevation_deg.len() != self.rings {
            return Err(Error::input(
                "elevation_deg",
                format!("{} values (one per ring)", self.rings),
                self.elevation_deg.len(),
            ));
        }
        if !all_finite(&self.azimuth_deg) {
            let c = self.azimuth_deg.iter().position(|a| !a.is_finite()).unwrap_or(0);
            return Err(Error::input(&format!("azimuth_deg[{c}]"), "a finite angle", self.azimuth_deg[c]));
        }
        for (r, w) in self.elevation_deg.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] <= w[1]) {
                return Err(Error::input(
                    "elevation_deg",
                    "finite values ascending from ring 0 (lowest) upwards",
                    format!("{} at ring {r} then {} at ring {}", w[0], w[1], r + 1),
                ));
            }
        }
        if self.rings == 1 && !self.elevation_deg[0].is_finite() {
            return Err(Error::input("elevation_deg[0]", "a finite angle", self.elevation_deg[0]));
        }
        if let Some(r) = self.elevation_deg.iter().position(|e| !(-90.0..=90.0).contains(e)) {
            return Err(Error::input(
                &format!("elevation_deg[{r}]"),
                "an angle in [-90, 90] degrees",
                self.elevation_deg[r],
            ));
        }
        // (tested without a branch per value, the first negative one found after)
        if let Some(i) = any_negative(&self.range).then(|| self.range.iter().position(|&r| r < 0.0)).flatten()
        {
            return Err(Error::input(
                &format!("range (flat index {i})"),
                "≥ 0 m, NaN or ±Inf",
                self.range[i],
            ));
        }
        Ok(())
    }
}

built_for_the_cpu! {
    /// Whether a value is below 0 (NaN is not).
    fn any_negative(v: &[f32]) -> bool => any_negative_body
}

/// (whole chunks without a branch per value: the loop vectorises)
#[inline(always)]
fn any_negative_body(v: &[f32]) -> bool {
    v.chunks(256).any(|ch| ch.iter().fold(false, |a, &r| a | (r < 0.0)))
}

/// Whether every value is finite (without a branch per value).
fn all_finite(v: &[f32]) -> bool {
    v.iter().fold(true, |a, r| a & r.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xyz_of_axis_points() {
        let f =
            Frame::from_ranges(vec![2.0, 3.0, f32::NAN, 1.0], vec![0.0, 90.0], vec![-30.0, 90.0]).unwrap();
        // ring 0, az 0: x = 2 cos(-30°), z = 2 sin(-30°) = -1
        assert!((f.x[0] - 2.0 * 30f32.to_radians().cos()).abs() < 1e-6);
        assert!((f.z[0] + 1.0).abs() < 1e-6);
        // ring 0, az 90: y = 3 cos 30°
        assert!((f.y[1] - 3.0 * 30f32.to_radians().cos()).abs() < 1e-6);
        assert!(f.x[2].is_nan());
        // ring 1 (straight up)
        assert!((f.z[3] - 1.0).abs() < 1e-6 && f.x[3].abs() < 1e-6);
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(matches!(Frame::from_ranges(vec![1.0; 3], vec![0.0; 2], vec![0.0; 2]), Err(Error::Input(_))));
        assert!(Frame::new(0, 10, 1).is_err());
        assert!(Frame::new(1, 10, 3).is_err());
        let e = Frame::from_ranges(vec![1.0; 4], vec![0.0; 2], vec![5.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("elevation_deg"));
        // above the zenith is no elevation (a table in the wrong unit, say)
        let e = Frame::from_ranges(vec![1.0; 4], vec![0.0; 2], vec![5.0, 1000.0]).unwrap_err();
        assert!(e.to_string().contains("elevation_deg[1]"), "{e}");
        assert!(Frame::from_ranges(vec![1.0; 4], vec![0.0; 2], vec![-90.0, 90.0]).is_ok());
        let e = Frame::from_ranges(vec![-1.0; 2], vec![0.0; 2], vec![1.0]).unwrap_err();
        assert!(e.to_string().contains("range"));
    }
}
