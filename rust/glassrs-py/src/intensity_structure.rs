//! Bindings: intensity_structure (the intensity + local-structure detector of Ye et al. 2023, its
//! multi-frame planes and curves, and its calibration).

use glassrs_core::detect::intensity_structure::{self as is, Config, IntensityStructure, Output, Stage};
use glassrs_core::frame::Frame;
use numpy::ndarray::{Array2, Array3};
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{dict_of, with_overrides};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::{frames_of, labels_of, pose_from_py, PyFrame};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyIntensityStructure>()?;
    m.add_function(wrap_pyfunction!(intensity_structure_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(intensity_structure_calibrate, m)?)?;
    Ok(())
}

fn config_from(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    let c: Config = with_overrides(py, &Config::default(), config, "config")?;
    c.validate().py_err()?;
    Ok(c)
}

/// The detector's default parameters as a dict.
#[pyfunction]
fn intensity_structure_defaults(py: Python<'_>) -> PyResult<Py<PyAny>> {
    dict_of(py, &Config::default())
}

fn rows<'py>(py: Python<'py>, v: Vec<f64>, k: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len() / k.max(1);
    let a = Array2::from_shape_vec((n, k), v).map_err(|e| input_error("result", "rows", e))?;
    Ok(PyArray2::from_owned_array(py, a))
}

fn output_to_dict(py: Python<'_>, o: Output) -> PyResult<Bound<'_, PyDict>> {
    let out = crate::detect::detection_dict(py, o.detection)?;
    out.set_item("candidates", o.candidates)?;
    out.set_item("curve_reconstructed", o.curve_reconstructed)?;
    // peaks after the cone suppression
    let pk = PyDict::new(py);
    let p = &o.peaks;
    pk.set_item("ring", PyArray1::from_vec(py, p.iter().map(|q| q.ring as i64).collect()))?;
    pk.set_item("column", PyArray1::from_vec(py, p.iter().map(|q| q.column as i64).collect()))?;
    pk.set_item("intensity", PyArray1::from_vec(py, p.iter().map(|q| q.intensity).collect()))?;
    pk.set_item("range_m", PyArray1::from_vec(py, p.iter().map(|q| q.range_m).collect()))?;
    pk.set_item("divergence", PyArray1::from_vec(py, p.iter().map(|q| q.divergence).collect()))?;
    let stage = |s: Stage| match s {
        Stage::Divergence => 0i64,
        Stage::Structure => 1,
        Stage::Glass => 2,
        Stage::Region => 3,
    };
    pk.set_item("stage", PyArray1::from_vec(py, p.iter().map(|q| stage(q.stage)).collect()))?;
    let f = |g: &dyn Fn(&is::structure::Features) -> f64| -> Vec<f64> {
        p.iter().map(|q| g(&q.features)).collect()
    };
    pk.set_item("right_off", PyArray1::from_vec(py, f(&|x| x.right_off)))?;
    pk.set_item("left_off", PyArray1::from_vec(py, f(&|x| x.left_off)))?;
    pk.set_item("dispersion_m2", PyArray1::from_vec(py, f(&|x| x.dispersion_m2)))?;
    pk.set_item("lambda1_deg", PyArray1::from_vec(py, f(&|x| x.lambda1_deg)))?;
    pk.set_item("lambda2_deg", PyArray1::from_vec(py, f(&|x| x.lambda2_deg)))?;
    pk.set_item("points", PyArray1::from_vec(py, f(&|x| x.points as f64)))?;
    pk.set_item("bright_points", PyArray1::from_vec(py, f(&|x| x.bright_points as f64)))?;
    pk.set_item("aspect", PyArray1::from_vec(py, f(&|x| x.aspect)))?;
    pk.set_item("rim_share", PyArray1::from_vec(py, f(&|x| x.rim_share)))?;
    out.set_item("peaks", pk)?;
    // accepted planes: origin, normal, x′ axis, extent on G
    let pl = PyDict::new(py);
    let g = &o.planes;
    let v3 = |h: &dyn Fn(&is::GlassPlane) -> [f64; 3]| -> Vec<f64> { g.iter().flat_map(h).collect() };
    pl.set_item("ring", PyArray1::from_vec(py, g.iter().map(|q| q.ring as i64).collect()))?;
    pl.set_item("column", PyArray1::from_vec(py, g.iter().map(|q| q.column as i64).collect()))?;
    pl.set_item("origin", rows(py, v3(&|q| q.frame.origin.into()), 3)?)?;
    pl.set_item("normal", rows(py, v3(&|q| q.frame.normal().into()), 3)?)?;
    pl.set_item("x_axis", rows(py, v3(&|q| q.frame.x.into()), 3)?)?;
    let ext: Vec<f64> =
        g.iter().flat_map(|q| [q.region.x_min, q.region.x_max, q.region.y_min, q.region.y_max]).collect();
    pl.set_item("extent", rows(py, ext, 4)?)?;
    let fl: Vec<f64> = g
        .iter()
        .flat_map(|q| [q.region.left, q.region.right, q.region.top, q.region.bottom].map(|b| b as i64 as f64))
        .collect();
    pl.set_item("boundaries", rows(py, fl, 4)?)?;
    pl.set_item("framed", PyArray1::from_vec(py, g.iter().map(|q| q.region.framed()).collect()))?;
    pl.set_item("divergence", PyArray1::from_vec(py, g.iter().map(|q| q.divergence).collect()))?;
    out.set_item("planes", pl)?;
    Ok(out)
}

/// The intensity + local-structure detector (keeps frameless planes and curves across frames
/// with poses).
#[pyclass(name = "IntensityStructure", module = "glassrs._core")]
pub struct PyIntensityStructure {
    inner: IntensityStructure,
}

#[pymethods]
impl PyIntensityStructure {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let cfg = config_from(py, config)?;
        Ok(PyIntensityStructure { inner: IntensityStructure::new(cfg).py_err()? })
    }

    /// The parameters in use, as a dict.
    fn config(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        dict_of(py, &self.inner.config)
    }

    /// Detect glass in one frame; `pose` (4×4 sensor → world) enables the multi-frame planes.
    #[pyo3(signature = (frame, pose=None))]
    fn detect<'py>(
        &mut self,
        py: Python<'py>,
        frame: &Bound<'py, PyFrame>,
        pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pose = match pose {
            Some(p) if !p.is_none() => Some(pose_from_py(p)?),
            _ => None,
        };
        let f: &Frame = &frame.get().inner;
        let det = &mut self.inner;
        let o = py.detach(|| det.detect_frame(f, pose.as_ref())).py_err()?;
        output_to_dict(py, o)
    }

    /// Forget the planes and curves kept across frames.
    fn reset(&mut self) {
        self.inner.clear();
    }

    /// The stored world planes and the curves joining them: `plane_origin` (P, 3),
    /// `plane_normal` (P, 3), `plane_x_axis` (P, 3), `plane_z` (P, 2) height band, `plane_frame`
    /// (P,), `plane_parent` (P,) (−1 = root); `curve_points` (K, 3, 2): p_l, p_m, p_o in world
    /// x–y, `curve_z` (K, 2), `curve_ends` (K, 2) plane indices.
    fn store<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.store;
        let d = PyDict::new(py);
        let p = &s.planes;
        d.set_item(
            "plane_origin",
            rows(py, p.iter().flat_map(|q| <[f64; 3]>::from(q.frame.origin)).collect(), 3)?,
        )?;
        d.set_item(
            "plane_normal",
            rows(py, p.iter().flat_map(|q| <[f64; 3]>::from(q.frame.normal())).collect(), 3)?,
        )?;
        d.set_item(
            "plane_x_axis",
            rows(py, p.iter().flat_map(|q| <[f64; 3]>::from(q.frame.x)).collect(), 3)?,
        )?;
        d.set_item("plane_z", rows(py, p.iter().flat_map(|q| [q.z_min, q.z_max]).collect(), 2)?)?;
        d.set_item("plane_frame", PyArray1::from_vec(py, p.iter().map(|q| q.frame_index as i64).collect()))?;
        d.set_item(
            "plane_parent",
            PyArray1::from_vec(py, p.iter().map(|q| q.parent.map_or(-1, |v| v as i64)).collect()),
        )?;
        let c = &s.curves;
        let pts: Vec<f64> = c.iter().flat_map(|k| [k.bezier.a, k.bezier.m, k.bezier.b].concat()).collect();
        let a =
            Array3::from_shape_vec((c.len(), 3, 2), pts).map_err(|e| input_error("result", "curves", e))?;
        d.set_item("curve_points", PyArray3::from_owned_array(py, a))?;
        d.set_item("curve_z", rows(py, c.iter().flat_map(|k| [k.z_min, k.z_max]).collect(), 2)?)?;
        let ends: Vec<i64> = c.iter().flat_map(|k| [k.from as i64, k.to as i64]).collect();
        let ends =
            Array2::from_shape_vec((c.len(), 2), ends).map_err(|e| input_error("result", "curves", e))?;
        d.set_item("curve_ends", PyArray2::from_owned_array(py, ends))?;
        Ok(d)
    }
}

/// Set IntensityThreshold and DivThreshold from frames and their (rings, columns) label arrays.
#[pyfunction]
#[pyo3(signature = (frames, labels, config=None))]
fn intensity_structure_calibrate<'py>(
    py: Python<'py>,
    frames: &Bound<'py, PyAny>,
    labels: &Bound<'py, PyAny>,
    config: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = config_from(py, config)?;
    let held = frames_of(frames)?;
    let labs = labels_of(labels)?;
    let refs: Vec<&Frame> = held.iter().map(|f| &f.get().inner).collect();
    let lrefs: Vec<&[u8]> = labs.iter().map(|v| v.as_slice()).collect();
    let c = py.detach(|| is::calibrate(&refs, &lrefs, &cfg)).py_err()?;
    let d = PyDict::new(py);
    d.set_item("config", dict_of(py, &c.config)?)?;
    d.set_item("glass_peaks", PyArray1::from_vec(py, c.glass_peaks))?;
    d.set_item("other_near", c.other_near)?;
    d.set_item("glass_div", PyArray1::from_vec(py, c.glass_div))?;
    d.set_item("other_div", PyArray1::from_vec(py, c.other_div))?;
    Ok(d)
}
