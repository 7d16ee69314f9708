//! Bindings: io — organising unordered clouds into frames, sensor elevation tables, the live UDP
//! receiver. The algorithms live in `glassrs_core::{organize, udp}`.

use std::time::Duration;

use glassrs_core::frame::organize::{self as organize, Cloud, Columns, OrganizeOptions};
use glassrs_core::io::udp::{UdpConfig, UdpReceiver};
use numpy::{PyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::convert::{array_of, expect_ndim, to_vec, unsigned};
use crate::errors::{input_error, IntoPyResult};
use crate::frame::PyFrame;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(organize_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(elevation_table, m)?)?;
    m.add_class::<PyUdpReceiver>()?;
    Ok(())
}

/// A 1-D float32 array as a slice: borrowed when contiguous, else copied once.
fn f32_column<'py>(obj: &Bound<'py, PyAny>, name: &str, n: Option<usize>) -> PyResult<Vec<f32>> {
    let a = array_of::<f32>(obj, name, "float32")?;
    expect_ndim(&a, name, &[1])?;
    if let Some(n) = n {
        if a.len() != n {
            return Err(input_error(name, format!("{n} values (one per point, like x)"), a.len()));
        }
    }
    Ok(to_vec(&a.as_array()))
}

fn index_column(obj: &Bound<'_, PyAny>, name: &str, n: usize, below: usize) -> PyResult<Vec<i64>> {
    let a = array_of::<i64>(obj, name, "int64")?;
    expect_ndim(&a, name, &[1])?;
    if a.len() != n {
        return Err(input_error(name, format!("{n} values (one per point, like x)"), a.len()));
    }
    let v = to_vec(&a.as_array());
    if let Some((i, &bad)) = v.iter().enumerate().find(|(_, &r)| r < 0 || r as u64 >= below as u64) {
        return Err(input_error(
            &format!("{name}[{i}]"),
            format!("an index in 0..{}", below.saturating_sub(1)),
            bad,
        ));
    }
    Ok(v)
}

/// Organise an unordered cloud into a Frame (see `docs/io.md` for every rule). Returns the frame and
/// a report dict: ring_of_row, reordered, placed, no_return, duplicates, unmatched.
#[pyfunction]
#[pyo3(signature = (x, y, z, *, rings, intensity=None, ring=None, time=None, column=None, columns=None,
                    resolution_deg=0.2, elevation_table_deg=None, returns=1, timestamp=0.0))]
#[allow(clippy::too_many_arguments)]
fn organize_cloud<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    y: &Bound<'py, PyAny>,
    z: &Bound<'py, PyAny>,
    rings: i128,
    intensity: Option<&Bound<'py, PyAny>>,
    ring: Option<&Bound<'py, PyAny>>,
    time: Option<&Bound<'py, PyAny>>,
    column: Option<&Bound<'py, PyAny>>,
    columns: Option<i128>,
    resolution_deg: f64,
    elevation_table_deg: Option<&Bound<'py, PyAny>>,
    returns: i128,
    timestamp: f64,
) -> PyResult<(PyFrame, Bound<'py, PyDict>)> {
    let rings: usize = unsigned("rings", rings)?;
    let columns: Option<usize> = columns.map(|v| unsigned("columns", v)).transpose()?;
    let returns: usize = unsigned("returns", returns)?;
    let xs = f32_column(x, "x", None)?;
    let n = xs.len();
    let ys = f32_column(y, "y", Some(n))?;
    let zs = f32_column(z, "z", Some(n))?;
    let inten = intensity.map(|o| f32_column(o, "intensity", Some(n))).transpose()?;
    let times = time.map(|o| f32_column(o, "time", Some(n))).transpose()?;
    if rings == 0 || rings > u16::MAX as usize {
        return Err(input_error("rings", "1 to 65535", rings));
    }
    let ring_ids: Option<Vec<u16>> = ring
        .map(|o| index_column(o, "ring", n, rings).map(|v| v.into_iter().map(|r| r as u16).collect()))
        .transpose()?;
    let cols: Option<Vec<u32>> = match column {
        Some(o) => {
            let c = columns
                .ok_or_else(|| input_error("columns", "the column count when column= is given", "None"))?;
            Some(index_column(o, "column", n, c)?.into_iter().map(|v| v as u32).collect())
        }
        None => None,
    };
    let table = elevation_table_deg.map(|o| f32_column(o, "elevation_table_deg", None)).transpose()?;
    let opts = OrganizeOptions {
        rings,
        columns: match columns {
            Some(c) => Columns::Count(c),
            None => Columns::ResolutionDeg(resolution_deg),
        },
        columns_given: if cols.is_some() { columns } else { None },
        elevation_table_deg: table,
        returns,
        timestamp,
    };
    let (frame, rep) = py
        .detach(|| {
            let cloud = Cloud {
                x: &xs,
                y: &ys,
                z: &zs,
                intensity: inten.as_deref(),
                ring: ring_ids.as_deref(),
                time: times.as_deref(),
                column: cols.as_deref(),
            };
            organize::organize(&cloud, &opts)
        })
        .py_err()?;
    let d = PyDict::new(py);
    d.set_item("ring_of_row", PyArray1::from_vec(py, rep.ring_of_row))?;
    d.set_item("reordered", rep.reordered)?;
    d.set_item("placed", rep.placed)?;
    d.set_item("no_return", rep.no_return)?;
    d.set_item("duplicates", rep.duplicates)?;
    d.set_item("unmatched", rep.unmatched)?;
    Ok((PyFrame::wrap(frame), d))
}

/// Elevation table (degrees, float32, indexed by laser id) of "VLP-16" or "RS-16".
#[pyfunction]
fn elevation_table<'py>(py: Python<'py>, sensor: &str) -> PyResult<Bound<'py, PyArray1<f32>>> {
    Ok(PyArray1::from_vec(py, organize::elevation_table(sensor).py_err()?))
}

/// Live UDP receiver: a Rust thread reads datagrams into a bounded queue (oldest dropped and
/// counted when full). `address` is "HOST:PORT" (port 0 picks a free port).
#[pyclass(name = "UdpReceiver", module = "glassrs._core", frozen)]
pub struct PyUdpReceiver {
    inner: UdpReceiver,
}

#[pymethods]
impl PyUdpReceiver {
    #[new]
    #[pyo3(signature = (address, *, capacity=1024, max_datagram=2048, poll=0.05))]
    fn py_new(address: &str, capacity: i128, max_datagram: i128, poll: f64) -> PyResult<Self> {
        let capacity: usize = unsigned("capacity", capacity)?;
        let max_datagram: usize = unsigned("max_datagram", max_datagram)?;
        if !(poll.is_finite() && poll > 0.0 && poll <= 10.0) {
            return Err(input_error("poll", "seconds in (0, 10]", poll));
        }
        let cfg = UdpConfig { capacity, max_datagram, poll: Duration::from_secs_f64(poll) };
        Ok(PyUdpReceiver { inner: UdpReceiver::bind(address, &cfg).py_err()? })
    }

    /// The next datagram as (payload, arrival time in s since the epoch), or None after `timeout` s
    /// (None = wait until one comes or the receiver is closed). Releases the GIL while waiting.
    #[pyo3(signature = (timeout=None))]
    fn recv<'py>(
        &self,
        py: Python<'py>,
        timeout: Option<f64>,
    ) -> PyResult<Option<(Bound<'py, PyBytes>, f64)>> {
        let t = match timeout {
            None => Duration::from_secs(365 * 24 * 3600),
            Some(t) if t.is_finite() && t >= 0.0 => Duration::from_secs_f64(t.min(1e7)),
            Some(t) => return Err(input_error("timeout", "seconds ≥ 0 or None", t)),
        };
        // wait in slices so that Ctrl-C reaches Python
        let slice = Duration::from_millis(100);
        let mut left = t;
        loop {
            let step = left.min(slice);
            let got = py.detach(|| self.inner.recv_timeout(step)).py_err()?;
            if let Some(d) = got {
                return Ok(Some((PyBytes::new(py, &d.payload), d.timestamp)));
            }
            left = left.saturating_sub(step);
            if left.is_zero() || !self.inner.running() {
                // a stopped receiver may still hold queued datagrams
                return Ok(self
                    .inner
                    .recv_timeout(Duration::ZERO)
                    .py_err()?
                    .map(|d| (PyBytes::new(py, &d.payload), d.timestamp)));
            }
            py.check_signals()?;
        }
    }

    /// Counters: received, dropped (queue full, oldest first), truncated, bytes, queued.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("received", s.received)?;
        d.set_item("dropped", s.dropped)?;
        d.set_item("truncated", s.truncated)?;
        d.set_item("bytes", s.bytes)?;
        d.set_item("queued", s.queued)?;
        Ok(d)
    }

    /// (host, port) actually bound.
    #[getter]
    fn local_addr(&self) -> (String, u16) {
        let a = self.inner.local_addr();
        (a.ip().to_string(), a.port())
    }

    /// Queue capacity in datagrams.
    #[getter]
    fn capacity(&self) -> usize {
        self.inner.capacity()
    }

    /// True until closed (or a socket error ended the thread).
    #[getter]
    fn running(&self) -> bool {
        self.inner.running()
    }

    /// Stop the thread and close the socket; queued datagrams stay readable.
    fn close(&self, py: Python<'_>) {
        py.detach(|| self.inner.stop());
    }

    fn __enter__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, py: Python<'_>, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close(py);
        false
    }

    fn __repr__(&self) -> String {
        let s = self.inner.stats();
        format!(
            "UdpReceiver({}, received={}, dropped={}, queued={})",
            self.inner.local_addr(),
            s.received,
            s.dropped,
            s.queued
        )
    }
}
