//! Conversions between Python values and the library's types.

use numpy::PyReadonlyArray2;
use pqs_filter::{Detection, PixelBox};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use roc_core::Map;

use crate::errors::warn_user;
use roc_core::camera::Intrinsics;

/// `name` parsed as the value of `T` it names (a mode, a relation model, a route…); an unknown
/// name raises `ValueError` with the parser's message, which lists the names there are.
pub fn parse_name<T>(name: &str) -> PyResult<T>
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    name.parse()
        .map_err(|e: T::Err| PyValueError::new_err(e.to_string()))
}

/// A JSON value as the Python object `json.loads` makes of it.
pub fn json_to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Detections from a list of dicts (`landmark`, `bbox` = `[u_min, v_min, u_max, v_max]`,
/// optional `center` = `[x, y, z]` in the optical frame, optional `score`) or from a float
/// array of rows `[landmark index, u_min, v_min, u_max, v_max(, x, y, z)]`.
pub fn detections(map: &Map, obj: &Bound<'_, PyAny>) -> PyResult<Vec<Detection>> {
    if let Ok(list) = obj.cast::<PyList>() {
        return list
            .iter()
            .map(|d| {
                let d = detection_of_dict(&d)?;
                // Perception skips an id the map does not have, as `pqs replay` does (a
                // detector may see other things); a misspelt one should not go unnoticed.
                if map.landmark_index(&d.landmark).is_none() {
                    let ids: Vec<&str> = map.landmarks().iter().map(|l| l.id.as_str()).collect();
                    let text = format!(
                        "detection of {:?} skipped: no such landmark in the map (its landmarks: {})",
                        d.landmark,
                        ids.join(", ")
                    );
                    warn_user(obj.py(), &text)?;
                }
                Ok(d)
            })
            .collect();
    }
    if let Ok(array) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let a = array.as_array();
        let cols = a.ncols();
        if cols != 5 && cols != 8 {
            return Err(PyValueError::new_err(format!(
                "detections array must have 5 or 8 columns (landmark index, u_min, v_min, u_max, v_max[, x, y, z]), got {cols}"
            )));
        }
        let lm = map.landmarks();
        let mut out = Vec::with_capacity(a.nrows());
        for row in a.rows() {
            let k = row[0];
            let id = (k >= 0.0 && k.fract() == 0.0)
                .then(|| lm.get(k as usize))
                .flatten()
                .ok_or_else(|| {
                    PyValueError::new_err(format!("no landmark of index {k} in the map"))
                })?;
            out.push(Detection {
                landmark: id.id.clone(),
                bbox: PixelBox {
                    u_min: row[1],
                    v_min: row[2],
                    u_max: row[3],
                    v_max: row[4],
                },
                center_optical: (cols == 8).then(|| [row[5], row[6], row[7]]),
                score: 1.0,
            });
        }
        return Ok(out);
    }
    Err(PyTypeError::new_err(
        "detections must be a list of dicts or a float64 array of shape (n, 5) or (n, 8)",
    ))
}

/// The keys of a detection dict.
const DETECTION_KEYS: [&str; 4] = ["landmark", "bbox", "center", "score"];

fn detection_of_dict(d: &Bound<'_, PyAny>) -> PyResult<Detection> {
    let py = d.py();
    let d = d
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("each detection must be a dict"))?;
    let missing = |key: &str| PyValueError::new_err(format!("a detection has no {key:?}"));
    // A misspelt optional key ("centre") would otherwise drop the depth without a word.
    for key in d.keys() {
        let key: String = key.str()?.extract()?;
        if !DETECTION_KEYS.contains(&key.as_str()) {
            let text = format!(
                "detection key {key:?} ignored: a detection has {}",
                DETECTION_KEYS.join(", ")
            );
            warn_user(py, &text)?;
        }
    }
    let landmark: String = d
        .get_item(intern!(py, "landmark"))?
        .ok_or_else(|| missing("landmark"))?
        .extract()?;
    let [u_min, v_min, u_max, v_max]: [f64; 4] = d
        .get_item(intern!(py, "bbox"))?
        .ok_or_else(|| missing("bbox"))?
        .extract()?;
    let center_optical: Option<[f64; 3]> = match d.get_item(intern!(py, "center"))? {
        Some(c) if !c.is_none() => Some(c.extract()?),
        _ => None,
    };
    let score: f64 = match d.get_item(intern!(py, "score"))? {
        Some(s) if !s.is_none() => s.extract()?,
        _ => 1.0,
    };
    Ok(Detection {
        landmark,
        bbox: PixelBox {
            u_min,
            v_min,
            u_max,
            v_max,
        },
        center_optical,
        score,
    })
}

/// Camera intrinsics from a dict `fx, fy, cx, cy, width, height` (CameraInfo's K and size).
pub fn intrinsics(d: &Bound<'_, PyAny>) -> PyResult<Intrinsics> {
    let d = d
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("camera must be a dict fx, fy, cx, cy, width, height"))?;
    let f = |key: &str| -> PyResult<f64> {
        d.get_item(key)?
            .ok_or_else(|| PyValueError::new_err(format!("camera has no {key:?}")))?
            .extract()
    };
    let u = |key: &str| -> PyResult<u32> {
        d.get_item(key)?
            .ok_or_else(|| PyValueError::new_err(format!("camera has no {key:?}")))?
            .extract()
    };
    Ok(Intrinsics {
        fx: f("fx")?,
        fy: f("fy")?,
        cx: f("cx")?,
        cy: f("cy")?,
        width: u("width")?,
        height: u("height")?,
    })
}
