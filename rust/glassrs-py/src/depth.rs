//! Bindings: depth (repair inside glass masks, depth image → planar scan, map supplementation).

use glassrs_core::depth::{self, CameraModel, PlanarScan, RepairParams, ScanParams};
use glassrs_core::maps::supplement::{self, SupplementParams};
use numpy::ndarray::Array1;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::unsigned;
use pyo3::types::PyDict;

use crate::errors::{input_error, IntoPyResult};
use crate::frame::pose_from_py;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(depth_repair, m)?)?;
    m.add_function(wrap_pyfunction!(depth_to_scan, m)?)?;
    m.add_function(wrap_pyfunction!(map_supplement, m)?)?;
    Ok(())
}

fn shape2(s: &[usize], name: &str) -> PyResult<(usize, usize)> {
    if s.len() != 2 {
        return Err(input_error(name, "a 2-D array (height, width)", format!("shape {s:?}")));
    }
    Ok((s[0], s[1]))
}

/// A C-contiguous (copied when not) read-only view of a 2-D array.
fn contiguous<'py, T: numpy::Element>(a: &Bound<'py, PyArray2<T>>) -> PyResult<PyReadonlyArray2<'py, T>> {
    if a.is_c_contiguous() {
        Ok(a.readonly())
    } else {
        let c = a.py().import("numpy")?.call_method1("ascontiguousarray", (a,))?;
        Ok(c.cast_into::<PyArray2<T>>()?.readonly())
    }
}

fn mask_of<'py>(
    mask: Option<&Bound<'py, PyAny>>,
    h: usize,
    w: usize,
) -> PyResult<Option<PyReadonlyArray2<'py, u8>>> {
    let Some(m) = mask else { return Ok(None) };
    let a = m
        .cast::<PyArray2<u8>>()
        .map_err(|_| input_error("mask", "a 2-D uint8 array (non-zero = glass)", "another type or shape"))?;
    if a.shape() != [h, w] {
        return Err(input_error("mask", format!("the depth's shape ({h}, {w})"), format!("{:?}", a.shape())));
    }
    Ok(Some(contiguous(a)?))
}

fn stats_dict<'py>(py: Python<'py>, s: depth::RepairStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("median_filled", s.median_filled)?;
    d.set_item("void_pixels", s.void_pixels)?;
    d.set_item("void_filled", s.void_filled)?;
    Ok(d)
}

/// Repair a uint16 or float32 depth image inside a glass mask; returns (repaired, stats).
#[pyfunction]
#[pyo3(signature = (depth, mask=None, *, median_max_hole_px=64, replace_glass_depth=true, mask_margin_px=0, max_search_px=0, idw_power=0.0))]
#[allow(clippy::too_many_arguments)]
fn depth_repair<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    mask: Option<&Bound<'py, PyAny>>,
    median_max_hole_px: i128,
    replace_glass_depth: bool,
    mask_margin_px: i128,
    max_search_px: i128,
    idw_power: f32,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let median_max_hole_px: usize = unsigned("median_max_hole_px", median_max_hole_px)?;
    let mask_margin_px: usize = unsigned("mask_margin_px", mask_margin_px)?;
    let max_search_px: usize = unsigned("max_search_px", max_search_px)?;
    if !(idw_power.is_finite() && idw_power >= 0.0) {
        return Err(input_error("idw_power", "a finite value ≥ 0 (0 = Eq. 4)", idw_power));
    }
    let p =
        RepairParams { median_max_hole_px, replace_glass_depth, mask_margin_px, max_search_px, idw_power };
    macro_rules! run {
        ($a:expr, $t:ty) => {{
            let d = contiguous($a)?;
            let (h, w) = shape2(d.shape(), "depth")?;
            let m = mask_of(mask, h, w)?;
            // SAFETY: `repair` writes every element before the array is returned.
            let out = unsafe { PyArray2::<$t>::new(py, [h, w], false) };
            let st = {
                // SAFETY: the array was just created here, is C-contiguous and not shared.
                let o = unsafe { out.as_slice_mut() }.map_err(|e| input_error("out", "contiguous", e))?;
                let ds = d.as_slice().map_err(|e| input_error("depth", "contiguous", e))?;
                let ms: &[u8] = match &m {
                    Some(m) => m.as_slice().map_err(|e| input_error("mask", "contiguous", e))?,
                    None => &[],
                };
                py.detach(|| depth::repair(ds, ms, w, h, &p, o)).py_err()?
            };
            Ok((out.into_any(), stats_dict(py, st)?))
        }};
    }
    if let Ok(a) = depth.cast::<PyArray2<u16>>() {
        run!(a, u16)
    } else if let Ok(a) = depth.cast::<PyArray2<f32>>() {
        run!(a, f32)
    } else {
        Err(input_error("depth", "a 2-D uint16 or float32 array", type_desc(depth)))
    }
}

fn type_desc(o: &Bound<'_, PyAny>) -> String {
    match (o.getattr("dtype"), o.getattr("shape")) {
        (Ok(d), Ok(s)) => format!("dtype {d}, shape {s}"),
        _ => o.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into()),
    }
}

/// Reduce a depth image to a planar scan; returns a dict (origin, angle_min, angle_increment, ranges).
#[pyfunction]
#[pyo3(signature = (depth, intrinsics, pose, *, z_min, z_max, range_max, depth_scale, range_min=0.0, angle_min=None, angle_max=None, angle_increment=None))]
#[allow(clippy::too_many_arguments)]
fn depth_to_scan<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    intrinsics: (f64, f64, f64, f64),
    pose: &Bound<'py, PyAny>,
    z_min: f64,
    z_max: f64,
    range_max: f64,
    depth_scale: f64,
    range_min: f64,
    angle_min: Option<f64>,
    angle_max: Option<f64>,
    angle_increment: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let pose = pose_from_py(pose)?;
    let (fx, fy, cx, cy) = intrinsics;
    macro_rules! run {
        ($a:expr) => {{
            let d = contiguous($a)?;
            let (h, w) = shape2(d.shape(), "depth")?;
            let cam = CameraModel { width: w, height: h, fx, fy, cx, cy, pose };
            cam.validate().py_err()?;
            let mut p = ScanParams::for_camera(&cam, z_min, z_max, range_max, depth_scale);
            p.range_min = range_min;
            if let Some(a) = angle_min {
                p.angle_min = a;
            }
            if let Some(a) = angle_max {
                p.angle_max = a;
            }
            if let Some(a) = angle_increment {
                p.angle_increment = a;
            }
            let ds = d.as_slice().map_err(|e| input_error("depth", "contiguous", e))?;
            py.detach(|| depth::depth_to_scan(ds, &cam, &p)).py_err()?
        }};
    }
    let s: PlanarScan = if let Ok(a) = depth.cast::<PyArray2<u16>>() {
        run!(a)
    } else if let Ok(a) = depth.cast::<PyArray2<f32>>() {
        run!(a)
    } else {
        return Err(input_error("depth", "a 2-D uint16 or float32 array", type_desc(depth)));
    };
    let out = PyDict::new(py);
    out.set_item("origin", (s.origin_x, s.origin_y))?;
    out.set_item("angle_min", s.angle_min)?;
    out.set_item("angle_increment", s.angle_increment)?;
    out.set_item("ranges", PyArray1::from_owned_array(py, Array1::from(s.ranges)))?;
    Ok(out)
}

/// Add a planar scan's obstacles to an int8 map in place; returns the counts.
#[pyfunction]
#[pyo3(signature = (cells, resolution, origin, scan_origin, angle_min, angle_increment, ranges, *, epsilon_m=0.1, rho=0.5, max_range_m=4.0, occupied_value=100))]
#[allow(clippy::too_many_arguments)]
fn map_supplement<'py>(
    py: Python<'py>,
    cells: &Bound<'py, PyAny>,
    resolution: f64,
    origin: (f64, f64),
    scan_origin: (f64, f64),
    angle_min: f64,
    angle_increment: f64,
    ranges: &Bound<'py, PyAny>,
    epsilon_m: f64,
    rho: f64,
    max_range_m: f64,
    occupied_value: i128,
) -> PyResult<Bound<'py, PyDict>> {
    let occupied_value = i8::try_from(occupied_value)
        .map_err(|_| input_error("occupied_value", "an OccupancyGrid value in -128..=127", occupied_value))?;
    let a = cells
        .cast::<PyArray2<i8>>()
        .map_err(|_| input_error("cells", "a 2-D int8 array (ROS OccupancyGrid values)", type_desc(cells)))?;
    if !a.is_c_contiguous() {
        return Err(input_error("cells", "a C-contiguous array (it is updated in place)", "a strided view"));
    }
    let (h, w) = shape2(a.shape(), "cells")?;
    let r = crate::convert::array_of::<f32>(ranges, "ranges", "float32")?;
    if r.ndim() != 1 {
        return Err(input_error("ranges", "a 1-D array", format!("shape {:?}", r.shape())));
    }
    let scan = PlanarScan {
        origin_x: scan_origin.0,
        origin_y: scan_origin.1,
        angle_min,
        angle_increment,
        ranges: crate::convert::to_vec(&r.as_array()),
    };
    let p = SupplementParams { epsilon_m, rho, max_range_m, occupied_value };
    // (a read-only array, e.g. one numpy made from bytes, cannot be updated in place)
    let mut rw = a
        .try_readwrite()
        .map_err(|e| input_error("cells", "a writeable array (it is updated in place)", e))?;
    let c = rw.as_slice_mut().map_err(|e| input_error("cells", "contiguous", e))?;
    let st =
        py.detach(|| supplement::supplement(c, w, h, resolution, origin.0, origin.1, &scan, &p)).py_err()?;
    let d = PyDict::new(py);
    d.set_item("readings", st.readings)?;
    d.set_item("camera_nearer", st.camera_nearer)?;
    d.set_item("lidar_nearer", st.lidar_nearer)?;
    d.set_item("fused", st.fused)?;
    d.set_item("cells_added", st.cells_added)?;
    Ok(d)
}
