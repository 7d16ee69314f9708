//! Bindings: stream (the per-frame pipeline, its glass map and its occupancy grid).

use glassrs_core::stream::{Config, Pipeline};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{dict_of, grid, with_overrides};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::{pose_from_py, PyFrame};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPipeline>()?;
    m.add_function(wrap_pyfunction!(stream_defaults, m)?)?;
    Ok(())
}

/// The pipeline's default parameters (cues, fusion, map, grid) as a dict.
#[pyfunction]
fn stream_defaults(py: Python<'_>) -> PyResult<Py<PyAny>> {
    dict_of(py, &Config::default())
}

/// The per-frame pipeline: every cue, their fusion, the glass map and the occupancy grid.
#[pyclass(name = "Pipeline", module = "glassrs._core")]
pub struct PyPipeline {
    inner: Pipeline,
}

#[pymethods]
impl PyPipeline {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg: Config = with_overrides(py, &Config::default(), config.map(|d| d.as_any()), "config")?;
        Ok(PyPipeline { inner: Pipeline::new(cfg).py_err()? })
    }

    /// The parameters in use.
    fn config(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        dict_of(py, self.inner.config())
    }

    /// Names of the cues, in the order of `cue_labels` / `cue_prob` and of `source`.
    #[getter]
    fn cue_names(&self) -> Vec<String> {
        self.inner.cue_names().to_vec()
    }

    /// Frames processed.
    #[getter]
    fn frames(&self) -> u64 {
        self.inner.frames()
    }

    /// Run one frame; `pose` (4×4 sensor → world) overrides the frame's own. Returns a dict: the
    /// fused detection's (rings, columns) arrays, `source` uint8 (the cue whose label a glass
    /// point took, 255 none), `cue_labels`, `cue_prob` and `cue_range` (cues, rings, columns), `timings`
    /// (stage → seconds) and `mapped`.
    #[pyo3(signature = (frame, pose=None))]
    fn process<'py>(
        &mut self,
        py: Python<'py>,
        frame: &Bound<'py, PyFrame>,
        pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pose = pose.filter(|p| !p.is_none()).map(pose_from_py).transpose()?;
        let f = &frame.get().inner;
        let inner = &mut self.inner;
        let r = py.detach(|| inner.process(f, pose.as_ref())).py_err()?;
        let (rings, cols) = (r.fused.detection.rings, r.fused.detection.columns);
        let n = rings * cols;
        let k = r.cues.len();
        let mut labels = Vec::with_capacity(k * n);
        let mut prob = Vec::with_capacity(k * n);
        let mut range = Vec::with_capacity(k * n);
        for d in &r.cues {
            labels.extend_from_slice(&d.labels);
            prob.extend_from_slice(&d.glass_prob);
            range.extend_from_slice(&d.range);
        }
        let labels = numpy::ndarray::Array3::from_shape_vec((k, rings, cols), labels)
            .map_err(|e| input_error("cue_labels", "cues×rings×columns", e))?;
        let prob = numpy::ndarray::Array3::from_shape_vec((k, rings, cols), prob)
            .map_err(|e| input_error("cue_prob", "cues×rings×columns", e))?;
        let range = numpy::ndarray::Array3::from_shape_vec((k, rings, cols), range)
            .map_err(|e| input_error("cue_range", "cues×rings×columns", e))?;
        let source = r.fused.source;
        let out = crate::detect::detection_dict(py, r.fused.detection)?;
        out.set_item("cue_labels", numpy::PyArray3::from_owned_array(py, labels))?;
        out.set_item("cue_range", numpy::PyArray3::from_owned_array(py, range))?;
        out.set_item("cue_prob", numpy::PyArray3::from_owned_array(py, prob))?;
        out.set_item("source", grid(py, source, rings, cols)?)?;
        let t = PyDict::new(py);
        for (name, s) in r.timings {
            t.set_item(name, s)?;
        }
        out.set_item("timings", t)?;
        out.set_item("mapped", r.mapped)?;
        Ok(out)
    }

    /// The glass map (None before the first frame with a pose): `probability` float32 (H, W) (row
    /// 0 = lowest y, 0.5 unobserved), `resolution`, `origin` (x, y of the lower-left corner) and
    /// `panes` (a list of dicts: `a`, `b` (x, y ends), `z_min`, `z_max`, `cells`, `confidence`).
    fn glass_map<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(m) = self.inner.glass_map() else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("probability", grid(py, m.probability(), m.height, m.width)?)?;
        d.set_item("resolution", m.config.resolution)?;
        d.set_item("origin", (m.origin[0], m.origin[1]))?;
        let panes = PyList::empty(py);
        for p in m.panes() {
            panes.append(dict_of(py, p)?)?;
        }
        d.set_item("panes", panes)?;
        Ok(Some(d))
    }

    /// The occupancy grid (None before the first frame with a pose): `log_odds` float32 (H, W)
    /// (row 0 = lowest y; exactly 0 where no ray came), `occupancy` int8 (H, W) (−1 unknown,
    /// 0…100, as nav_msgs/OccupancyGrid), `resolution`, `origin`.
    fn grid<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(g) = self.inner.grid() else { return Ok(None) };
        let d = PyDict::new(py);
        d.set_item("log_odds", grid(py, g.log_odds.clone(), g.height, g.width)?)?;
        d.set_item("occupancy", grid(py, g.occupancy_values(), g.height, g.width)?)?;
        d.set_item("resolution", g.resolution)?;
        d.set_item("origin", (g.origin_x, g.origin_y))?;
        Ok(Some(d))
    }

    /// Forget every cue's state and the maps.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
