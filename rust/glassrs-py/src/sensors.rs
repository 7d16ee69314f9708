//! Bindings: sensor decoding (packets and captures → frames) and encoding (frames → packets, pcap).

use glassrs_core::io::pcap::CaptureFrames;
use glassrs_core::io::sensors::encode::{encode_packets as core_encode, write_pcap as core_write_pcap};
use glassrs_core::io::sensors::{
    decode_scan as core_decode_scan, Calibration, DecodeStats, PacketDecoder, Sensor,
};
use pyo3::exceptions::PyStopIteration;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::fs::File;
use std::io::BufReader;

use crate::convert::{array_of, expect_ndim, to_vec, unsigned};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::PyFrame;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPacketDecoder>()?;
    m.add_class::<PyPcapFrames>()?;
    m.add_function(wrap_pyfunction!(decode_scan, m)?)?;
    m.add_function(wrap_pyfunction!(encode_packets, m)?)?;
    m.add_function(wrap_pyfunction!(write_pcap, m)?)?;
    m.add_function(wrap_pyfunction!(default_calibration, m)?)?;
    Ok(())
}

fn sensor_of(name: &str) -> PyResult<Sensor> {
    Sensor::from_name(name).py_err()
}

fn f32_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f32>> {
    let a = array_of::<f32>(obj, name, "float32")?;
    expect_ndim(&a, name, &[1])?;
    Ok(to_vec(&a.as_array()))
}

/// A 1-D float64 sequence: a list of floats is read directly (no numpy conversion), anything
/// else through numpy.
fn f64_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyList>() {
        if let Ok(v) = obj.extract::<Vec<f64>>() {
            return Ok(v);
        }
    }
    let a = array_of::<f64>(obj, name, "float64")?;
    expect_ndim(&a, name, &[1])?;
    Ok(to_vec(&a.as_array()))
}

/// `None`, 16 elevations (degrees, by laser id), or a dict with `elevation_deg` and optionally
/// `azimuth_offset_deg`.
fn calibration_of(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Calibration>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_none() {
        return Ok(None);
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let el = d.get_item("elevation_deg")?.ok_or_else(|| {
            input_error(
                "calibration",
                "a dict with key 'elevation_deg' (and optionally 'azimuth_offset_deg')",
                "no 'elevation_deg'",
            )
        })?;
        let el = f32_vec(&el, "calibration['elevation_deg']")?;
        let off = match d.get_item("azimuth_offset_deg")? {
            Some(o) if !o.is_none() => Some(f32_vec(&o, "calibration['azimuth_offset_deg']")?),
            _ => None,
        };
        return Calibration::new(el, off).py_err().map(Some);
    }
    let el = f32_vec(obj, "calibration")?;
    Calibration::new(el, None).py_err().map(Some)
}

/// The bytes of a payload: `bytes` are borrowed; `bytearray`, `memoryview` and uint8 arrays are
/// copied once.
enum Payload<'py> {
    Borrowed(Bound<'py, PyBytes>),
    Owned(Vec<u8>),
}

impl Payload<'_> {
    fn as_slice(&self) -> &[u8] {
        match self {
            Payload::Borrowed(b) => b.as_bytes(),
            Payload::Owned(v) => v,
        }
    }
}

/// The bytes of a payload; `name` (called only on error) names it in the message.
fn payload_of<'py>(obj: &Bound<'py, PyAny>, name: impl Fn() -> String) -> PyResult<Payload<'py>> {
    if let Ok(b) = obj.cast::<PyBytes>() {
        return Ok(Payload::Borrowed(b.clone()));
    }
    if let Ok(b) = obj.cast::<pyo3::types::PyByteArray>() {
        return Ok(Payload::Owned(b.to_vec()));
    }
    let a = obj.py().import("numpy")?.call_method1("frombuffer", (obj, "uint8")).map_err(|e| {
        input_error(&name(), "bytes, bytearray, memoryview or a uint8 array", e.value(obj.py()).to_string())
    })?;
    let a = array_of::<u8>(&a, &name(), "uint8")?;
    Ok(Payload::Owned(to_vec(&a.as_array())))
}

fn stats_dict<'py>(py: Python<'py>, s: &DecodeStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in s.items() {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn frames_list<'py>(py: Python<'py>, frames: Vec<glassrs_core::Frame>) -> PyResult<Bound<'py, PyList>> {
    let items: Vec<Py<PyFrame>> =
        frames.into_iter().map(|f| Py::new(py, PyFrame::wrap(f))).collect::<PyResult<_>>()?;
    PyList::new(py, items)
}

/// Streaming decoder: UDP payloads in, frames out (one column per firing, cut at the azimuth
/// wrap; the first and the last frame are flagged partial).
#[pyclass(name = "PacketDecoder", module = "glassrs._core")]
pub struct PyPacketDecoder {
    inner: PacketDecoder,
}

#[pymethods]
impl PyPacketDecoder {
    /// `sensor`: "VLP-16" or "RS-16". `calibration`: None (factory), 16 elevations in degrees by
    /// laser id, or a dict {"elevation_deg": ..., "azimuth_offset_deg": ...}.
    #[new]
    #[pyo3(signature = (sensor = "VLP-16", calibration = None))]
    fn py_new(sensor: &str, calibration: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let s = sensor_of(sensor)?;
        let cal = calibration_of(calibration)?;
        Ok(PyPacketDecoder { inner: PacketDecoder::new(s, cal).py_err()? })
    }

    /// Decode one UDP payload captured at `timestamp` (seconds; NaN when unknown). Returns the
    /// frames this packet completed (usually none, one at the wrap). Raises FormatError for a
    /// payload that is not a data packet of the sensor (it is counted in `stats`; the decoder
    /// goes on with the next packet).
    #[pyo3(signature = (payload, timestamp = f64::NAN))]
    fn push<'py>(
        &mut self,
        py: Python<'py>,
        payload: &Bound<'py, PyAny>,
        timestamp: f64,
    ) -> PyResult<Bound<'py, PyList>> {
        let payload = payload_of(payload, || "payload".to_string())?;
        let bytes = payload.as_slice();
        let inner = &mut self.inner;
        let frames = py.detach(|| inner.push(bytes, timestamp)).py_err()?;
        frames_list(py, frames)
    }

    /// The frame under construction (flagged partial), as a list of zero or one frame.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let f = self.inner.finish();
        frames_list(py, f.into_iter().collect())
    }

    /// The sensor name ("VLP-16" or "RS-16").
    #[getter]
    fn sensor(&self) -> &'static str {
        self.inner.sensor().name()
    }

    /// Counters: packets, frames, wrong_size, bad_packets, difop, non_udp, other_port, truncated.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, self.inner.stats())
    }

    fn __repr__(&self) -> String {
        format!(
            "PacketDecoder(sensor={:?}, packets={})",
            self.inner.sensor().name(),
            self.inner.stats().packets
        )
    }
}

/// Frames of a pcap / pcapng capture, decoded lazily in Rust.
#[pyclass(name = "PcapFrames", module = "glassrs._core")]
pub struct PyPcapFrames {
    // behind a lock, so that threads sharing one iterator each get the next frame
    inner: std::sync::Mutex<CaptureFrames<BufReader<File>>>,
}

#[pymethods]
impl PyPcapFrames {
    /// `sensor`: "auto" (from the first data packet's size), "VLP-16" or "RS-16". `port`: UDP
    /// destination port of the data packets (default 2368 VLP-16, 6699 RS-16; RS-16 DIFOP on 7788
    /// is always read).
    #[new]
    #[pyo3(signature = (path, sensor = "auto", port = None, calibration = None))]
    fn py_new(
        path: std::path::PathBuf,
        sensor: &str,
        port: Option<i128>,
        calibration: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let port: Option<u16> = port.map(|v| unsigned("port", v)).transpose()?;
        let s = if sensor.eq_ignore_ascii_case("auto") { None } else { Some(sensor_of(sensor)?) };
        let cal = calibration_of(calibration)?;
        let inner = CaptureFrames::open(&path, s, port, cal).py_err()?;
        Ok(PyPcapFrames { inner: std::sync::Mutex::new(inner) })
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&self, py: Python<'_>) -> PyResult<PyFrame> {
        let inner = &self.inner;
        match py.detach(|| lock(inner).next_frame()).py_err()? {
            Some(f) => Ok(PyFrame::wrap(f)),
            None => Err(PyStopIteration::new_err(())),
        }
    }

    /// The sensor ("VLP-16", "RS-16"), or None until detected.
    #[getter]
    fn sensor(&self) -> Option<&'static str> {
        lock(&self.inner).sensor().map(|s| s.name())
    }

    /// Counters: packets, frames, wrong_size, bad_packets, difop, non_udp, other_port, truncated.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        stats_dict(py, &lock(&self.inner).stats())
    }
}

/// The lock of a shared reader (a panic while it was held cannot leave it half-updated: the
/// readers only return errors, so a poisoned lock is taken as it is).
fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Decode the packets of one scan (e.g. a ROS VelodyneScan) into one frame, without cutting at
/// the azimuth wrap. `stamps`: capture time per packet (seconds), or None.
#[pyfunction]
#[pyo3(signature = (packets, stamps = None, sensor = "VLP-16", calibration = None))]
fn decode_scan(
    py: Python<'_>,
    packets: &Bound<'_, PyAny>,
    stamps: Option<&Bound<'_, PyAny>>,
    sensor: &str,
    calibration: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyFrame> {
    let s = sensor_of(sensor)?;
    let cal = calibration_of(calibration)?;
    let stamps: Vec<f64> = match stamps {
        Some(o) if !o.is_none() => f64_vec(o, "stamps")?,
        _ => Vec::new(),
    };
    let mut held = Vec::new();
    for (i, item) in packets.try_iter()?.enumerate() {
        held.push(payload_of(&item?, || format!("packets[{i}]"))?);
    }
    let slices: Vec<&[u8]> = held.iter().map(|p| p.as_slice()).collect();
    let f = py.detach(|| core_decode_scan(s, cal, &slices, &stamps)).py_err()?;
    Ok(PyFrame::wrap(f))
}

/// Encode a frame as data packets of `sensor` (UDP payloads, 1206 bytes VLP-16, 1248 RS-16).
#[pyfunction]
#[pyo3(signature = (frame, sensor = "VLP-16", calibration = None))]
fn encode_packets<'py>(
    py: Python<'py>,
    frame: &Bound<'py, PyFrame>,
    sensor: &str,
    calibration: Option<&Bound<'py, PyAny>>,
) -> PyResult<Vec<Bound<'py, PyBytes>>> {
    let s = sensor_of(sensor)?;
    let cal = calibration_of(calibration)?;
    let f = &frame.get().inner;
    let packets = py.detach(|| core_encode(f, s, cal.as_ref())).py_err()?;
    Ok(packets.iter().map(|p| PyBytes::new(py, &p.payload)).collect())
}

/// Write frames as a pcap of `sensor` packets (Ethernet/IPv4/UDP); returns the packets written.
#[pyfunction]
#[pyo3(signature = (path, frames, sensor = "VLP-16", calibration = None))]
fn write_pcap(
    py: Python<'_>,
    path: std::path::PathBuf,
    frames: &Bound<'_, PyAny>,
    sensor: &str,
    calibration: Option<&Bound<'_, PyAny>>,
) -> PyResult<u64> {
    let s = sensor_of(sensor)?;
    let cal = calibration_of(calibration)?;
    let mut held: Vec<Bound<'_, PyFrame>> = Vec::new();
    for item in frames.try_iter()? {
        let item = item?;
        let f = item
            .cast_into::<PyFrame>()
            .map_err(|e| input_error("frames", "an iterable of glassrs.Frame", e.to_string()))?;
        held.push(f);
    }
    let refs: Vec<&glassrs_core::Frame> = held.iter().map(|b| &b.get().inner).collect();
    py.detach(|| core_write_pcap(&path, refs, s, cal.as_ref())).py_err()
}

/// The factory calibration of `sensor`: {"elevation_deg": list, "azimuth_offset_deg": list}
/// by laser id.
#[pyfunction]
#[pyo3(signature = (sensor = "VLP-16"))]
fn default_calibration<'py>(py: Python<'py>, sensor: &str) -> PyResult<Bound<'py, PyDict>> {
    let c = sensor_of(sensor)?.default_calibration();
    let d = PyDict::new(py);
    d.set_item("elevation_deg", c.elevation_deg)?;
    d.set_item("azimuth_offset_deg", c.azimuth_offset_deg)?;
    Ok(d)
}
