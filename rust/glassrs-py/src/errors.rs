//! The one way errors cross the boundary: every core [`glassrs_core::Error`] becomes an instance
//! of a class of the pure-Python module `glassrs.errors`, so the classes can inherit from both
//! `GlassrsError` and `ValueError` / `OSError`.

use glassrs_core::Error;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// Build the Python exception for a core error.
pub fn to_py(err: Error) -> PyErr {
    let (class, msg) = match &err {
        Error::Input(m) => ("InputError", m.clone()),
        Error::Format(m) => ("FormatError", m.clone()),
        Error::Io { .. } => ("SourceError", err.to_string()),
    };
    Python::attach(|py| raise(py, class, msg))
}

/// An instance of `glassrs.errors.<class>` carrying `msg`.
pub fn raise(py: Python<'_>, class: &str, msg: String) -> PyErr {
    match py.import("glassrs.errors").and_then(|m| m.getattr(class)).and_then(|c| c.call1((msg.clone(),))) {
        Ok(exc) => PyErr::from_value(exc),
        Err(_) => PyRuntimeError::new_err(msg),
    }
}

/// `InputError` with a message naming the argument, the expected and the actual value.
pub fn input_error(what: &str, expected: impl std::fmt::Display, actual: impl std::fmt::Display) -> PyErr {
    to_py(Error::input(what, expected, actual))
}

/// Extension to turn core results into Python results with `?`.
pub trait IntoPyResult<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for glassrs_core::Result<T> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
