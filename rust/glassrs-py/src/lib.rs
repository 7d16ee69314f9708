//! PyO3 bindings of glassrs-core: numpy in, numpy out, core errors mapped to `glassrs.errors`.
//! No algorithm lives here.

use pyo3::prelude::*;

mod confidence;
mod convert;
mod coverage;
mod depth;
mod detect;
mod errors;
mod frame;
mod grid;
mod intensity_structure;
mod io;
mod ring_variance;
mod sensors;
mod sim;
mod stats;
mod stream;

/// Rust allocations of the extension (frame buffers above all) come from mimalloc: it keeps freed
/// pages mapped for reuse, where the system allocator hands them back to the OS and every new
/// frame pays a page fault per 4 KiB (measured: ~260 µs for the 7 arrays of one VLP-16 rotation,
/// more than decoding it). Python's own allocations are not affected.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The compiled core of glassrs. Use it through the `glassrs` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    frame::register(m)?;
    sensors::register(m)?;
    io::register(m)?;
    sim::register(m)?;
    stats::register(m)?;
    detect::register(m)?;
    stream::register(m)?;
    ring_variance::register(m)?;
    intensity_structure::register(m)?;
    grid::register(m)?;
    confidence::register(m)?;
    depth::register(m)?;
    coverage::register(m)?;
    Ok(())
}
