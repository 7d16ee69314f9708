//! Bindings: the glass confidence map (`glassrs_core::detect::confidence`) and the true maps of
//! simulated scenes.

use std::path::PathBuf;

use glassrs_core::detect::confidence::{ConfidenceMap, Fusion, Mlp, Params, Scan};
use glassrs_core::maps::scene_map;
use glassrs_core::sim::file;
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::convert::{array_of, expect_ndim, to_vec, unsigned};
use crate::errors::{input_error, IntoPyResult};
use crate::grid::poses_arg;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMlp>()?;
    m.add_class::<PyConfidenceMap>()?;
    m.add_function(wrap_pyfunction!(scene_true_map, m)?)?;
    m.add_function(wrap_pyfunction!(frame_incidence, m)?)?;
    Ok(())
}

/// Incidence angle (degrees) float32 (rings, columns) of every beam of layer 0 on the surface
/// normal from the frame's neighbours (the `confmap` detector's θ); NaN where undefined.
#[pyfunction]
#[pyo3(signature = (frame, max_neighbour_m=0.5))]
fn frame_incidence<'py>(
    py: Python<'py>,
    frame: &Bound<'py, crate::frame::PyFrame>,
    max_neighbour_m: f64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    if !(max_neighbour_m.is_finite() && max_neighbour_m > 0.0) {
        return Err(input_error("max_neighbour_m", "a finite value > 0 m", max_neighbour_m));
    }
    let f = &frame.get().inner;
    let v = py.detach(|| glassrs_core::detect::confidence::points::frame_incidence(f, max_neighbour_m));
    Ok(PyArray2::from_owned_array(
        py,
        Array2::from_shape_vec((f.rings, f.columns), v).map_err(|e| input_error("frame", "consistent", e))?,
    ))
}

/// Classes uint8 (H, W) of the slice at height `z` of a scene (given as its JSON), or of the
/// objects meeting the heights [z, z_max]: 0 free, 1 opaque only, 2 glass only, 3 both; row 0 =
/// lowest y.
#[pyfunction]
#[pyo3(signature = (scene_json, z, resolution, origin, width, height, *, z_max=None))]
#[allow(clippy::too_many_arguments)]
fn scene_true_map<'py>(
    py: Python<'py>,
    scene_json: &str,
    z: f64,
    resolution: f64,
    origin: (f64, f64),
    width: i128,
    height: i128,
    z_max: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let width: usize = unsigned("width", width)?;
    let height: usize = unsigned("height", height)?;
    let scene = file::scene_from_json(scene_json).py_err()?;
    let m = py
        .detach(|| {
            scene_map::rasterize_band(
                &scene,
                [z, z_max.unwrap_or(z)],
                resolution,
                [origin.0, origin.1],
                width,
                height,
            )
        })
        .py_err()?;
    Ok(PyArray2::from_owned_array(
        py,
        Array2::from_shape_vec((height, width), m).map_err(|e| input_error("map", "consistent", e))?,
    ))
}

/// The (intensity, incidence °, range m) → glass probability classifier.
#[pyclass(name = "ConfmapModel", module = "glassrs._core", frozen)]
pub struct PyMlp {
    pub inner: Mlp,
}

#[pymethods]
impl PyMlp {
    /// Parse the bytes of a safetensors file.
    #[staticmethod]
    fn from_bytes(data: &Bound<'_, PyBytes>) -> PyResult<Self> {
        Ok(PyMlp { inner: Mlp::from_safetensors(data.as_bytes(), "model").py_err()? })
    }

    /// Read a safetensors file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(PyMlp { inner: Mlp::load(&path).py_err()? })
    }

    /// Glass probabilities float32 (N,) of samples given as three (N,) arrays.
    fn probs<'py>(
        &self,
        py: Python<'py>,
        intensity: &Bound<'_, PyAny>,
        incidence_deg: &Bound<'_, PyAny>,
        range_m: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let i = to_vec(&array_of::<f32>(intensity, "intensity", "float32")?.as_array());
        let a = to_vec(&array_of::<f32>(incidence_deg, "incidence_deg", "float32")?.as_array());
        let r = to_vec(&array_of::<f32>(range_m, "range_m", "float32")?.as_array());
        let m = &self.inner;
        let p = py.detach(|| m.probs(&i, &a, &r)).py_err()?;
        Ok(PyArray1::from_vec(py, p))
    }

    #[getter]
    fn hidden(&self) -> (usize, usize) {
        (self.inner.hidden1, self.inner.hidden2)
    }
}

/// Scans as (N, B) float32 arrays and their poses (N, 3).
struct Scans {
    n: usize,
    b: usize,
    ranges: Vec<f32>,
    intensities: Vec<f32>,
    poses: Vec<[f64; 3]>,
}

impl Scans {
    /// Scan `k` (beam `j` at `angle_min + j·angle_increment`).
    fn scan(&self, k: usize, angle_min: f64, angle_increment: f64) -> Scan<'_> {
        let beams = k * self.b..(k + 1) * self.b;
        Scan {
            ranges: &self.ranges[beams.clone()],
            intensities: &self.intensities[beams],
            angle_min,
            angle_increment,
        }
    }
}

fn scans_arg(
    ranges: &Bound<'_, PyAny>,
    intensities: &Bound<'_, PyAny>,
    poses: &Bound<'_, PyAny>,
) -> PyResult<Scans> {
    let r = array_of::<f32>(ranges, "ranges", "float32")?;
    let i = array_of::<f32>(intensities, "intensities", "float32")?;
    expect_ndim(&r, "ranges", &[1, 2])?;
    if r.shape() != i.shape() {
        return Err(input_error(
            "intensities",
            format!("shape {:?} (as ranges)", r.shape()),
            format!("{:?}", i.shape()),
        ));
    }
    let (n, b) = if r.ndim() == 2 { (r.shape()[0], r.shape()[1]) } else { (1, r.shape()[0]) };
    let p = poses_arg(poses)?;
    if p.len() != n {
        return Err(input_error("poses", format!("{n} rows (one per scan)"), p.len()));
    }
    Ok(Scans { n, b, ranges: to_vec(&r.as_array()), intensities: to_vec(&i.as_array()), poses: p })
}

/// The glass confidence map over an occupancy grid (see glassrs.confmap).
#[pyclass(name = "ConfidenceMap", module = "glassrs._core")]
pub struct PyConfidenceMap {
    inner: ConfidenceMap,
}

#[pymethods]
impl PyConfidenceMap {
    /// `occupied`, `free` bool (H, W), row 0 = lowest y; `origin` (x, y, yaw).
    #[new]
    #[pyo3(signature = (occupied, free, resolution, origin, *, tolerance_m=0.05, max_range_m=30.0, normal_radius=3, fusion="mean", bayes_clamp=10.0))]
    #[allow(clippy::too_many_arguments)]
    fn py_new(
        py: Python<'_>,
        occupied: &Bound<'_, PyAny>,
        free: &Bound<'_, PyAny>,
        resolution: f64,
        origin: (f64, f64, f64),
        tolerance_m: f64,
        max_range_m: f64,
        normal_radius: i128,
        fusion: &str,
        bayes_clamp: f32,
    ) -> PyResult<Self> {
        let normal_radius: usize = unsigned("normal_radius", normal_radius)?;
        let o = array_of::<bool>(occupied, "occupied", "bool")?;
        let f = array_of::<bool>(free, "free", "bool")?;
        expect_ndim(&o, "occupied", &[2])?;
        if o.len() == 0 {
            return Err(input_error(
                "occupied",
                "a grid of at least one cell",
                format!("shape {:?}", o.shape()),
            ));
        }
        if o.shape() != f.shape() {
            return Err(input_error(
                "free",
                format!("shape {:?} (as occupied)", o.shape()),
                format!("{:?}", f.shape()),
            ));
        }
        let fusion = match fusion {
            "mean" => Fusion::Mean,
            "bayes" => Fusion::Bayes,
            _ => return Err(input_error("fusion", "\"mean\" or \"bayes\"", format!("{fusion:?}"))),
        };
        let (h, w) = (o.shape()[0], o.shape()[1]);
        let (ov, fv) = (to_vec(&o.as_array()), to_vec(&f.as_array()));
        let params = Params { tolerance_m, max_range_m, normal_radius, fusion, bayes_clamp };
        let inner = py
            .detach(|| ConfidenceMap::new(&ov, &fv, w, h, resolution, [origin.0, origin.1, origin.2], params))
            .py_err()?;
        Ok(PyConfidenceMap { inner })
    }

    /// Integrate scans (ranges, intensities (N, B) or (B,), NaN = no return) from poses (N, 3);
    /// returns the number of cell observations.
    #[allow(clippy::too_many_arguments)]
    fn integrate(
        &mut self,
        py: Python<'_>,
        model: &PyMlp,
        ranges: &Bound<'_, PyAny>,
        intensities: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        poses: &Bound<'_, PyAny>,
    ) -> PyResult<usize> {
        let s = scans_arg(ranges, intensities, poses)?;
        let (m, mlp) = (&mut self.inner, &model.inner);
        py.detach(|| {
            let mut total = 0;
            for k in 0..s.n {
                total += m.integrate(mlp, &s.scan(k, angle_min, angle_increment), s.poses[k])?;
            }
            Ok(total)
        })
        .py_err()
    }

    /// The beams kept by the noise removal, as a dict of (M,) arrays: `scan`, `beam`, `cell`
    /// (row-major index), `intensity`, `range_m`, `incidence_deg` (of the beam on the cell normal).
    fn beam_hits<'py>(
        &self,
        py: Python<'py>,
        ranges: &Bound<'_, PyAny>,
        intensities: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        poses: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = scans_arg(ranges, intensities, poses)?;
        let m = &self.inner;
        let hits = py
            .detach(|| {
                let mut all = Vec::new();
                for k in 0..s.n {
                    let scan = s.scan(k, angle_min, angle_increment);
                    all.extend(m.beam_hits(&scan, s.poses[k])?.into_iter().map(|h| (k, h)));
                }
                Ok::<_, glassrs_core::Error>(all)
            })
            .py_err()?;
        let d = PyDict::new(py);
        d.set_item("scan", PyArray1::from_iter(py, hits.iter().map(|h| h.0 as i64)))?;
        d.set_item("beam", PyArray1::from_iter(py, hits.iter().map(|h| h.1.beam as i64)))?;
        d.set_item("cell", PyArray1::from_iter(py, hits.iter().map(|h| h.1.cell as i64)))?;
        d.set_item("intensity", PyArray1::from_iter(py, hits.iter().map(|h| h.1.intensity)))?;
        d.set_item("range_m", PyArray1::from_iter(py, hits.iter().map(|h| h.1.range_m)))?;
        d.set_item("incidence_deg", PyArray1::from_iter(py, hits.iter().map(|h| h.1.incidence_deg)))?;
        Ok(d)
    }

    /// Glass confidence float32 (H, W), row 0 = lowest y, NaN where unobserved.
    fn glass_prob<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let m = &self.inner;
        Ok(PyArray2::from_owned_array(
            py,
            Array2::from_shape_vec((m.height(), m.width()), m.glass_prob())
                .map_err(|e| input_error("map", "consistent", e))?,
        ))
    }

    /// Scans that observed each cell, uint32 (H, W).
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let m = &self.inner;
        Ok(PyArray2::from_owned_array(
            py,
            Array2::from_shape_vec((m.height(), m.width()), m.counts().to_vec())
                .map_err(|e| input_error("map", "consistent", e))?,
        ))
    }

    fn reset(&mut self) {
        self.inner.reset();
    }
}
