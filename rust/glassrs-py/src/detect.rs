//! Bindings: detect (the registry of detection methods).

use glassrs_core::detect::{self as detect, Detection, Detector, METHODS};
use glassrs_core::labels::Label;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{dict_of, from_json, grid, json_of};
use crate::errors::IntoPyResult;
use crate::frame::{pose_from_py, PyFrame};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(detect_methods, m)?)?;
    m.add_function(wrap_pyfunction!(label_names, m)?)?;
    m.add_class::<PyDetector>()?;
    Ok(())
}

/// The registry of detection methods: one dict per method with `name` (the CLI's `--method`),
/// `module` (its Python module under `glassrs.detect`), `summary` and `defaults` (its parameters).
#[pyfunction]
fn detect_methods(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for m in METHODS {
        let d = PyDict::new(py);
        d.set_item("name", m.name)?;
        d.set_item("module", m.module)?;
        d.set_item("summary", m.summary)?;
        d.set_item("defaults", dict_of(py, &(m.defaults)())?)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The label taxonomy of the core: `(id, name)` in id order.
#[pyfunction]
fn label_names() -> Vec<(u8, &'static str)> {
    Label::ALL.iter().map(|&l| (l as u8, l.name())).collect()
}

/// The common result as a dict of (rings, columns) arrays.
pub fn detection_dict<'py>(py: Python<'py>, d: Detection) -> PyResult<Bound<'py, PyDict>> {
    let (r, c) = (d.rings, d.columns);
    let out = PyDict::new(py);
    out.set_item("labels", grid(py, d.labels, r, c)?)?;
    out.set_item("glass_prob", grid(py, d.glass_prob, r, c)?)?;
    out.set_item("range_m", grid(py, d.range, r, c)?)?;
    out.set_item("raw_range_m", grid(py, d.raw_range, r, c)?)?;
    out.set_item("x", grid(py, d.x, r, c)?)?;
    out.set_item("y", grid(py, d.y, r, c)?)?;
    out.set_item("z", grid(py, d.z, r, c)?)?;
    out.set_item("reconstructed", grid(py, d.reconstructed, r, c)?)?;
    Ok(out)
}

/// Any detector of the registry, by name, behind the common interface.
#[pyclass(name = "Detector", module = "glassrs._core")]
pub struct PyDetector {
    inner: Box<dyn Detector>,
}

#[pymethods]
impl PyDetector {
    /// The detector of `method` with `params` (missing keys take the defaults; unknown keys are
    /// an error).
    #[new]
    #[pyo3(signature = (method, params=None))]
    fn new(py: Python<'_>, method: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let m = detect::method(method).py_err()?;
        let v: serde_json::Value = match params {
            Some(p) => from_json(&json_of(py, p.as_any(), "params")?, "params")?,
            None => serde_json::Value::Object(Default::default()),
        };
        Ok(PyDetector { inner: (m.build)(&v).py_err()? })
    }

    /// The registry name of the method.
    #[getter]
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    /// Detect glass in one frame; `pose` (4×4 sensor → world) where the method uses it.
    #[pyo3(signature = (frame, pose=None))]
    fn detect<'py>(
        &mut self,
        py: Python<'py>,
        frame: &Bound<'py, PyFrame>,
        pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pose = pose.filter(|p| !p.is_none()).map(pose_from_py).transpose()?;
        let f = &frame.get().inner;
        let inner = &mut self.inner;
        let d = py.detach(|| inner.detect(f, pose.as_ref())).py_err()?;
        detection_dict(py, d)
    }

    /// Forget the state kept across frames.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
