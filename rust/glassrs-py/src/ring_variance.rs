//! Bindings: ring_variance (the ring-variance glass filter and its calibration).

use glassrs_core::detect::ring_variance::{self as ring_variance, Config, Output};
use glassrs_core::frame::Frame;
use glassrs_core::kernels::rolling::Edge;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{dict_of, grid, with_overrides};
use crate::errors::IntoPyResult;
use crate::frame::{frames_of, labels_of, PyFrame};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ring_variance_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(ring_variance_detect, m)?)?;
    m.add_function(wrap_pyfunction!(ring_variance_detect_many, m)?)?;
    m.add_function(wrap_pyfunction!(ring_variance_calibrate, m)?)?;
    Ok(())
}

fn config_from(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<Config> {
    let c: Config = with_overrides(py, &Config::default(), config.map(|d| d.as_any()), "config")?;
    c.validate().py_err()?;
    Ok(c)
}

/// The filter's default parameters as a dict.
#[pyfunction]
fn ring_variance_defaults(py: Python<'_>) -> PyResult<Py<PyAny>> {
    dict_of(py, &Config::default())
}

fn detection_to_dict(py: Python<'_>, mut d: Output) -> PyResult<Bound<'_, PyDict>> {
    let (r, c) = (d.detection.rings, d.detection.columns);
    let sigma = std::mem::take(&mut d.sigma);
    let spans_of = std::mem::take(&mut d.spans);
    let (edge, used_intensity) = (d.edge, d.used_intensity);
    let out = crate::detect::detection_dict(py, d.detection)?;
    out.set_item("sigma_m", grid(py, sigma, r, c)?)?;
    let spans = PyDict::new(py);
    let col = |f: &dyn Fn(&ring_variance::Span) -> i64| -> Vec<i64> { spans_of.iter().map(f).collect() };
    let colf = |f: &dyn Fn(&ring_variance::Span) -> f32| -> Vec<f32> { spans_of.iter().map(f).collect() };
    spans.set_item("ring", PyArray1::from_vec(py, col(&|s| s.ring as i64)))?;
    spans.set_item("first_column", PyArray1::from_vec(py, col(&|s| s.first_column as i64)))?;
    spans.set_item("last_column", PyArray1::from_vec(py, col(&|s| s.last_column as i64)))?;
    spans.set_item("points", PyArray1::from_vec(py, col(&|s| s.points as i64)))?;
    spans.set_item("d1_m", PyArray1::from_vec(py, colf(&|s| s.d1_m)))?;
    spans.set_item("d2_m", PyArray1::from_vec(py, colf(&|s| s.d2_m)))?;
    spans.set_item("width_m", PyArray1::from_vec(py, colf(&|s| s.width_m)))?;
    spans.set_item("candidate_fraction", PyArray1::from_vec(py, colf(&|s| s.candidate_fraction)))?;
    out.set_item("spans", spans)?;
    out.set_item("edge", if edge == Edge::Wrap { "wrap" } else { "truncate" })?;
    out.set_item("used_intensity", used_intensity)?;
    Ok(out)
}

/// Run the filter on one frame; returns a dict of (rings, columns) arrays and the spans.
#[pyfunction]
#[pyo3(signature = (frame, config=None))]
fn ring_variance_detect<'py>(
    py: Python<'py>,
    frame: &Bound<'py, PyFrame>,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_from(py, config)?;
    let f: &Frame = &frame.get().inner;
    let d = py.detach(|| ring_variance::detect(f, &cfg)).py_err()?;
    detection_to_dict(py, d)
}

/// Run the filter on many frames in parallel; returns one dict per frame.
#[pyfunction]
#[pyo3(signature = (frames, config=None))]
fn ring_variance_detect_many<'py>(
    py: Python<'py>,
    frames: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let cfg = config_from(py, config)?;
    let held = frames_of(frames)?;
    let refs: Vec<&Frame> = held.iter().map(|f| &f.get().inner).collect();
    let dets = py.detach(|| ring_variance::detect_many(&refs, &cfg)).py_err()?;
    let list = PyList::empty(py);
    for d in dets {
        list.append(detection_to_dict(py, d)?)?;
    }
    Ok(list)
}

/// Calibrate the σ threshold (Eq. 1–3) from frames and their (rings, columns) label arrays.
#[pyfunction]
#[pyo3(signature = (frames, labels, config=None))]
fn ring_variance_calibrate<'py>(
    py: Python<'py>,
    frames: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_from(py, config)?;
    let held = frames_of(frames)?;
    let labs = labels_of(labels)?;
    let refs: Vec<&Frame> = held.iter().map(|f| &f.get().inner).collect();
    let lrefs: Vec<&[u8]> = labs.iter().map(|v| v.as_slice()).collect();
    let c = py.detach(|| ring_variance::calibrate(&refs, &lrefs, &cfg)).py_err()?;
    let d = PyDict::new(py);
    d.set_item("sigma_glass_m", c.sigma_glass_m)?;
    d.set_item("sigma_object_m", c.sigma_object_m)?;
    d.set_item("threshold_m", c.threshold_m)?;
    d.set_item("glass_points", c.glass_points)?;
    d.set_item("object_points", c.object_points)?;
    Ok(d)
}
