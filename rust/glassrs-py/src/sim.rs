//! Bindings of the simulator (`glassrs_core::sim`): scenes, physics parameters, LiDAR frames with
//! ground truth, trajectories. No algorithm lives here.

use glassrs_core::frame::Pose;
use glassrs_core::sim::depth::{self, DepthCamera};
use glassrs_core::sim::{self, file, lidar, scenes, trajectory, GlassPhysics, LidarModel, ReturnMode, Scene};
use numpy::ndarray::{Array, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array_of, dict_of, to_vec, unsigned, with_overrides};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::PyFrame;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimScene>()?;
    m.add_function(wrap_pyfunction!(sim_builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(sim_default_physics, m)?)?;
    m.add_function(wrap_pyfunction!(sim_default_sensor, m)?)?;
    m.add_function(wrap_pyfunction!(sim_read_tum, m)?)?;
    m.add_function(wrap_pyfunction!(sim_default_depth_camera, m)?)?;
    m.add_function(wrap_pyfunction!(sim_write_tum, m)?)?;
    register_families(m)?;
    Ok(())
}

/// Poses from (N,4,4) homogeneous matrices or (N,7) `tx ty tz qx qy qz qw` rows.
fn poses_from_py(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Pose>> {
    let a = array_of::<f64>(obj, "poses", "float64")?;
    let sh = a.shape().to_vec();
    let v = to_vec(&a.as_array());
    match sh.as_slice() {
        [n, 4, 4] => (0..*n)
            .map(|i| {
                let m = &v[i * 16..(i + 1) * 16];
                let mat = nalgebra::Matrix4::from_row_slice(m);
                let rot = mat.fixed_view::<3, 3>(0, 0).into_owned();
                let ortho = (rot.transpose() * rot - nalgebra::Matrix3::identity()).abs().max();
                if !(ortho < 1e-6
                    && (rot.determinant() - 1.0).abs() < 1e-6
                    && mat.iter().all(|x| x.is_finite()))
                {
                    return Err(input_error(
                        &format!("poses[{i}]"),
                        "a rigid transform (orthonormal rotation, det 1)",
                        format!("{mat}"),
                    ));
                }
                let q = nalgebra::UnitQuaternion::from_matrix(&rot);
                Ok(Pose::from_parts(nalgebra::Translation3::new(m[3], m[7], m[11]), q))
            })
            .collect(),
        [n, 7] => (0..*n)
            .map(|i| {
                let r: [f64; 7] = v[i * 7..(i + 1) * 7].try_into().expect("7 values");
                trajectory::pose_from_tum(&r, &format!("poses[{i}]")).py_err()
            })
            .collect(),
        _ => Err(input_error("poses", "shape (N, 4, 4) or (N, 7) (tx ty tz qx qy qz qw)", format!("{sh:?}"))),
    }
}

/// (timestamps (N,), poses (N, 4, 4)).
type TimedPoses<'py> = (Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>);

fn poses_to_py<'py>(py: Python<'py>, poses: &[Pose]) -> Bound<'py, PyArrayDyn<f64>> {
    let mut v = Vec::with_capacity(poses.len() * 16);
    for p in poses {
        let m = p.to_homogeneous();
        for r in 0..4 {
            for c in 0..4 {
                v.push(m[(r, c)]);
            }
        }
    }
    Array::from_shape_vec(IxDyn(&[poses.len(), 4, 4]), v).expect("shape").into_pyarray(py)
}

fn arr<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>, shape: &[usize]) -> Bound<'py, PyArrayDyn<T>> {
    Array::from_shape_vec(IxDyn(shape), v).expect("truth shape").into_pyarray(py)
}

/// A simulator scene (compiled objects). Build it with `builtin`, `from_toml`, `from_json`,
/// `load` or `random`.
#[pyclass(name = "SimScene", module = "glassrs._core", frozen)]
pub struct PySimScene {
    inner: Scene,
}

#[pymethods]
impl PySimScene {
    /// A built-in scene by name (see `sim_builtin_scenes()`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(PySimScene { inner: scenes::builtin(name).py_err()? })
    }
    /// A scene from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(PySimScene { inner: file::scene_from_toml(text).py_err()? })
    }
    /// A scene from JSON text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(PySimScene { inner: file::scene_from_json(text).py_err()? })
    }
    /// A scene file (.toml, or .json).
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        Ok(PySimScene { inner: file::load_scene(&path).py_err()? })
    }
    /// A random room with `objects` objects (a share `glass_fraction` of them glass panes).
    #[staticmethod]
    #[pyo3(signature = (seed, objects=20, glass_fraction=0.3, room_min_m=8.0, room_max_m=25.0))]
    fn random(
        seed: i128,
        objects: i128,
        glass_fraction: f64,
        room_min_m: f64,
        room_max_m: f64,
    ) -> PyResult<Self> {
        let seed: u64 = unsigned("seed", seed)?;
        let objects: usize = unsigned("objects", objects)?;
        let p = scenes::RandomSceneParams { objects, glass_fraction, room_min_m, room_max_m };
        Ok(PySimScene { inner: scenes::random_scene(seed, &p).py_err()? })
    }
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// Number of glass panes (pane ids 0..pane_count).
    #[getter]
    fn pane_count(&self) -> usize {
        self.inner.pane_count()
    }
    /// Number of primitives after compilation (a framed pane counts its bars and sheets).
    #[getter]
    fn object_count(&self) -> usize {
        self.inner.objects.len()
    }
    /// The scene as TOML text.
    fn to_toml(&self) -> PyResult<String> {
        file::scene_to_toml(&self.inner).py_err()
    }
    /// The scene as JSON text.
    fn to_json(&self) -> PyResult<String> {
        file::scene_to_json(&self.inner).py_err()
    }
    /// The scene's default trajectory: `frames` poses at `rate_hz` along its path (or the
    /// sensor mount held still). Returns (timestamps (N,), poses (N, 4, 4)).
    #[pyo3(signature = (frames, rate_hz=10.0, t0=0.0))]
    fn default_trajectory<'py>(
        &self,
        py: Python<'py>,
        frames: i128,
        rate_hz: f64,
        t0: f64,
    ) -> PyResult<TimedPoses<'py>> {
        let frames: usize = unsigned("frames", frames)?;
        let t = trajectory::Trajectory::for_scene(&self.inner, frames, rate_hz, t0).py_err()?;
        let n = t.timestamps.len();
        Ok((arr(py, t.timestamps, &[n]), poses_to_py(py, &t.poses)))
    }

    /// Simulate a spinning LiDAR: one frame per pose. `poses`: (N, 4, 4) sensor → world or
    /// (N, 7) `tx ty tz qx qy qz qw`; `timestamps` (N,) frame start times (default i / rotation
    /// rate). `physics` / `sensor_params`: dicts overriding the defaults of
    /// `sim_default_physics()` / `sim_default_sensor(sensor)`. Returns (frames, truth dict).
    #[pyo3(signature = (poses, *, sensor="VLP-16", timestamps=None, seed=0, return_mode="strongest",
                        physics=None, sensor_params=None))]
    #[allow(clippy::too_many_arguments)]
    fn simulate_lidar<'py>(
        &self,
        py: Python<'py>,
        poses: &Bound<'py, PyAny>,
        sensor: &str,
        timestamps: Option<&Bound<'py, PyAny>>,
        seed: i128,
        return_mode: &str,
        physics: Option<&Bound<'py, PyAny>>,
        sensor_params: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyDict>)> {
        let seed: u64 = unsigned("seed", seed)?;
        let mut model = LidarModel::by_name(sensor).py_err()?;
        model.return_mode = ReturnMode::parse(return_mode).py_err()?;
        model.sensor = with_overrides(py, &model.sensor, sensor_params, "sensor_params")?;
        let ph: GlassPhysics = with_overrides(py, &GlassPhysics::default(), physics, "physics")?;
        let poses = poses_from_py(poses)?;
        let ts: Vec<f64> = match timestamps {
            Some(t) => {
                let a = array_of::<f64>(t, "timestamps", "float64")?;
                to_vec(&a.as_array())
            }
            None => (0..poses.len()).map(|i| i as f64 / model.rotation_hz).collect(),
        };
        let scene = &self.inner;
        let (frames, truth) =
            py.detach(|| lidar::simulate(scene, &model, &ph, &poses, &ts, seed)).py_err()?;
        let list = PyList::empty(py);
        for f in frames {
            list.append(Bound::new(py, PyFrame::wrap(f))?)?;
        }
        let d = truth_dict(py, truth)?;
        d.set_item("sensor", model.name.clone())?;
        d.set_item("return_mode", return_mode.to_ascii_lowercase())?;
        d.set_item("seed", seed)?;
        Ok((list, d))
    }

    /// Render a depth image (RealSense D435-like) from one pose ((4, 4) or (7,)). `camera`:
    /// "640x480" (fx = fy = 615) or "1280x720" (the ClearGrasp D435 intrinsics); `camera_params`:
    /// a dict overriding `sim_default_depth_camera(camera)`. Returns a dict of (H, W) arrays:
    /// depth_m (0 = hole), true_depth_m, background_depth_m (float32), glass_mask (uint8).
    #[pyo3(signature = (pose, *, camera="640x480", camera_params=None, seed=0, frame=0))]
    fn simulate_depth<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
        camera: &str,
        camera_params: Option<&Bound<'py, PyAny>>,
        seed: i128,
        frame: i128,
    ) -> PyResult<Bound<'py, PyDict>> {
        let seed: u64 = unsigned("seed", seed)?;
        let frame: u64 = unsigned("frame", frame)?;
        let base = depth_preset(camera)?;
        let cam: DepthCamera = with_overrides(py, &base, camera_params, "camera_params")?;
        let a = array_of::<f64>(pose, "pose", "float64")?;
        let shape = a.shape().to_vec();
        let v = to_vec(&a.as_array());
        let poses_arr = match shape.as_slice() {
            [4, 4] => Array::from_shape_vec(IxDyn(&[1, 4, 4]), v).expect("shape"),
            [7] => Array::from_shape_vec(IxDyn(&[1, 7]), v).expect("shape"),
            _ => return Err(input_error("pose", "shape (4, 4) or (7,)", format!("{shape:?}"))),
        };
        let p = poses_from_py(poses_arr.into_pyarray(py).as_any())?[0];
        let scene = &self.inner;
        let o = py.detach(|| depth::simulate_depth(scene, &cam, &p, seed, frame)).py_err()?;
        let (h, w) = (o.height, o.width);
        let d = PyDict::new(py);
        d.set_item("depth_m", arr(py, o.depth_m, &[h, w]))?;
        d.set_item("true_depth_m", arr(py, o.true_depth_m, &[h, w]))?;
        d.set_item("background_depth_m", arr(py, o.background_depth_m, &[h, w]))?;
        d.set_item("glass_mask", arr(py, o.glass_mask, &[h, w]))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "SimScene(name={:?}, objects={}, panes={})",
            self.inner.name,
            self.inner.objects.len(),
            self.inner.pane_count()
        )
    }
}

fn truth_dict(py: Python<'_>, t: sim::LidarTruth) -> PyResult<Bound<'_, PyDict>> {
    let (f, r, c) = (t.frames, t.rings, t.columns);
    let d = PyDict::new(py);
    d.set_item("labels", arr(py, t.labels, &[f, r, c]))?;
    d.set_item("range_m", arr(py, t.range_m, &[f, r, c]))?;
    d.set_item("glass_range_m", arr(py, t.glass_range_m, &[f, r, c]))?;
    d.set_item("true_range_m", arr(py, t.true_range_m, &[f, r, c]))?;
    d.set_item("pane_id", arr(py, t.pane_id, &[f, r, c]))?;
    d.set_item("azimuth_deg", arr(py, t.azimuth_deg, &[f, c]))?;
    d.set_item("elevation_deg", arr(py, t.elevation_deg, &[r]))?;
    d.set_item("timestamp_s", arr(py, t.timestamp_s, &[f]))?;
    d.set_item("poses", poses_to_py(py, &t.poses))?;
    if let (Some(l2), Some(r2)) = (t.labels_second, t.range_second_m) {
        d.set_item("labels_second", arr(py, l2, &[f, r, c]))?;
        d.set_item("range_second_m", arr(py, r2, &[f, r, c]))?;
    }
    Ok(d)
}

/// Names of the built-in scenes.
#[pyfunction]
fn sim_builtin_scenes() -> Vec<&'static str> {
    scenes::BUILTIN.to_vec()
}

/// The default glass / metal physics parameters (a dict; see docs/sim.md for their sources).
#[pyfunction]
fn sim_default_physics(py: Python<'_>) -> PyResult<Py<PyAny>> {
    dict_of(py, &GlassPhysics::default())
}

/// The default receiver parameters of a sensor ("VLP-16" or "RS-16").
#[pyfunction]
#[pyo3(signature = (sensor="VLP-16"))]
fn sim_default_sensor(py: Python<'_>, sensor: &str) -> PyResult<Py<PyAny>> {
    dict_of(py, &LidarModel::by_name(sensor).py_err()?.sensor)
}

/// Read a TUM trajectory file: (timestamps (N,), poses (N, 4, 4)).
#[pyfunction]
fn sim_read_tum(py: Python<'_>, path: std::path::PathBuf) -> PyResult<TimedPoses<'_>> {
    let t = trajectory::Trajectory::read_tum(&path).py_err()?;
    let n = t.timestamps.len();
    Ok((arr(py, t.timestamps, &[n]), poses_to_py(py, &t.poses)))
}

/// Write a TUM trajectory file from timestamps (N,) and poses (N, 4, 4) or (N, 7).
#[pyfunction]
fn sim_write_tum(
    path: std::path::PathBuf,
    timestamps: &Bound<'_, PyAny>,
    poses: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let p = poses_from_py(poses)?;
    let t = to_vec(&array_of::<f64>(timestamps, "timestamps", "float64")?.as_array());
    if t.len() != p.len() {
        return Err(input_error("timestamps", format!("{} values (one per pose)", p.len()), t.len()));
    }
    trajectory::Trajectory { timestamps: t, poses: p }.write_tum(&path).py_err()
}

fn depth_preset(name: &str) -> PyResult<DepthCamera> {
    match name {
        "640x480" => Ok(DepthCamera::default()),
        "1280x720" => Ok(DepthCamera::d435_1280()),
        _ => Err(input_error("camera", "\"640x480\" or \"1280x720\"", format!("{name:?}"))),
    }
}

/// The default depth-camera parameters of a preset ("640x480" or "1280x720").
#[pyfunction]
#[pyo3(signature = (camera="640x480"))]
fn sim_default_depth_camera(py: Python<'_>, camera: &str) -> PyResult<Py<PyAny>> {
    dict_of(py, &depth_preset(camera)?)
}

// ---- scene families (`glassrs_core::sim::families`) ----

fn register_families(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sim_family_names, m)?)?;
    m.add_function(wrap_pyfunction!(sim_family, m)?)?;
    m.add_function(wrap_pyfunction!(sim_family_trajectory, m)?)?;
    Ok(())
}

/// Names of the scene families, and of those whose glass is flanked by opaque surfaces.
#[pyfunction]
fn sim_family_names() -> (Vec<&'static str>, Vec<&'static str>) {
    (sim::families::NAMES.to_vec(), sim::families::FLANKED.to_vec())
}

/// One building of a family: a dict with `scene` (SimScene), `physics` (a dict for
/// `simulate_lidar(physics=...)`), `sensor_params` (the receiver values of this draw), `mounting`
/// (height_m, pitch_deg, roll_deg, speed_mps), `waypoints` ((K, 2) float64), `flanked` (bool) and
/// `path_length_m`.
#[pyfunction]
fn sim_family<'py>(py: Python<'py>, name: &str, seed: i128) -> PyResult<Bound<'py, PyDict>> {
    let seed: u64 = unsigned("seed", seed)?;
    let fam = sim::families::family(name, seed).py_err()?;
    let d = PyDict::new(py);
    d.set_item("family", fam.family)?;
    d.set_item("seed", fam.seed)?;
    d.set_item("flanked", fam.flanked())?;
    d.set_item("path_length_m", fam.path_length_m())?;
    d.set_item("physics", dict_of(py, &fam.physics)?)?;
    let r = fam.receiver;
    let sp = PyDict::new(py);
    sp.set_item("range_noise_m", r.range_noise_m)?;
    sp.set_item("jitter_m", r.jitter_m)?;
    sp.set_item("detect_threshold", r.detect_threshold)?;
    d.set_item("sensor_params", sp)?;
    let m = fam.mounting;
    let md = PyDict::new(py);
    md.set_item("height_m", m.height_m)?;
    md.set_item("pitch_deg", m.pitch_deg)?;
    md.set_item("roll_deg", m.roll_deg)?;
    md.set_item("speed_mps", m.speed_mps)?;
    d.set_item("mounting", md)?;
    let k = fam.waypoints.len();
    d.set_item("waypoints", arr(py, fam.waypoints.as_flattened().to_vec(), &[k, 2]))?;
    d.set_item("scene", Bound::new(py, PySimScene { inner: fam.scene })?)?;
    Ok(d)
}

/// The walk of a family's building: `frames` poses at `rate_hz`, as (timestamps (N,), poses
/// (N, 4, 4)).
#[pyfunction]
#[pyo3(signature = (name, seed, frames, rate_hz=10.0))]
fn sim_family_trajectory<'py>(
    py: Python<'py>,
    name: &str,
    seed: i128,
    frames: i128,
    rate_hz: f64,
) -> PyResult<TimedPoses<'py>> {
    let seed: u64 = unsigned("seed", seed)?;
    let frames: usize = unsigned("frames", frames)?;
    let fam = sim::families::family(name, seed).py_err()?;
    let t = fam.trajectory(frames, rate_hz).py_err()?;
    let n = t.timestamps.len();
    Ok((arr(py, t.timestamps, &[n]), poses_to_py(py, &t.poses)))
}
