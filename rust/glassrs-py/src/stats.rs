//! Bindings: stats (rolling mean / standard deviation on any numpy array).

use glassrs_core::kernels::rolling::{self as stats, Edge, Window};
use numpy::ndarray::IxDyn;
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{array_of, to_vec, unsigned};
use crate::errors::{input_error, IntoPyResult};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rolling_stats, m)?)?;
    Ok(())
}

/// Input data as a flat row-major buffer: float32 and float64 arrays are read in place when
/// C-contiguous (copied once when strided); any other dtype is converted once to float64.
enum Data<'py> {
    F32(numpy::PyReadonlyArrayDyn<'py, f32>),
    F64(numpy::PyReadonlyArrayDyn<'py, f64>),
    OwnedF32(Vec<f32>),
    OwnedF64(Vec<f64>),
}

fn shape_of(s: &[usize]) -> PyResult<(usize, usize)> {
    match s.len() {
        0 => Err(input_error("a", "an array of 1 or more dimensions (rolling along the last)", "a scalar")),
        _ => {
            let cols = *s.last().unwrap_or(&0);
            Ok((s[..s.len() - 1].iter().product(), cols))
        }
    }
}

type MeanStd<'py> = (Option<Bound<'py, PyAny>>, Option<Bound<'py, PyAny>>);

/// Rolling mean and/or std along the last axis; returns (mean or None, std or None).
#[pyfunction]
#[pyo3(signature = (a, before=5, after=5, *, min_count=1, ddof=0, edge="truncate", mean=true, std=true, float32=false))]
#[allow(clippy::too_many_arguments)]
fn rolling_stats<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    before: i128,
    after: i128,
    min_count: i128,
    ddof: i128,
    edge: &str,
    mean: bool,
    std: bool,
    float32: bool,
) -> PyResult<MeanStd<'py>> {
    let before: usize = unsigned("before", before)?;
    let after: usize = unsigned("after", after)?;
    let min_count: usize = unsigned("min_count", min_count)?;
    let ddof: usize = unsigned("ddof", ddof)?;
    let win = Window { before, after, min_count, ddof, edge: Edge::parse(edge).py_err()? };
    let (data, shape) = if let Ok(x) = a.cast::<PyArrayDyn<f32>>() {
        let r = x.readonly();
        let shape = r.shape().to_vec();
        if r.is_c_contiguous() {
            (Data::F32(r), shape)
        } else {
            (Data::OwnedF32(to_vec(&r.as_array())), shape)
        }
    } else {
        let r = array_of::<f64>(a, "a", "float64")?;
        let shape = r.shape().to_vec();
        if r.is_c_contiguous() {
            (Data::F64(r), shape)
        } else {
            (Data::OwnedF64(to_vec(&r.as_array())), shape)
        }
    };
    let (rows, cols) = shape_of(&shape)?;
    let _ = rows.checked_mul(cols).ok_or_else(|| input_error("a", "a size that fits", "overflow"))?;
    macro_rules! run {
        ($t:ty) => {{
            // numpy-owned results, allocated once (uninitialised: the kernel writes every value)
            let alloc = |want: bool| -> Option<Bound<'py, PyArrayDyn<$t>>> {
                // SAFETY: every element is written by `stats::rolling` below before the array is
                // returned; on error the array is dropped unread.
                want.then(|| unsafe { PyArrayDyn::<$t>::new(py, IxDyn(&shape), false) })
            };
            let (m, s) = (alloc(mean), alloc(std));
            {
                // SAFETY: the arrays were just created here, are C-contiguous and not shared.
                let mm = match &m {
                    Some(a) => {
                        Some(unsafe { a.as_slice_mut() }.map_err(|e| input_error("mean", "contiguous", e))?)
                    }
                    None => None,
                };
                let ss = match &s {
                    Some(a) => {
                        Some(unsafe { a.as_slice_mut() }.map_err(|e| input_error("std", "contiguous", e))?)
                    }
                    None => None,
                };
                let res = match &data {
                    Data::F32(r) => {
                        let d = r.as_slice().map_err(|e| input_error("a", "contiguous", e))?;
                        py.detach(|| stats::rolling(d, rows, cols, &win, mm, ss))
                    }
                    Data::F64(r) => {
                        let d = r.as_slice().map_err(|e| input_error("a", "contiguous", e))?;
                        py.detach(|| stats::rolling(d, rows, cols, &win, mm, ss))
                    }
                    Data::OwnedF32(d) => py.detach(|| stats::rolling(d, rows, cols, &win, mm, ss)),
                    Data::OwnedF64(d) => py.detach(|| stats::rolling(d, rows, cols, &win, mm, ss)),
                };
                res.py_err()?;
            }
            (m.map(|a| a.into_any()), s.map(|a| a.into_any()))
        }};
    }
    if float32 {
        Ok(run!(f32))
    } else {
        Ok(run!(f64))
    }
}
