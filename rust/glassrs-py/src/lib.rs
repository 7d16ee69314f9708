//! PyO3 bindings of glassrs-core: numpy in, numpy out, core errors mapped to `glassrs.errors`.
//! No algorithm lives here.

use pyo3::prelude::*;

mod convert;
mod errors;
mod frame;
mod grid;
mod io;
mod ring_variance;
mod sensors;
mod sim;
mod stats;

/// The compiled core of glassrs. Use it through the `glassrs` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    frame::register(m)?;
    sensors::register(m)?;
    io::register(m)?;
    sim::register(m)?;
    stats::register(m)?;
    ring_variance::register(m)?;
    grid::register(m)?;
    Ok(())
}
