//! Bindings: maps (the log-odds occupancy grid, ray casting, map_server pixels, normals).

use std::path::PathBuf;

use glassrs_core::maps::grid::OccupancyGrid;
use glassrs_core::maps::map_server::{self, MapMode, Pgm, Thresholds};
use glassrs_core::maps::normals;
use glassrs_core::maps::raycast::RayCaster;
use numpy::ndarray::{Array2, Array3};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{array_of, expect_ndim, to_vec, unsigned};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::pose_from_py;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOccupancyGrid>()?;
    m.add_class::<PyRayCaster>()?;
    m.add_function(wrap_pyfunction!(read_pgm, m)?)?;
    m.add_function(wrap_pyfunction!(write_pgm, m)?)?;
    m.add_function(wrap_pyfunction!(pgm_to_occupancy, m)?)?;
    m.add_function(wrap_pyfunction!(occupancy_to_pgm, m)?)?;
    m.add_function(wrap_pyfunction!(costmap_values, m)?)?;
    m.add_function(wrap_pyfunction!(cell_normals, m)?)?;
    Ok(())
}

/// A 2-D array argument as (rows, columns, row-major values).
fn grid_arg<T: numpy::Element + Copy>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    dtype: &str,
) -> PyResult<(usize, usize, Vec<T>)> {
    let a = array_of::<T>(obj, name, dtype)?;
    expect_ndim(&a, name, &[2])?;
    let (h, w) = (a.shape()[0], a.shape()[1]);
    Ok((h, w, to_vec(&a.as_array())))
}

fn thresholds(mode: &str, negate: bool, occupied_thresh: f64, free_thresh: f64) -> PyResult<Thresholds> {
    let t = Thresholds { mode: MapMode::parse(mode).py_err()?, negate, occupied_thresh, free_thresh };
    t.check().py_err()?;
    Ok(t)
}

/// Read a PGM (P5 or P2, 8 or 16 bit): (pixels uint16 (H, W), first row = top, maxval).
#[pyfunction]
fn read_pgm<'py>(py: Python<'py>, path: PathBuf) -> PyResult<(Bound<'py, PyArray2<u16>>, u16)> {
    let p = py.detach(|| map_server::read_pgm(&path)).py_err()?;
    let a = Array2::from_shape_vec((p.height, p.width), p.pixels)
        .map_err(|e| input_error("pgm", "consistent", e))?;
    Ok((PyArray2::from_owned_array(py, a), p.maxval))
}

/// Write an 8-bit binary PGM from uint8 (H, W), first row = top.
#[pyfunction]
fn write_pgm(path: PathBuf, pixels: &Bound<'_, PyAny>) -> PyResult<()> {
    let (h, w, v) = grid_arg::<u8>(pixels, "pixels", "uint8")?;
    let bytes = map_server::encode_pgm(&v, w, h).py_err()?;
    std::fs::write(&path, bytes)
        .map_err(|e| crate::errors::to_py(glassrs_core::Error::io(format!("writing {}", path.display()), e)))
}

/// OccupancyGrid values int8 (H, W), row 0 = bottom, of image pixels (row 0 = top).
#[pyfunction]
#[pyo3(signature = (pixels, maxval=255, *, mode="trinary", negate=false, occupied_thresh=0.65, free_thresh=0.196))]
fn pgm_to_occupancy<'py>(
    py: Python<'py>,
    pixels: &Bound<'_, PyAny>,
    maxval: i128,
    mode: &str,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
) -> PyResult<Bound<'py, PyArray2<i8>>> {
    let maxval: u16 = unsigned("maxval", maxval)?;
    let t = thresholds(mode, negate, occupied_thresh, free_thresh)?;
    let (h, w, v) = grid_arg::<u16>(pixels, "pixels", "uint16")?;
    if maxval == 0 {
        return Err(input_error("maxval", "1 … 65535", maxval));
    }
    if let Some(x) = v.iter().find(|&&x| x > maxval) {
        return Err(input_error("pixels", format!("values ≤ maxval = {maxval}"), x));
    }
    let img = Pgm { width: w, height: h, maxval, pixels: v };
    let d = py.detach(|| map_server::image_to_occupancy(&img, &t)).py_err()?;
    Ok(PyArray2::from_owned_array(
        py,
        Array2::from_shape_vec((h, w), d).map_err(|e| input_error("grid", "consistent", e))?,
    ))
}

/// Image pixels uint8 (H, W), row 0 = top, of OccupancyGrid values (row 0 = bottom), as map_saver
/// writes them.
#[pyfunction]
#[pyo3(signature = (data, *, mode="trinary", negate=false, occupied_thresh=0.65, free_thresh=0.196))]
fn occupancy_to_pgm<'py>(
    py: Python<'py>,
    data: &Bound<'_, PyAny>,
    mode: &str,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let t = thresholds(mode, negate, occupied_thresh, free_thresh)?;
    let (h, w, v) = grid_arg::<i8>(data, "data", "int8")?;
    let img = map_server::occupancy_to_image(&v, w, h, &t).py_err()?;
    Ok(PyArray2::from_owned_array(
        py,
        Array2::from_shape_vec((h, w), img).map_err(|e| input_error("grid", "consistent", e))?,
    ))
}

/// nav2 costmap values uint8 of OccupancyGrid values (255 unknown, 254 lethal, 0 free).
#[pyfunction]
#[pyo3(signature = (data, *, lethal_threshold=100, trinary=false))]
fn costmap_values<'py>(
    py: Python<'py>,
    data: &Bound<'_, PyAny>,
    lethal_threshold: i128,
    trinary: bool,
) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let lethal_threshold = i8::try_from(lethal_threshold).map_err(|_| {
        input_error("lethal_threshold", "an OccupancyGrid value in -128..=127", lethal_threshold)
    })?;
    let (h, w, v) = grid_arg::<i8>(data, "data", "int8")?;
    let c = map_server::costmap_values(&v, lethal_threshold, trinary).py_err()?;
    Ok(PyArray2::from_owned_array(
        py,
        Array2::from_shape_vec((h, w), c).map_err(|e| input_error("grid", "consistent", e))?,
    ))
}

/// Unit normals float32 (H, W, 2) of the occupied cells (NaN elsewhere), oriented towards the
/// free cells around them.
#[pyfunction]
#[pyo3(signature = (occupied, free, radius=3))]
fn cell_normals<'py>(
    py: Python<'py>,
    occupied: &Bound<'_, PyAny>,
    free: &Bound<'_, PyAny>,
    radius: i128,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let radius: usize = unsigned("radius", radius)?;
    let (h, w, o) = grid_arg::<bool>(occupied, "occupied", "bool")?;
    let (h2, w2, f) = grid_arg::<bool>(free, "free", "bool")?;
    if (h, w) != (h2, w2) {
        return Err(input_error("free", format!("shape ({h}, {w}) as occupied"), format!("({h2}, {w2})")));
    }
    let n = py.detach(|| normals::cell_normals(&o, &f, w, h, radius)).py_err()?;
    let flat: Vec<f32> = n.into_iter().flatten().collect();
    Ok(PyArray3::from_owned_array(
        py,
        Array3::from_shape_vec((h, w, 2), flat).map_err(|e| input_error("grid", "consistent", e))?,
    ))
}

/// Poses (P, 3) as x, y, yaw rows.
pub fn poses_arg(poses: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let p = array_of::<f64>(poses, "poses", "float64")?;
    let ok = (p.ndim() == 2 && p.shape()[1] == 3) || (p.ndim() == 1 && p.shape()[0] == 3);
    if !ok {
        return Err(input_error("poses", "shape (P, 3) (x, y, yaw) or (3,)", format!("{:?}", p.shape())));
    }
    let v = to_vec(&p.as_array());
    Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Exact expected-range ray casting on an occupancy grid (see glassrs.maps.OccupancyMap.raycast).
#[pyclass(name = "RayCaster", module = "glassrs._core", frozen)]
pub struct PyRayCaster {
    pub inner: RayCaster,
}

#[pymethods]
impl PyRayCaster {
    /// `occupied` bool (H, W), row 0 = lowest y; `origin` = (x, y, yaw) of cell (0, 0)'s
    /// lower-left corner.
    #[new]
    fn py_new(
        py: Python<'_>,
        occupied: &Bound<'_, PyAny>,
        resolution: f64,
        origin: (f64, f64, f64),
    ) -> PyResult<Self> {
        let (h, w, o) = grid_arg::<bool>(occupied, "occupied", "bool")?;
        if h == 0 || w == 0 {
            return Err(input_error("occupied", "a grid of at least 1×1 cells", format!("shape ({h}, {w})")));
        }
        let inner =
            py.detach(|| RayCaster::new(&o, w, h, resolution, [origin.0, origin.1, origin.2])).py_err()?;
        Ok(PyRayCaster { inner })
    }

    /// Ranges float32 (P, B): beams at `angles` (B,) rad relative to each pose's yaw, from poses
    /// (P, 3) x, y, yaw; `max_range` where nothing is hit.
    fn cast<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'_, PyAny>,
        angles: &Bound<'_, PyAny>,
        max_range: f64,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let p = poses_arg(poses)?;
        let a = array_of::<f64>(angles, "angles", "float64")?;
        expect_ndim(&a, "angles", &[1])?;
        let av = to_vec(&a.as_array());
        let rc = &self.inner;
        let out = py.detach(|| rc.cast_many(&p, &av, max_range)).py_err()?;
        Ok(PyArray2::from_owned_array(
            py,
            Array2::from_shape_vec((p.len(), av.len()), out)
                .map_err(|e| input_error("ranges", "consistent", e))?,
        ))
    }

    /// Chebyshev clearance uint16 (H, W) in cells (0 = occupied).
    fn clearance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u16>>> {
        let rc = &self.inner;
        let v: Vec<u16> =
            (0..rc.height).flat_map(|i| (0..rc.width).map(move |j| rc.clearance(i, j))).collect();
        Ok(PyArray2::from_owned_array(
            py,
            Array2::from_shape_vec((rc.height, rc.width), v)
                .map_err(|e| input_error("grid", "consistent", e))?,
        ))
    }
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
        width: i128,
        height: i128,
        l_occ: f32,
        l_free: f32,
        l_min: f32,
        l_max: f32,
    ) -> PyResult<Self> {
        let width: usize = unsigned("width", width)?;
        let height: usize = unsigned("height", height)?;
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

    /// Integrate one 2-D scan from `pose` (x, y, yaw): NaN = no information, ≥ max_range clears
    /// up to max_range without marking; returns the number of rays.
    #[pyo3(signature = (ranges, angle_min, angle_increment, pose, *, range_min=0.0, max_range=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn integrate_scan(
        &mut self,
        py: Python<'_>,
        ranges: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        pose: (f64, f64, f64),
        range_min: f64,
        max_range: f64,
    ) -> PyResult<usize> {
        let r = array_of::<f32>(ranges, "ranges", "float32")?;
        expect_ndim(&r, "ranges", &[1])?;
        let rv = to_vec(&r.as_array());
        let g = &mut self.inner;
        py.detach(|| {
            g.integrate_scan(&rv, angle_min, angle_increment, [pose.0, pose.1, pose.2], range_min, max_range)
        })
        .py_err()
    }

    /// Integrate a (rings, columns) frame reduced to a planar scan: per column the in-band point
    /// nearest in x–y casts the one ray; returns the number of rays.
    #[pyo3(signature = (x, y, z, pose, *, z_min=-1e9, z_max=1e9, max_range=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn integrate_planar(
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
        expect_ndim(&xa, "x", &[2])?;
        if xa.shape() != ya.shape() || xa.shape() != za.shape() {
            return Err(input_error(
                "x, y, z",
                "arrays of one shape (rings, columns)",
                format!("{:?}, {:?}, {:?}", xa.shape(), ya.shape(), za.shape()),
            ));
        }
        let cols = xa.shape()[1];
        let (xv, yv, zv) = (xa.as_slice().ok(), ya.as_slice().ok(), za.as_slice().ok());
        let g = &mut self.inner;
        match (xv, yv, zv) {
            (Some(xs), Some(ys), Some(zs)) => {
                py.detach(|| g.integrate_planar(xs, ys, zs, cols, &pose, z_min, z_max, max_range)).py_err()
            }
            _ => {
                let (xs, ys, zs) = (to_vec(&xa.as_array()), to_vec(&ya.as_array()), to_vec(&za.as_array()));
                py.detach(|| g.integrate_planar(&xs, &ys, &zs, cols, &pose, z_min, z_max, max_range)).py_err()
            }
        }
    }

    /// OccupancyGrid values int8 (height, width), row 0 = lowest y: −1 untouched, else 100·p.
    fn occupancy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let g = &self.inner;
        let a = Array2::from_shape_vec((g.height, g.width), g.occupancy_values())
            .map_err(|e| input_error("grid", "consistent", e))?;
        Ok(PyArray2::from_owned_array(py, a))
    }

    /// Cells (N, 2) int64 as (row, column) crossed by the segment (x0, y0) → (x1, y1), in order,
    /// the end cell last.
    fn traverse<'py>(
        &self,
        py: Python<'py>,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
    ) -> Bound<'py, PyArray2<i64>> {
        let mut v: Vec<i64> = Vec::new();
        self.inner.traverse(x0, y0, x1, y1, |i, j, _| {
            v.push(i as i64);
            v.push(j as i64);
        });
        let n = v.len() / 2;
        PyArray1::from_vec(py, v).reshape([n, 2]).expect("n×2 values")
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
