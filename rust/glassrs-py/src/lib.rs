//! PyO3 bindings of glassrs-core: numpy in, numpy out, core errors mapped to `glassrs.errors`.
//! No algorithm lives here.

use pyo3::prelude::*;

mod convert;
mod errors;
mod frame;

/// The compiled core of glassrs. Use it through the `glassrs` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    frame::register(m)?;
    Ok(())
}
