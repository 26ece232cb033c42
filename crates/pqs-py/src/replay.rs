//! `pqs.replay`: a log through perception, PP and the filters, per-frame results as arrays.

use std::path::PathBuf;
use std::sync::Arc;

use indicatif::ProgressBar;
use numpy::{PyArray1, ToPyArray};
use pqs_engine::LocalizerOptions;
use pqs_engine::modes_of;
use pqs_filter::Mode;
use pqs_log::files::{load_models, open_log};
use pqs_log::progress::byte_progress;
use pqs_log::replay::{Replay, ReplayOptions};
use pqs_log::replay::{drive, report_json};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::json_to_py;
use crate::errors::{BindingError, to_py};
use crate::map::PyMap;

/// The per-frame results of a replay, and its report.
#[pyclass(module = "pqs", name = "Replay", frozen)]
pub struct PyReplay {
    /// Frame times, s since the epoch (float64).
    #[pyo3(get)]
    time: Py<PyArray1<f64>>,
    /// Run of each frame (a new run after a gap in the detections), int64.
    #[pyo3(get)]
    run: Py<PyArray1<i64>>,
    /// The true region scored against, an index into `regions` (-1: unknown), int64.
    #[pyo3(get)]
    truth: Py<PyArray1<i64>>,
    /// The ground truth as published (`R3`, `N17`, … or empty), one str per frame.
    #[pyo3(get)]
    truth_id: Vec<String>,
    /// PP's answer, an index into `regions` (-1: no evidence), int64.
    #[pyo3(get)]
    pp: Py<PyArray1<i64>>,
    /// Each mode's most probable region per frame (index into `regions`), by mode name.
    #[pyo3(get)]
    outputs: Py<PyDict>,
    /// Landmarks detected per frame, uint8.
    #[pyo3(get)]
    objects: Py<PyArray1<u8>>,
    /// The modes run, in output order (paper mode first).
    #[pyo3(get)]
    modes: Vec<String>,
    /// The mapped regions' ids: what the index arrays index.
    #[pyo3(get)]
    regions: Vec<String>,
    /// The report JSON (`pqs replay --report`) as a dict.
    #[pyo3(get)]
    report: Py<PyAny>,
}

#[pymethods]
impl PyReplay {
    /// The number of frames.
    fn __len__(&self, py: Python<'_>) -> usize {
        self.time.bind(py).len().unwrap_or(0)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Replay(frames={}, modes={:?})",
            self.__len__(py),
            self.modes
        )
    }
}

#[derive(Default)]
struct Columns {
    time: Vec<f64>,
    run: Vec<i64>,
    truth: Vec<i64>,
    truth_id: Vec<String>,
    pp: Vec<i64>,
    outputs: Vec<Vec<i64>>,
    objects: Vec<u8>,
}

/// Frames replayed between two looks at Python's signals (about 10 ms of replay).
const SIGNAL_CHECK_FRAMES: usize = 1024;

/// A fault of the log: whether it is damage (frames before it are good), and the error.
type Fault = (bool, BindingError);

fn index(r: Option<usize>) -> i64 {
    r.map_or(-1, |r| r as i64)
}

/// Replays `path` as `pqs replay` does; `mode` is its `--filter` value; `map` (a `Map`, used
/// as derived, or a map file) replaces the map stored in the log; `models` is a file from
/// `pqs fit`; `resolution` and `relations` are those of deriving a map read from a file or the
/// log (a `Map` of other relations raises `ValueError`). Ctrl-C stops the replay.
/// A damaged log raises `LogError` with the CLI's message; its `replay` attribute holds the
/// results of the frames before the fault.
#[pyfunction]
#[allow(clippy::too_many_arguments)] // Python keyword arguments, as `pqs replay` flags
#[pyo3(signature = (path, map = None, mode = "best", models = None, resolution = 0.05, progress = false, relations = None))]
pub fn replay(
    py: Python<'_>,
    path: PathBuf,
    map: Option<&Bound<'_, PyAny>>,
    mode: &str,
    models: Option<PathBuf>,
    resolution: f64,
    progress: bool,
    relations: Option<&str>,
) -> PyResult<PyReplay> {
    let derive = crate::map::derive_options(resolution, relations)?;
    // A `Map` is used as derived; a path is read (and derived at `resolution`).
    let (map, qmap) = match map {
        None => (None, None),
        Some(m) => match m.cast::<PyMap>() {
            Ok(m) => {
                let qmap = &m.get().qmap;
                // A derived map's relations are fixed: another model needs another derivation.
                if let Some(asked) = derive.relations
                    && asked != qmap.relations()
                {
                    return Err(PyValueError::new_err(format!(
                        "map was derived with relations={:?}, but relations={:?} was asked: pass Map.load(path, relations={:?}), or a map file",
                        qmap.relations().to_string(),
                        asked.to_string(),
                        asked.to_string()
                    )));
                }
                (None, Some(Arc::clone(qmap)))
            }
            Err(_) => {
                let p: PathBuf = m.extract()?;
                let loaded = py.detach(|| pqs_log::files::load_map(&p)).map_err(to_py)?;
                (Some(loaded), None)
            }
        },
    };
    // `--filter`'s values: a mode, or every mode.
    let chosen = match mode {
        "all" => None,
        name => Some(name.parse::<Mode>().map_err(|e| {
            PyValueError::new_err(format!("unknown --filter {name:?}: {e}, or all"))
        })?),
    };
    let log_name = path.display().to_string();
    let (replay, cols, fault) = py
        .detach(
            move || -> Result<(Replay, Columns, Option<Fault>), BindingError> {
                let models = models.as_deref().map(load_models).transpose()?;
                let modes = modes_of(chosen, models.is_some());
                let (file, size) = open_log(&path)?;
                let mut replay = Replay::new(ReplayOptions {
                    map,
                    qmap,
                    derive,
                    localizer: LocalizerOptions {
                        modes: modes.clone(),
                        models,
                        ..LocalizerOptions::default()
                    },
                    ..ReplayOptions::default()
                })
                .map_err(|e| BindingError::in_log(path.display().to_string(), e))?;
                let bar = if progress {
                    let b = byte_progress(size);
                    b.set_message("replay");
                    b
                } else {
                    ProgressBar::hidden()
                };
                let mut cols = Columns {
                    outputs: vec![Vec::new(); modes.len()],
                    ..Columns::default()
                };
                let fault = drive(
                    file,
                    &mut replay,
                    |b| bar.set_position(b),
                    |_, _, frame| {
                        // The replay runs without the GIL: look at Python's signals now and
                        // then, so Ctrl-C stops it (a few milliseconds of frames apart).
                        if frame.is_some() && cols.time.len().is_multiple_of(SIGNAL_CHECK_FRAMES) {
                            Python::attach(|py| py.check_signals())?;
                        }
                        if let Some(f) = frame {
                            cols.time.push(f.time_ns as f64 * 1e-9);
                            cols.run.push(i64::from(f.run));
                            cols.truth.push(index(f.truth));
                            cols.truth_id.push(f.truth_id.clone());
                            cols.pp.push(index(f.pp));
                            for (c, &o) in cols.outputs.iter_mut().zip(&f.outputs) {
                                c.push(o as i64);
                            }
                            cols.objects.push(f.objects);
                        }
                        Ok::<(), PyErr>(())
                    },
                );
                let fault = match fault {
                    Ok(fault) => fault,
                    Err(interrupt) => {
                        bar.finish_and_clear();
                        return Err(BindingError::Python(interrupt));
                    }
                };
                bar.finish_and_clear();
                // As `pqs replay` says it: the log's name, then what went wrong.
                let fault = fault.map(|e| {
                    let damaged = e.is_damage();
                    (damaged, BindingError::in_log(path.display().to_string(), e))
                });
                Ok((replay, cols, fault))
            },
        )
        .map_err(to_py)?;
    let fault = match fault {
        None => None,
        Some((false, e)) => return Err(to_py(e)),
        // A damaged log: the frames before the fault go with the error, as the CLI still
        // tabulates them.
        Some((true, e)) if replay.frames() == 0 => return Err(to_py(e)),
        Some((true, e)) => Some(e),
    };
    // As `pqs replay`: tables of nothing are an error, a log scored nowhere a warning.
    if fault.is_none()
        && let Some(why) = replay.nothing_usable()
    {
        return Err(crate::errors::LogError::new_err(format!(
            "{log_name}: {why}"
        )));
    }
    if replay.nothing_scored() {
        crate::errors::warn_user(
            py,
            "no frame could be scored: the log's true positions lie in no mapped region of this map",
        )?;
    }
    let fault_text = fault.as_ref().map(|e| pqs_log::error::error_line(e));
    let result = results(py, &replay, cols, &log_name, fault_text.as_deref())?;
    match fault {
        None => Ok(result),
        Some(e) => {
            let err = to_py(e);
            err.value(py).setattr("replay", Py::new(py, result)?)?;
            Err(err)
        }
    }
}

/// The Python object of a replay's results.
fn results(
    py: Python<'_>,
    replay: &Replay,
    cols: Columns,
    log_name: &str,
    fault: Option<&str>,
) -> PyResult<PyReplay> {
    let report = match replay.report() {
        Some(r) => {
            // As the CLI's `--report`: a damaged log's report says so.
            let mut json = report_json(replay, &r, log_name);
            json["fault"] = fault.map_or(serde_json::Value::Null, |f| serde_json::json!(f));
            json_to_py(py, &json)?.unbind()
        }
        None => py.None(),
    };
    let outputs = PyDict::new(py);
    for (m, c) in replay.modes().iter().zip(&cols.outputs) {
        outputs.set_item(m.name(), c.to_pyarray(py))?;
    }
    let regions = replay.qmap().map_or_else(Vec::new, |q| {
        q.mapped_regions().iter().map(|r| r.id.clone()).collect()
    });
    Ok(PyReplay {
        time: cols.time.to_pyarray(py).unbind(),
        run: cols.run.to_pyarray(py).unbind(),
        truth: cols.truth.to_pyarray(py).unbind(),
        truth_id: cols.truth_id,
        pp: cols.pp.to_pyarray(py).unbind(),
        outputs: outputs.unbind(),
        objects: cols.objects.to_pyarray(py).unbind(),
        modes: replay.modes().iter().map(|m| m.name().to_owned()).collect(),
        regions,
        report,
    })
}
