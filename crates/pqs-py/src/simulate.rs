//! `pqs.simulate`: record a log of the paper's robot on a map.

use std::path::PathBuf;
use std::sync::Arc;

use indicatif::ProgressBar;
use pqs_log::files::AtomicFile;
use pqs_log::files::load_qualitative_map;
use pqs_log::progress::frame_progress;
use pqs_log::{LIBRARY, LogWriter};
use pqs_sim::flags::{SimFlags, check_route, sim_options};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::parse_name;
use crate::errors::{BindingError, to_py};
use crate::map::PyMap;

/// Simulates the robot on `map` (a `Map`, or a map file derived at 0.05 m as the CLI's
/// default) as `pqs simulate` does and writes the MCAP log to `path`;
/// the same seed writes the same bytes. Returns a summary: `frames`, `messages`, `objects`
/// (frames with 0/1/2/3+ landmarks), `bytes`. `route` is `"tour"` (default) or `"loops"`
/// (the paper's); anything else raises `ValueError`.
#[pyfunction]
#[pyo3(signature = (map, path, seed = 1, runs = 1, duration = 60.0, people_per_minute = 2.0, loop_radius = None, veer_deg = None, miss_rate = None, min_visible = None, trajectory = None, progress = false, route = "tour"))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    path: PathBuf,
    seed: u64,
    runs: u32,
    duration: f64,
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
    let flags = SimFlags {
        route,
        seed,
        runs,
        duration,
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
            let writer = LogWriter::new(out.file(), LIBRARY)?;
            let (_, summary) = pqs_sim::simulate(qmap, &options, writer, |share| {
                bar.set_position((share * 1000.0) as u64)
            })?;
            bar.finish_and_clear();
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
