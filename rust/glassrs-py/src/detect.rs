//! Bindings: detect (the registry of detection methods).

use glassrs_core::detect::METHODS;
use glassrs_core::labels::Label;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::dict_of;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(detect_methods, m)?)?;
    m.add_function(wrap_pyfunction!(label_names, m)?)?;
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
