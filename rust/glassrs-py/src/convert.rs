//! numpy ⇄ Rust conversions shared by every binding: views in, Rust-owned buffers out.

use numpy::ndarray::{ArrayView, IxDyn};
use numpy::{Element, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::input_error;

/// Read `obj` as an n-d array of `T`. An array of `T` is viewed without a copy (any strides);
/// anything else (another dtype, a list) is converted once with `numpy.asarray(obj, dtype)`, and
/// an unaligned view (a field of a packed structured array) is copied once into a contiguous array.
pub fn array_of<'py, T: Element>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    dtype: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<T>>() {
        // ndarray views need strides in whole elements and aligned data (numpy's `aligned` flag);
        // a field of a packed structured array may have neither: convert it once below.
        let item = std::mem::size_of::<T>() as isize;
        let aligned = a.strides().iter().all(|s| s % item == 0)
            && (a.data() as usize).is_multiple_of(std::mem::align_of::<T>());
        if aligned {
            return Ok(a.readonly());
        }
        let c = obj.py().import("numpy")?.call_method1("ascontiguousarray", (obj, dtype))?;
        return Ok(c
            .cast_into::<PyArrayDyn<T>>()
            .map_err(|_| input_error(name, format!("an array of {dtype}"), "?"))?
            .readonly());
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let not_convertible =
        |e: PyErr| input_error(name, format!("an array convertible to {dtype}"), e.value(py).to_string());
    let src = np.call_method1("asarray", (obj,)).map_err(not_convertible)?;
    let kind: String = src.getattr("dtype")?.getattr("kind")?.extract()?;
    if kind == "c" {
        return Err(input_error(name, format!("real values ({dtype})"), "complex values"));
    }
    lossless(&np, name, dtype, &kind, &src)?;
    let converted = src.call_method1("astype", (dtype,)).map_err(not_convertible)?;
    let a = converted.cast_into::<PyArrayDyn<T>>().map_err(|_| {
        input_error(name, format!("an array of {dtype}"), "an object numpy could not convert")
    })?;
    Ok(a.readonly())
}

/// A conversion may round, never change a value beyond that: finite values that overflow float32
/// (1e300 would become inf, "no return") and values an integer dtype cannot hold (300 as uint8,
/// NaN as an index) are refused — checked before converting, so numpy warns of nothing.
fn lossless(
    np: &Bound<'_, PyModule>,
    name: &str,
    dtype: &str,
    kind: &str,
    src: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let any = |a: Bound<'_, PyAny>| -> PyResult<bool> { a.call_method0("any")?.extract() };
    let finite_or_zero = || -> PyResult<Bound<'_, PyAny>> {
        np.call_method1("where", (np.call_method1("isfinite", (src,))?, src, 0.0))
    };
    let wide = src.getattr("dtype")?.getattr("itemsize")?.extract::<usize>()? > 4;
    if dtype == "float32" && kind == "f" && wide {
        // (float16 and float32 hold nothing float32 cannot)
        let big =
            np.call_method1("greater", (np.call_method1("abs", (finite_or_zero()?,))?, f32::MAX as f64))?;
        if any(big)? {
            return Err(input_error(
                name,
                "values within float32's range (|v| ≤ 3.4e38)",
                "larger finite values",
            ));
        }
    } else if (dtype.starts_with("int") || dtype.starts_with("uint")) && matches!(kind, "f" | "i" | "u") {
        let info = np.call_method1("iinfo", (dtype,))?;
        let (lo, hi): (f64, f64) = (info.getattr("min")?.extract()?, info.getattr("max")?.extract()?);
        // (compared in float64: a float16 array would overflow casting the bounds to its dtype)
        let src = &if kind == "f" { src.call_method1("astype", ("float64",))? } else { src.clone() };
        let outside = np.call_method1(
            "logical_or",
            (np.call_method1("less", (src, lo))?, np.call_method1("greater", (src, hi))?),
        )?;
        let mut bad = any(outside)?;
        if kind == "f" {
            let whole = np.call_method1("equal", (np.call_method1("floor", (src,))?, src))?;
            bad |= !whole.call_method0("all")?.extract::<bool>()?;
        }
        if bad {
            return Err(input_error(
                name,
                format!("whole numbers that {dtype} holds"),
                "values it cannot hold (fractions, NaN, out of range)",
            ));
        }
    }
    Ok(())
}

/// An unsigned integer type an argument converts to (see [`unsigned`]).
pub trait Unsigned: TryFrom<i128> {
    const MAX: u128;
}
macro_rules! unsigned_types {
    ($($t:ty),*) => { $(impl Unsigned for $t { const MAX: u128 = <$t>::MAX as u128; })* };
}
unsigned_types!(u8, u16, u32, u64, usize);

/// A count, index, port or seed from Python. Arguments are taken as `i128` so that a negative
/// value reaches this check (instead of failing pyo3's unsigned conversion with an unnamed
/// OverflowError): out of range, it is an `InputError` naming the argument.
pub fn unsigned<T: Unsigned>(name: &str, v: i128) -> PyResult<T> {
    T::try_from(v).map_err(|_| input_error(name, format!("an integer in 0..={}", T::MAX), v))
}

/// Check the number of dimensions of an array argument.
pub fn expect_ndim<T: Element>(a: &PyReadonlyArrayDyn<'_, T>, name: &str, ndims: &[usize]) -> PyResult<()> {
    if ndims.contains(&a.ndim()) {
        Ok(())
    } else {
        let want: Vec<String> = ndims.iter().map(|d| format!("{d}-D")).collect();
        Err(input_error(name, want.join(" or "), format!("shape {:?}", a.shape())))
    }
}

/// Copy a (possibly strided) view into a contiguous Vec in row-major order.
pub fn to_vec<T: Element + Copy>(a: &ArrayView<'_, T, IxDyn>) -> Vec<T> {
    match a.as_slice() {
        Some(s) => s.to_vec(),
        None => a.iter().copied().collect(),
    }
}

/// A read-only numpy view of `data` (shape `shape`, row-major) that keeps `owner` alive.
///
/// # Safety
/// `data` must live inside `owner` and must never be reallocated or mutated while `owner` lives
/// (the owners are frozen pyclasses).
pub unsafe fn view<'py, T: Element>(
    data: &[T],
    shape: &[usize],
    owner: Bound<'py, PyAny>,
) -> Bound<'py, PyArrayDyn<T>> {
    let v = ArrayView::from_shape(IxDyn(shape), data).expect("shape matches data length");
    let arr = unsafe { PyArrayDyn::borrow_from_array(&v, owner) };
    arr.readwrite().make_nonwriteable();
    arr
}

/// A Rust-owned `rows × cols` buffer handed to numpy as a 2-D array without a copy.
pub fn grid<T: Element>(
    py: Python<'_>,
    v: Vec<T>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'_, PyArray2<T>>> {
    let a = numpy::ndarray::Array2::from_shape_vec((rows, cols), v)
        .map_err(|e| input_error("result", format!("a {rows}×{cols} array"), e))?;
    Ok(PyArray2::from_owned_array(py, a))
}

// Parameter structs of the core cross the boundary as dicts, through their serde form: one
// definition of every parameter (the core's), none repeated here.

pub fn json_of(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    let json = py.import("json")?;
    json.call_method1("dumps", (obj,))
        .and_then(|s| s.extract::<String>())
        .map_err(|e| input_error(what, "a dict of JSON values", e.value(py).to_string()))
}

pub fn from_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> PyResult<T> {
    serde_json::from_str(text)
        .map_err(|e| input_error(what, "known parameter names with numeric values", e.to_string()))
}

pub fn dict_of(py: Python<'_>, value: &impl serde::Serialize) -> PyResult<Py<PyAny>> {
    let text =
        serde_json::to_string(value).map_err(|e| input_error("parameters", "serialisable", e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// Apply a dict of overrides to a serialisable parameter struct (unknown keys are errors).
pub fn with_overrides<T: serde::Serialize + serde::de::DeserializeOwned>(
    py: Python<'_>,
    base: &T,
    overrides: Option<&Bound<'_, PyAny>>,
    what: &str,
) -> PyResult<T> {
    let Some(o) = overrides else {
        let text =
            serde_json::to_string(base).map_err(|e| input_error(what, "serialisable", e.to_string()))?;
        return from_json(&text, what);
    };
    let mut v = serde_json::to_value(base).map_err(|e| input_error(what, "serialisable", e.to_string()))?;
    let ov: serde_json::Value = from_json(&json_of(py, o, what)?, what)?;
    let (Some(vm), Some(om)) = (v.as_object_mut(), ov.as_object()) else {
        return Err(input_error(what, "a dict", "another type"));
    };
    for (k, val) in om {
        if !vm.contains_key(k) {
            let known: Vec<&String> = vm.keys().collect();
            return Err(input_error(
                &format!("{what}[{k:?}]"),
                format!("one of {known:?}"),
                "an unknown parameter",
            ));
        }
        vm.insert(k.clone(), val.clone());
    }
    serde_json::from_value(v).map_err(|e| input_error(what, "parameters of the right type", e.to_string()))
}
