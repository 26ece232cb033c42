//! `pqs fit LOG`: learn the relation confusion, landmark visibility and region transitions
//! from a log with ground truth, and save them as JSON next to the map.

use std::io::Cursor;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use pqs_cli::replay::{Replay, ReplayOptions};
use pqs_filter::{FitOptions, LearnedModels, Mode};
use roc_core::DeriveOptions;

use super::output::write_atomically;
use pqs_cli::sim::{SimOptions, SimSummary};
use roc_core::QualitativeMap;

use super::replay::{byte_progress, drive, open_log, replay_bytes, report_problems, topic_choice};
use super::simulate::simulate_to;
use crate::cli::FitArgs;
use crate::map_load::load_map;

/// Seed offset of the training log `trained_simulation` fits models on.
const TRAINING_SEED_OFFSET: u64 = 1_000_003;

/// Simulates a training log (another seed) and fits models on it, then simulates the log to
/// score: `(log bytes, its summary, models)`. Models are never fitted on the log they score.
pub fn trained_simulation(
    qmap: &Arc<QualitativeMap>,
    options: &SimOptions,
) -> Result<(Vec<u8>, SimSummary, LearnedModels)> {
    let training = SimOptions {
        seed: options.seed.wrapping_add(TRAINING_SEED_OFFSET),
        ..options.clone()
    };
    let (train_log, _) = simulate_to(qmap, &training, Cursor::new(Vec::new()))?;
    let models = fit_bytes(&train_log.into_inner(), Some(Arc::clone(qmap)))?;
    let (log, summary) = simulate_to(qmap, options, Cursor::new(Vec::new()))?;
    Ok((log.into_inner(), summary, models))
}

/// Fits models from a log held in memory (experiment, demo); `qmap`, if given, is the log's
/// map already derived.
pub fn fit_bytes(bytes: &[u8], qmap: Option<Arc<QualitativeMap>>) -> Result<LearnedModels> {
    let replay = replay_bytes(
        bytes,
        ReplayOptions {
            modes: vec![Mode::Paper],
            fit: true,
            qmap,
            ..ReplayOptions::default()
        },
    )?;
    replay
        .fitted_models(FitOptions::default())
        .context("the training log stores no map")
}

/// Runs `pqs fit`.
pub fn run(args: FitArgs) -> Result<()> {
    let map = args.map.as_deref().map(load_map).transpose()?;
    let (file, size) = open_log(&args.log)?;
    let mut replay = Replay::new(ReplayOptions {
        map,
        qmap: None,
        topics: topic_choice(&args.topics),
        modes: vec![Mode::Paper],
        derive: DeriveOptions {
            resolution: args.resolution,
            relations: args.relations,
            ..DeriveOptions::default()
        },
        models: None,
        fit: true,
        truth_frame: None,
    })?;
    let progress = byte_progress(size);
    progress.set_message("fit");
    let fault = drive(file, &mut replay, &progress, |_, _, _| Ok(()))?;
    progress.finish_and_clear();
    report_problems(&replay);
    if let Some(e) = fault {
        return Err(anyhow::Error::new(e).context(args.log.display().to_string()));
    }
    let models = replay
        .fitted_models(FitOptions::default())
        .context("the log stores no map: pass --map")?;
    if models.frames == 0 {
        anyhow::bail!(
            "{}: no frame has a ground-truth region (topic {}): nothing to fit",
            args.log.display(),
            args.topics.ground_truth_topic
        );
    }
    let output = args.output.clone().unwrap_or_else(|| {
        let base: PathBuf = args.map.clone().unwrap_or_else(|| args.log.clone());
        base.with_extension("models.json")
    });
    let json = serde_json::to_string(&models).context("JSON")?;
    write_atomically(&output, json.as_bytes())?;
    println!(
        "wrote {}: models of {} regions from {} labelled frames",
        output.display(),
        models.regions.len(),
        models.frames
    );
    Ok(())
}
