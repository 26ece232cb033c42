//! `pqs.learn_map`: `pqs map learn` from Python.

use std::path::PathBuf;
use std::sync::Arc;

use pqs_learn::{LearnOptions, MapFileOptions};
use pqs_log::learn::{DEFAULT_CAMERA_YAW, DEFAULT_MOUNT_HEIGHT, LearnLogOptions, learn_from_log};
use pyo3::prelude::*;
use roc_core::camera::Intrinsics;
use roc_core::{Map, QualitativeMap};

use crate::errors::{BindingError, to_py};
use crate::map::{PyMap, derive_options};

/// Learns a map from a log's odometry and depth detections (`pqs map learn`) and derives its
/// regions; `relations` and `resolution` as for `Map.load`; `polygons=False` writes every
/// footprint as a box; `camera_yaw_deg` and `mount_height` default to the log's `/tf_static`,
/// else 90 and 0.45, as the CLI's. What the CLI prints as `warning:` lines is issued as
/// `UserWarning`s.
#[pyfunction]
#[pyo3(signature = (log, camera_yaw_deg = None, mount_height = None, robot_radius = 0.25, max_range = 8.0, min_keyframes = 5, relations = "observable", resolution = 0.05, name = "learned", polygons = true))]
#[allow(clippy::too_many_arguments)]
pub fn learn_map(
    py: Python<'_>,
    log: PathBuf,
    camera_yaw_deg: Option<f64>,
    mount_height: Option<f64>,
    robot_radius: f64,
    max_range: f64,
    min_keyframes: usize,
    relations: &str,
    resolution: f64,
    name: &str,
    polygons: bool,
) -> PyResult<PyMap> {
    // As the CLI checks its flags: NaN reached the solver and panicked.
    pqs_log::learn::check_learn_settings(
        [
            mount_height.unwrap_or(DEFAULT_MOUNT_HEIGHT),
            robot_radius,
            max_range,
            camera_yaw_deg.unwrap_or(DEFAULT_CAMERA_YAW.to_degrees()),
        ],
        [
            "mount_height",
            "robot_radius",
            "max_range",
            "camera_yaw_deg",
        ],
    )
    .map_err(pyo3::exceptions::PyValueError::new_err)?;
    let derive = derive_options(resolution, Some(relations))?;
    let log_options = LearnLogOptions {
        detections_topic: None,
        odometry_topic: None,
        camera_info_topic: None,
        camera_yaw: camera_yaw_deg.map(f64::to_radians),
        mount_height,
        fallback_intrinsics: Intrinsics::from_camera(&roc_core::Camera::default()),
    };
    let learn_options = LearnOptions {
        min_keyframes: min_keyframes.max(1),
        polygons,
        ..LearnOptions::default()
    };
    let file_options = MapFileOptions {
        name: name.to_owned(),
        robot_radius,
        max_range,
        relations: derive.relations.unwrap_or_default(),
        ..MapFileOptions::default()
    };
    let (qmap, warnings) = py
        .detach(|| -> Result<(QualitativeMap, Vec<String>), BindingError> {
            let (file, _) = pqs_log::files::open_log(&log)?;
            // Named as `pqs map learn` names it in the file's header: by its file name.
            let source = log.file_name().map_or_else(
                || log.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            let outcome = learn_from_log(
                std::io::BufReader::new(file),
                &source,
                &log_options,
                &learn_options,
                &file_options,
                |_| {},
            )
            .map_err(|e| {
                BindingError::in_log(format!("cannot learn a map from {}", log.display()), e)
            })?;
            let map = Map::from_toml(&outcome.toml)?;
            let warnings = outcome.warnings(learn_options.min_keyframes);
            Ok((QualitativeMap::derive_with(map, derive)?, warnings))
        })
        .map_err(to_py)?;
    // What `pqs map learn` prints as `warning:` lines, as Python warnings.
    for warning in warnings {
        crate::errors::warn_user(py, &warning)?;
    }
    Ok(PyMap {
        qmap: Arc::new(qmap),
    })
}
