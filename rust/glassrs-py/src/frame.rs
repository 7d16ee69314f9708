//! `glassrs._core.Frame`: the core frame, with every array readable as a zero-copy numpy view.

use glassrs_core::frame::{Frame, Pose};
use numpy::ndarray::IxDyn;
use numpy::{PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array_of, expect_ndim, to_vec, unsigned, view};
use crate::errors::{input_error, IntoPyResult};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFrame>()?;
    Ok(())
}

/// One organised LiDAR frame (rings × columns, ring 0 lowest; see the glassrs docs).
#[pyclass(name = "Frame", module = "glassrs._core", frozen)]
pub struct PyFrame {
    pub inner: Frame,
}

impl PyFrame {
    pub fn wrap(inner: Frame) -> Self {
        PyFrame { inner }
    }

    fn layer_view<'py, T: numpy::Element>(
        slf: &Bound<'py, Self>,
        pick: impl Fn(&Frame) -> &[T],
        layer: usize,
    ) -> Bound<'py, PyArrayDyn<T>> {
        let f = &slf.get().inner;
        let n = f.layer_len();
        let data = &pick(f)[layer * n..(layer + 1) * n];
        // SAFETY: the frame is frozen: its buffers are never mutated or reallocated.
        unsafe { view(data, &[f.rings, f.columns], slf.clone().into_any()) }
    }
}

pub(crate) fn pose_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Pose> {
    let a = array_of::<f64>(obj, "pose", "float64")?;
    if a.shape() != [4, 4] {
        return Err(input_error(
            "pose",
            "a 4×4 homogeneous matrix (sensor → world)",
            format!("shape {:?}", a.shape()),
        ));
    }
    let m = a.as_array();
    let mat = nalgebra::Matrix4::from_fn(|r, c| m[[r, c]]);
    let rot = mat.fixed_view::<3, 3>(0, 0).into_owned();
    let det = rot.determinant();
    let ortho = (rot.transpose() * rot - nalgebra::Matrix3::identity()).abs().max();
    if !(ortho < 1e-6 && (det - 1.0).abs() < 1e-6)
        || mat.row(3).iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(a, b)| (a - b).abs() > 1e-9)
    {
        return Err(input_error(
            "pose",
            "a rigid transform (orthonormal rotation, det 1, last row 0 0 0 1)",
            format!("{mat}"),
        ));
    }
    let rotation = nalgebra::UnitQuaternion::from_matrix(&rot);
    let translation = nalgebra::Translation3::new(mat[(0, 3)], mat[(1, 3)], mat[(2, 3)]);
    Ok(Pose::from_parts(translation, rotation))
}

#[pymethods]
impl PyFrame {
    /// Build a frame from numpy arrays. `range` is (rings, columns) or (returns, rings, columns);
    /// any float dtype is converted once to float32. x/y/z are computed from range, azimuth and
    /// elevation unless all three are given. `pose` is a 4×4 sensor → world matrix.
    #[new]
    #[pyo3(signature = (range, azimuth_deg, elevation_deg, *, intensity=None, x=None, y=None, z=None,
                        time_offset=None, return_type=None, timestamp=0.0, pose=None, partial=false))]
    #[allow(clippy::too_many_arguments)]
    fn py_new(
        range: &Bound<'_, PyAny>,
        azimuth_deg: &Bound<'_, PyAny>,
        elevation_deg: &Bound<'_, PyAny>,
        intensity: Option<&Bound<'_, PyAny>>,
        x: Option<&Bound<'_, PyAny>>,
        y: Option<&Bound<'_, PyAny>>,
        z: Option<&Bound<'_, PyAny>>,
        time_offset: Option<&Bound<'_, PyAny>>,
        return_type: Option<&Bound<'_, PyAny>>,
        timestamp: f64,
        pose: Option<&Bound<'_, PyAny>>,
        partial: bool,
    ) -> PyResult<Self> {
        let r = array_of::<f32>(range, "range", "float32")?;
        expect_ndim(&r, "range", &[2, 3])?;
        let shape = r.shape().to_vec();
        let (returns, rings, columns) =
            if shape.len() == 2 { (1, shape[0], shape[1]) } else { (shape[0], shape[1], shape[2]) };
        let az = array_of::<f32>(azimuth_deg, "azimuth_deg", "float32")?;
        let el = array_of::<f32>(elevation_deg, "elevation_deg", "float32")?;
        expect_ndim(&az, "azimuth_deg", &[1])?;
        expect_ndim(&el, "elevation_deg", &[1])?;
        let mut f = Frame::new(rings, columns, returns).py_err()?;
        f.range = to_vec(&r.as_array());
        f.azimuth_deg = to_vec(&az.as_array());
        f.elevation_deg = to_vec(&el.as_array());
        let per_point = |obj: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<Option<Vec<f32>>> {
            match obj {
                None => Ok(None),
                Some(o) => {
                    let a = array_of::<f32>(o, name, "float32")?;
                    if a.shape() != shape.as_slice() {
                        return Err(input_error(
                            name,
                            format!("the shape of range {shape:?}"),
                            format!("{:?}", a.shape()),
                        ));
                    }
                    Ok(Some(to_vec(&a.as_array())))
                }
            }
        };
        if let Some(v) = per_point(intensity, "intensity")? {
            f.intensity = v;
        }
        if let Some(v) = per_point(time_offset, "time_offset")? {
            f.time_offset = v;
        }
        if let Some(o) = return_type {
            let a = array_of::<u8>(o, "return_type", "uint8")?;
            if a.shape() != shape.as_slice() {
                return Err(input_error(
                    "return_type",
                    format!("the shape of range {shape:?}"),
                    format!("{:?}", a.shape()),
                ));
            }
            f.return_type = to_vec(&a.as_array());
        }
        f.timestamp = timestamp;
        f.partial = partial;
        f.pose = pose.map(pose_from_py).transpose()?;
        // validate lengths of azimuth / elevation before computing coordinates from them
        if f.azimuth_deg.len() != columns || f.elevation_deg.len() != rings {
            f.validate().py_err()?;
        }
        match (per_point(x, "x")?, per_point(y, "y")?, per_point(z, "z")?) {
            (Some(x), Some(y), Some(z)) => {
                f.x = x;
                f.y = y;
                f.z = z;
            }
            (None, None, None) => f.compute_xyz(),
            _ => return Err(input_error("x, y, z", "all three or none", "only some")),
        }
        f.validate().py_err()?;
        Ok(PyFrame::wrap(f))
    }

    /// Number of rings (ring 0 = lowest elevation).
    #[getter]
    fn rings(&self) -> usize {
        self.inner.rings
    }
    /// Number of columns (firings, in acquisition order).
    #[getter]
    fn columns(&self) -> usize {
        self.inner.columns
    }
    /// Returns per pulse: 1, or 2 for dual return (layer 0 strongest, layer 1 last).
    #[getter]
    fn returns(&self) -> usize {
        self.inner.returns
    }
    /// (rings, columns) shape of every per-point array.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.inner.rings, self.inner.columns)
    }
    /// Frame start, seconds.
    #[getter]
    fn timestamp(&self) -> f64 {
        self.inner.timestamp
    }
    /// True when the frame covers less than a full rotation.
    #[getter]
    fn partial(&self) -> bool {
        self.inner.partial
    }
    /// Number of points with a return, all layers.
    #[getter]
    fn valid_points(&self) -> usize {
        self.inner.valid_points()
    }
    /// Range (m), float32 (rings, columns), NaN = no return. Read-only view, no copy.
    #[getter]
    fn range<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.range, 0)
    }
    /// Intensity on the sensor's scale, float32 (rings, columns). Read-only view.
    #[getter]
    fn intensity<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.intensity, 0)
    }
    /// x (m, forward), float32 (rings, columns). Read-only view.
    #[getter]
    fn x<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.x, 0)
    }
    /// y (m, left), float32 (rings, columns). Read-only view.
    #[getter]
    fn y<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.y, 0)
    }
    /// z (m, up), float32 (rings, columns). Read-only view.
    #[getter]
    fn z<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.z, 0)
    }
    /// Seconds from the frame timestamp to each point's firing, float32 (rings, columns).
    #[getter]
    fn time_offset<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        Self::layer_view(slf, |f| &f.time_offset, 0)
    }
    /// Return type code per point, uint8 (rings, columns): 0 unknown, 1 strongest, 2 last,
    /// 3 strongest and last, 4 second strongest.
    #[getter]
    fn return_type<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<u8>> {
        Self::layer_view(slf, |f| &f.return_type, 0)
    }
    /// Per column azimuth (degrees, counter-clockwise from +x), float32 (columns,). Read-only view.
    #[getter]
    fn azimuth_deg<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        let f = &slf.get().inner;
        unsafe { view(&f.azimuth_deg, &[f.columns], slf.clone().into_any()) }
    }
    /// Per ring elevation (degrees, ascending), float32 (rings,). Read-only view.
    #[getter]
    fn elevation_deg<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArrayDyn<f32>> {
        let f = &slf.get().inner;
        unsafe { view(&f.elevation_deg, &[f.rings], slf.clone().into_any()) }
    }
    /// Sensor → world as a 4×4 float64 matrix, or None.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        self.inner.pose.map(|p| {
            let m = p.to_homogeneous();
            let a = numpy::ndarray::Array::from_shape_fn(IxDyn(&[4, 4]), |i| m[(i[0], i[1])]);
            PyArrayDyn::from_owned_array(py, a)
        })
    }
    /// The arrays of one return layer (0 = primary/strongest, 1 = last in dual mode) as a dict of
    /// read-only (rings, columns) views: range, intensity, x, y, z, time_offset, return_type.
    fn layer<'py>(slf: &Bound<'py, Self>, index: i128) -> PyResult<Bound<'py, PyDict>> {
        let index: usize = unsigned("index", index)?;
        let n = slf.get().inner.returns;
        if index >= n {
            return Err(input_error("index", format!("a return layer 0..{}", n - 1), index));
        }
        let d = PyDict::new(slf.py());
        d.set_item("range", Self::layer_view(slf, |f| &f.range, index))?;
        d.set_item("intensity", Self::layer_view(slf, |f| &f.intensity, index))?;
        d.set_item("x", Self::layer_view(slf, |f| &f.x, index))?;
        d.set_item("y", Self::layer_view(slf, |f| &f.y, index))?;
        d.set_item("z", Self::layer_view(slf, |f| &f.z, index))?;
        d.set_item("time_offset", Self::layer_view(slf, |f| &f.time_offset, index))?;
        d.set_item("return_type", Self::layer_view(slf, |f| &f.return_type, index))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let f = &self.inner;
        format!(
            "Frame(rings={}, columns={}, returns={}, valid_points={}, timestamp={:.6}{}{})",
            f.rings,
            f.columns,
            f.returns,
            f.valid_points(),
            f.timestamp,
            if f.partial { ", partial" } else { "" },
            if f.pose.is_some() { ", posed" } else { "" }
        )
    }
}

/// The frames of a Python iterable (each must be a `glassrs.Frame`; the error names the index).
pub(crate) fn frames_of<'py>(frames: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyFrame>>> {
    let mut v = Vec::new();
    for (i, item) in frames.try_iter()?.enumerate() {
        let item = item?;
        let f = item.cast_into::<PyFrame>().map_err(|e| {
            input_error(&format!("frames[{i}]"), "a glassrs.Frame", e.into_inner().get_type())
        })?;
        v.push(f);
    }
    Ok(v)
}

/// Per-frame label arrays (uint8, any shape) of a Python iterable, as flat vectors.
pub(crate) fn labels_of(labels: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<u8>>> {
    let mut labs = Vec::new();
    for (i, l) in labels.try_iter()?.enumerate() {
        let a = array_of::<u8>(&l?, &format!("labels[{i}]"), "uint8")?;
        labs.push(to_vec(&a.as_array()));
    }
    Ok(labs)
}
