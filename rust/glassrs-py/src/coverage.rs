//! Bindings: coverage (bow-type coverage paths and the map metrics).

use glassrs_core::maps::coverage::{self, CoverageParams, MapView};
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array_of, to_vec};
use crate::errors::{input_error, IntoPyResult};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(coverage_plan, m)?)?;
    m.add_function(wrap_pyfunction!(coverage_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(coverage_reachable, m)?)?;
    Ok(())
}

fn cells_of<'py>(o: &Bound<'py, PyAny>, name: &str) -> PyResult<(Vec<i8>, usize, usize)> {
    let a: PyReadonlyArray2<'py, i8> = o
        .cast::<PyArray2<i8>>()
        .map_err(|_| {
            input_error(name, "a 2-D int8 array (ROS OccupancyGrid values)", "another type or shape")
        })?
        .readonly();
    let s = a.shape().to_vec();
    if s[0] == 0 || s[1] == 0 {
        return Err(input_error(name, "a grid of at least one cell", format!("shape {s:?}")));
    }
    Ok((to_vec(&a.as_array().into_dyn()), s[0], s[1]))
}

/// Plan a coverage path; returns a dict (path (N, 2) float64 world x, y; cells; reachable_cells).
#[pyfunction]
#[pyo3(signature = (cells, resolution, origin, *, robot_radius=0.2, lane_spacing=0.0, start=None, unknown_is_obstacle=true))]
#[allow(clippy::too_many_arguments)]
fn coverage_plan<'py>(
    py: Python<'py>,
    cells: &Bound<'py, PyAny>,
    resolution: f64,
    origin: (f64, f64),
    robot_radius: f64,
    lane_spacing: f64,
    start: Option<(f64, f64)>,
    unknown_is_obstacle: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (c, h, w) = cells_of(cells, "cells")?;
    let p = CoverageParams {
        robot_radius_m: robot_radius,
        lane_spacing_m: lane_spacing,
        start,
        unknown_is_obstacle,
    };
    let plan = py
        .detach(|| {
            let m = MapView::new(&c, w, h, resolution, origin.0, origin.1)?;
            coverage::plan(&m, &p)
        })
        .py_err()?;
    let n = plan.path.len();
    let flat: Vec<f64> = plan.path.iter().flat_map(|&(x, y)| [x, y]).collect();
    let a = Array2::from_shape_vec((n, 2), flat).map_err(|e| input_error("path", "(N, 2)", e))?;
    let d = PyDict::new(py);
    d.set_item("path", PyArray2::from_owned_array(py, a))?;
    d.set_item("cells", plan.cells)?;
    d.set_item("reachable_cells", plan.reachable_cells)?;
    Ok(d)
}

/// Score a path planned on `cells` against `truth` (same grid); returns the metrics as a dict.
#[pyfunction]
#[pyo3(signature = (path, cells, truth, resolution, origin, *, robot_radius=0.2, unknown_is_obstacle=true))]
#[allow(clippy::too_many_arguments)]
fn coverage_evaluate<'py>(
    py: Python<'py>,
    path: &Bound<'py, PyAny>,
    cells: &Bound<'py, PyAny>,
    truth: &Bound<'py, PyAny>,
    resolution: f64,
    origin: (f64, f64),
    robot_radius: f64,
    unknown_is_obstacle: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = array_of::<f64>(path, "path", "float64")?;
    if p.ndim() != 2 || p.shape()[1] != 2 {
        return Err(input_error("path", "an (N, 2) array of world x, y", format!("shape {:?}", p.shape())));
    }
    let pv = to_vec(&p.as_array());
    let pts: Vec<(f64, f64)> = pv.chunks_exact(2).map(|c| (c[0], c[1])).collect();
    let (c, h, w) = cells_of(cells, "cells")?;
    let (t, th, tw) = cells_of(truth, "truth")?;
    let m = py
        .detach(|| {
            let a = MapView::new(&c, w, h, resolution, origin.0, origin.1)?;
            let b = MapView::new(&t, tw, th, resolution, origin.0, origin.1)?;
            coverage::evaluate(&pts, &a, &b, robot_radius, unknown_is_obstacle)
        })
        .py_err()?;
    let d = PyDict::new(py);
    d.set_item("GOR", m.gor_pct)?;
    d.set_item("OPN", m.opn)?;
    d.set_item("CPL", m.cpl_m)?;
    d.set_item("WCR", m.wcr_pct)?;
    d.set_item("CP", m.cp)?;
    d.set_item("collision_m", m.collision_m)?;
    d.set_item("coverage", m.coverage_pct)?;
    d.set_item("true_reachable_cells", m.true_reachable_cells)?;
    Ok(d)
}

/// The cells the robot's centre can reach from `start` (world x, y): a (H, W) bool mask.
#[pyfunction]
#[pyo3(signature = (cells, resolution, origin, start, *, robot_radius=0.2, unknown_is_obstacle=true))]
fn coverage_reachable<'py>(
    py: Python<'py>,
    cells: &Bound<'py, PyAny>,
    resolution: f64,
    origin: (f64, f64),
    start: (f64, f64),
    robot_radius: f64,
    unknown_is_obstacle: bool,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let (c, h, w) = cells_of(cells, "cells")?;
    let mask = py
        .detach(|| {
            let m = MapView::new(&c, w, h, resolution, origin.0, origin.1)?;
            coverage::reachable(&m, start, robot_radius, unknown_is_obstacle)
        })
        .py_err()?;
    let a = Array2::from_shape_vec((h, w), mask).map_err(|e| input_error("cells", "(H, W)", e))?;
    Ok(PyArray2::from_owned_array(py, a))
}
