//! `pqs map learn LOG -o learned.toml [--svg F] [--truth MAP]`.

use std::fmt::Write as _;
use std::time::Instant;

use super::learn_svg::learned_map_svg;
use anyhow::{Context, Result};
use pqs_learn::{LearnOptions, LeftOut, MapFileOptions, compare};
use pqs_log::files::open_log;
use pqs_log::learn::{DEFAULT_CAMERA_YAW, DEFAULT_MOUNT_HEIGHT, LearnLogOptions, learn_from_log};
use pqs_log::progress::byte_progress;
use roc_core::QualitativeMap;
use roc_core::camera::Intrinsics;

use crate::cli::LearnArgs;
use crate::stdout::{out, outln};
use pqs_log::files::write_atomically;

/// Free points sampled for the signature agreement of `--truth`.
const AGREEMENT_SAMPLES: usize = 4000;

/// Runs `pqs map learn`.
pub fn run(args: LearnArgs) -> Result<()> {
    pqs_log::learn::check_learn_settings(
        [
            args.mount_height.unwrap_or(DEFAULT_MOUNT_HEIGHT),
            args.robot_radius,
            args.max_range,
            args.camera_yaw_deg
                .unwrap_or(DEFAULT_CAMERA_YAW.to_degrees()),
        ],
        [
            "--mount-height",
            "--robot-radius",
            "--max-range",
            "--camera-yaw-deg",
        ],
    )
    .map_err(anyhow::Error::msg)?;
    let truth = match &args.truth {
        Some(p) => Some(pqs_log::files::load_map(p)?),
        None => None,
    };
    let started = Instant::now();
    let (file, size) = open_log(&args.log)?;
    let log_options = LearnLogOptions {
        detections_topic: args.detections_topic.clone(),
        odometry_topic: args.odometry_topic.clone(),
        camera_info_topic: args.camera_info_topic.clone(),
        camera_yaw: args.camera_yaw_deg.map(f64::to_radians),
        mount_height: args.mount_height,
        fallback_intrinsics: Intrinsics::from_camera(&roc_core::Camera::default()),
    };
    let learn_options = LearnOptions {
        min_keyframes: args.min_keyframes.max(1),
        polygons: !args.boxes_only,
        ..LearnOptions::default()
    };
    let name = args.name.clone().unwrap_or_else(|| {
        args.output
            .file_stem()
            .map_or("learned".into(), |s| s.to_string_lossy().into_owned())
    });
    let file_options = MapFileOptions {
        name,
        robot_radius: args.robot_radius,
        max_range: args.max_range,
        relations: args.relations,
        ..MapFileOptions::default()
    };
    let bar = byte_progress(size);
    bar.set_message("learning");
    let source_name = args.log.file_name().map_or_else(
        || args.log.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let outcome = learn_from_log(
        std::io::BufReader::new(file),
        &source_name,
        &log_options,
        &learn_options,
        &file_options,
        |b| bar.set_position(b),
    );
    bar.finish_and_clear();
    let outcome =
        outcome.with_context(|| format!("cannot learn a map from {}", args.log.display()))?;
    let seconds = started.elapsed().as_secs_f64();
    let learned_map = roc_core::Map::from_toml(&outcome.toml).context("the learned map")?;
    // Compared and drawn before anything is written: a command that fails leaves no output.
    let comparison = match (&truth, &args.truth) {
        (Some(t), Some(path)) => Some(
            compare(&learned_map, t, AGREEMENT_SAMPLES, 1)
                .with_context(|| format!("comparing with --truth {}", path.display()))?,
        ),
        _ => None,
    };
    let svg = args.svg.as_ref().map(|_| {
        learned_map_svg(
            &learned_map,
            &outcome.learned,
            truth.as_ref(),
            comparison.as_ref(),
        )
    });
    if let Some(path) = &args.svg {
        pqs_log::files::check_writable(path)?;
    }
    write_atomically(&args.output, outcome.toml.as_bytes())?;
    if let (Some(path), Some(svg)) = (&args.svg, svg) {
        write_atomically(path, svg.as_bytes())?;
    }
    for warning in outcome.warnings(learn_options.min_keyframes) {
        eprintln!("warning: {warning}");
    }
    // A map `pqs map info` would refuse (nothing co-observable within --max-range, …).
    if let Err(e) = QualitativeMap::derive(learned_map.clone()) {
        eprintln!(
            "warning: {}: its regions cannot be derived: {e}",
            args.output.display()
        );
    }
    let learned = &outcome.learned;
    if args.json {
        let json = serde_json::json!({
            "output": args.output.display().to_string(),
            "landmarks": learned.landmarks.iter().map(|l| serde_json::json!({
                "id": l.id, "center": l.center, "size": l.size, "yaw_deg": l.yaw.to_degrees(),
                "polygon": l.polygon,
                "height": l.height, "keyframes": l.keyframes, "sightings": l.sightings,
                "whole_views": l.whole_views, "whole_arc_deg": l.whole_arc.to_degrees(),
                "extent_uncertain": l.extent_uncertain(), "fits_two_ways": l.fits_two_ways,
            })).collect::<Vec<_>>(),
            "left_out": learned.left_out.iter().map(|l| match l {
                LeftOut::TooFewViews { id, keyframes } => serde_json::json!({"id": id, "reason": "too_few_views", "keyframes": keyframes}),
                LeftOut::Moving { id, spread } => serde_json::json!({"id": id, "reason": "moving", "spread": spread}),
            }).collect::<Vec<_>>(),
            "camera": {
                "yaw_deg": outcome.recording.sensor.yaw.to_degrees(),
                "mount_height": outcome.recording.sensor.mount_height,
                "tf_static": outcome.summary.tf_mounting.map(|m| serde_json::json!({
                    "yaw_deg": m.yaw.to_degrees(), "mount_height": m.height,
                })),
            },
            "keyframes": learned.trajectory.len(),
            "sightings": learned.sightings_used,
            "seconds": seconds,
            "comparison": comparison.as_ref().map(|c| serde_json::json!({
                "center_rms": c.center_rms,
                "size_error_max": c.size_error_max,
                "signature_agreement": c.signature_agreement,
                "samples": c.samples,
                "missing": c.missing,
                "extra": c.extra,
                "alignment": {"theta_deg": c.alignment.0.to_degrees(), "t": c.alignment.1},
                "landmarks": c.landmarks.iter().map(|l| serde_json::json!({
                    "id": l.id, "center_error": l.center_error, "size_error": l.size_error,
                    "height_error": l.height_error,
                })).collect::<Vec<_>>(),
            })),
        });
        outln!("{}", serde_json::to_string_pretty(&json)?)?;
        return Ok(());
    }
    outln!(
        "wrote {}: {} landmarks from {} detections over {} keyframes ({:.2} s)",
        args.output.display(),
        learned.landmarks.len(),
        learned.sightings_used,
        learned.trajectory.len(),
        seconds
    )?;
    let sensor = &outcome.recording.sensor;
    let from = match (
        outcome.summary.tf_mounting,
        args.camera_yaw_deg,
        args.mount_height,
    ) {
        (Some(_), None, None) => "from the log's /tf_static",
        (_, Some(_), Some(_)) => "as given",
        (Some(_), _, _) => "as given, the rest from the log's /tf_static",
        (None, None, None) => "assumed: the log has no /tf_static to the detections' frame",
        (None, _, _) => "as given, the rest assumed",
    };
    outln!(
        "camera: yaw {:.1} deg, {:.2} m up ({from})",
        sensor.yaw.to_degrees(),
        sensor.mount_height
    )?;
    if let Some(c) = &comparison {
        let mut text = String::new();
        let _ = writeln!(
            text,
            "landmark  centre error (m)  size error (%)  height error (%)"
        );
        for l in &c.landmarks {
            let _ = writeln!(
                text,
                "{:<8}  {:>16.3}  {:>14.1}  {:>16.1}",
                l.id,
                l.center_error,
                100.0 * l.size_error,
                100.0 * l.height_error
            );
        }
        let _ = writeln!(
            text,
            "centre RMS {:.3} m, largest size error {:.1} %, after aligning on the centres ({:.1} deg, ({:.2}, {:.2}) m)",
            c.center_rms,
            100.0 * c.size_error_max,
            c.alignment.0.to_degrees(),
            c.alignment.1[0],
            c.alignment.1[1]
        );
        let _ = writeln!(
            text,
            "same signature at {:.1} % of {} free points of the true map{}",
            100.0 * c.signature_agreement,
            c.samples,
            if c.missing.is_empty() {
                String::new()
            } else {
                format!(
                    " (over the pairs of the {} landmarks both maps have)",
                    c.landmarks.len()
                )
            }
        );
        if !c.missing.is_empty() {
            let _ = writeln!(text, "missing: {}", c.missing.join(", "));
        }
        if !c.extra.is_empty() {
            let _ = writeln!(text, "extra: {}", c.extra.join(", "));
        }
        out!("{text}")?;
    }
    Ok(())
}
