//! `pqs.simulate`: record a log of the paper's robot on a map.

use std::path::PathBuf;
use std::sync::Arc;

use indicatif::ProgressBar;
use pqs_log::files::AtomicFile;
use pqs_log::files::load_qualitative_map;
use pqs_log::progress::frame_progress;
use pqs_log::{LIBRARY, LogWriter};
use pqs_sim::flags::{SimFlags, check_route, sim_options};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::parse_name;
use crate::errors::{BindingError, to_py};
use crate::map::PyMap;

/// Simulates the robot on `map` (a `Map`, or a map file derived at 0.05 m as the CLI's
/// default) as `pqs simulate` does and writes the MCAP log to `path`;
/// the same seed writes the same bytes. Returns a summary: `frames`, `messages`, `objects`
/// (frames with 0/1/2/3+ landmarks), `bytes`. `route` is `"tour"` (default) or `"loops"`
/// (the paper's); anything else raises `ValueError`. A `trajectory` file sets the route and its
/// length: `runs` and `duration` (default 1 run of 60 s) cannot be given with it. Ctrl-C stops
/// the run and leaves no file.
#[pyfunction]
#[pyo3(signature = (map, path, seed = 1, runs = None, duration = None, people_per_minute = 2.0, loop_radius = None, veer_deg = None, miss_rate = None, min_visible = None, trajectory = None, progress = false, route = "tour"))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    path: PathBuf,
    seed: u64,
    runs: Option<u32>,
    duration: Option<f64>,
    people_per_minute: f64,
    loop_radius: Option<(f64, f64)>,
    veer_deg: Option<f64>,
    miss_rate: Option<f64>,
    min_visible: Option<f64>,
    trajectory: Option<PathBuf>,
    progress: bool,
    route: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let route = parse_name(route)?;
    // As `pqs simulate`, where the flags conflict: a trajectory has its own length.
    if trajectory.is_some() && (runs.is_some() || duration.is_some()) {
        return Err(PyValueError::new_err(
            "runs and duration cannot be given with trajectory: the trajectory sets the run",
        ));
    }
    let defaults = SimFlags::default();
    let flags = SimFlags {
        route,
        seed,
        runs: runs.unwrap_or(defaults.runs),
        duration: duration.unwrap_or(defaults.duration),
        trajectory,
        people_per_minute,
        loop_radius: loop_radius.map(|(a, b)| [a, b]),
        veer_deg,
        miss_rate,
        min_visible,
    };
    let qmap = match map.cast::<PyMap>() {
        Ok(m) => Arc::clone(&m.get().qmap),
        Err(_) => {
            let p: PathBuf = map.extract()?;
            let q = py
                .detach(|| load_qualitative_map(&p, roc_core::DeriveOptions::default()))
                .map_err(to_py)?;
            Arc::new(q)
        }
    };
    let qmap = &qmap;
    let (summary, bytes) = py
        .detach(|| -> Result<_, BindingError> {
            let options = sim_options(&flags)?;
            check_route(qmap, &options)?;
            let mut out = AtomicFile::create(&path)?;
            let bar = if progress {
                frame_progress()
            } else {
                ProgressBar::hidden()
            };
            let file = Interruptible::new(out.file());
            let interrupt = Arc::clone(&file.interrupt);
            let simulated = LogWriter::new(file, LIBRARY).and_then(|writer| {
                pqs_sim::simulate(qmap, &options, writer, |share| {
                    bar.set_position((share * 1000.0) as u64)
                })
            });
            bar.finish_and_clear();
            // Ctrl-C surfaces as the write error it caused: raise the KeyboardInterrupt itself
            // (the unfinished file is dropped uncommitted).
            if let Some(e) = interrupt.lock().map_or(None, |mut i| i.take()) {
                return Err(BindingError::Python(e));
            }
            let (_, summary) = simulated?;
            out.commit()?;
            let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            Ok((summary, bytes))
        })
        .map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("frames", summary.frames)?;
    d.set_item("messages", summary.messages)?;
    d.set_item("objects", summary.objects)?;
    d.set_item("bytes", bytes)?;
    Ok(d)
}

/// A log's writer that looks for Ctrl-C (Python's pending signals) every [`SIGNAL_CHECK_BYTES`]
/// written: the simulation runs without the GIL, so Python cannot interrupt it otherwise.
struct Interruptible<W> {
    inner: W,
    since_check: usize,
    /// The exception a signal handler raised (KeyboardInterrupt), once one did.
    interrupt: Arc<std::sync::Mutex<Option<PyErr>>>,
}

/// Bytes written between two looks at Python's signals: a few milliseconds of simulation.
const SIGNAL_CHECK_BYTES: usize = 1 << 18;

impl<W> Interruptible<W> {
    fn new(inner: W) -> Self {
        Interruptible {
            inner,
            since_check: 0,
            interrupt: Arc::default(),
        }
    }
}

impl<W: std::io::Write> std::io::Write for Interruptible<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.since_check += buf.len();
        if self.since_check >= SIGNAL_CHECK_BYTES {
            self.since_check = 0;
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                if let Ok(mut slot) = self.interrupt.lock() {
                    *slot = Some(e);
                }
                return Err(std::io::Error::other("interrupted"));
            }
        }
        self.inner.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl<W: std::io::Seek> std::io::Seek for Interruptible<W> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}
