//! Bindings: grid (the log-odds occupancy grid).

use std::path::PathBuf;

use glassrs_core::maps::grid::OccupancyGrid;
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{array_of, to_vec};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::pose_from_py;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOccupancyGrid>()?;
    Ok(())
}

/// A 2-D log-odds occupancy grid (row 0 = lowest y); see glassrs.maps.
#[pyclass(name = "OccupancyGrid", module = "glassrs._core")]
pub struct PyOccupancyGrid {
    inner: OccupancyGrid,
}

#[pymethods]
impl PyOccupancyGrid {
    #[new]
    #[pyo3(signature = (resolution, origin, width, height, *, l_occ=0.85, l_free=-0.4, l_min=-5.0, l_max=5.0))]
    #[allow(clippy::too_many_arguments)]
    fn py_new(
        resolution: f64,
        origin: (f64, f64),
        width: usize,
        height: usize,
        l_occ: f32,
        l_free: f32,
        l_min: f32,
        l_max: f32,
    ) -> PyResult<Self> {
        let mut g = OccupancyGrid::new(resolution, origin.0, origin.1, width, height).py_err()?;
        if !(l_occ > 0.0 && l_free < 0.0 && l_min < 0.0 && l_max > 0.0) {
            return Err(input_error(
                "l_occ, l_free, l_min, l_max",
                "l_occ > 0, l_free < 0, l_min < 0 < l_max",
                format!("{l_occ}, {l_free}, {l_min}, {l_max}"),
            ));
        }
        (g.l_occ, g.l_free, g.l_min, g.l_max) = (l_occ, l_free, l_min, l_max);
        Ok(PyOccupancyGrid { inner: g })
    }

    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.resolution
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        (self.inner.origin_x, self.inner.origin_y)
    }
    /// (height, width) = (rows along y, columns along x).
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.height, self.inner.width)
    }

    /// Log-odds per cell, float32 (height, width), row 0 = lowest y (a copy).
    #[getter]
    fn log_odds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let g = &self.inner;
        let a = Array2::from_shape_vec((g.height, g.width), g.log_odds.clone())
            .map_err(|e| input_error("grid", "consistent", e))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// Occupancy probability per cell, float32 (height, width), row 0 = lowest y.
    fn probability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let g = &self.inner;
        let a = Array2::from_shape_vec((g.height, g.width), g.probability())
            .map_err(|e| input_error("grid", "consistent", e))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// (row, column) of a world point, or None outside.
    fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        self.inner.cell(x, y)
    }

    /// Cast rays from the pose's position to each point (sensor-frame x, y, z arrays of one shape,
    /// non-finite skipped) whose world z is in [z_min, z_max]; returns the number of rays.
    #[pyo3(signature = (x, y, z, pose, *, z_min=-1e9, z_max=1e9, max_range=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn integrate(
        &mut self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        z: &Bound<'_, PyAny>,
        pose: &Bound<'_, PyAny>,
        z_min: f64,
        z_max: f64,
        max_range: f64,
    ) -> PyResult<usize> {
        let pose = pose_from_py(pose)?;
        let xa = array_of::<f32>(x, "x", "float32")?;
        let ya = array_of::<f32>(y, "y", "float32")?;
        let za = array_of::<f32>(z, "z", "float32")?;
        if xa.shape() != ya.shape() || xa.shape() != za.shape() {
            return Err(input_error(
                "x, y, z",
                "arrays of one shape",
                format!("{:?}, {:?}, {:?}", xa.shape(), ya.shape(), za.shape()),
            ));
        }
        let (xv, yv, zv) = (to_vec(&xa.as_array()), to_vec(&ya.as_array()), to_vec(&za.as_array()));
        let g = &mut self.inner;
        py.detach(|| g.integrate(&xv, &yv, &zv, &pose, z_min, z_max, max_range)).py_err()
    }

    /// Trinary map_server image, uint8 (height, width), first row = top: 0 occupied, 254 free,
    /// 205 unknown.
    #[pyo3(signature = (occupied_thresh=0.65, free_thresh=0.25))]
    fn trinary_image<'py>(
        &self,
        py: Python<'py>,
        occupied_thresh: f64,
        free_thresh: f64,
    ) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let g = &self.inner;
        let a = Array2::from_shape_vec((g.height, g.width), g.trinary_image(occupied_thresh, free_thresh))
            .map_err(|e| input_error("grid", "consistent", e))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// Write `<stem>.pgm` and `<stem>.yaml` in the ROS map_server format.
    #[pyo3(signature = (stem, occupied_thresh=0.65, free_thresh=0.25))]
    fn save(&self, stem: PathBuf, occupied_thresh: f64, free_thresh: f64) -> PyResult<()> {
        self.inner.save_map_server(&stem, occupied_thresh, free_thresh).py_err()
    }

    fn __repr__(&self) -> String {
        let g = &self.inner;
        format!(
            "OccupancyGrid(resolution={}, origin=({}, {}), width={}, height={})",
            g.resolution, g.origin_x, g.origin_y, g.width, g.height
        )
    }
}
