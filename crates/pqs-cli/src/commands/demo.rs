//! `pqs demo`: the built-in default. Simulates a short log on the embedded three-box map (in
//! memory), replays it with every filter mode and prints the paper's tables.

use std::io::Cursor;

use anyhow::{Context, Result};
use pqs_cli::sim::SimOptions;
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

use super::replay::{print_tables, replay_all_modes};
use super::simulate::{simulate_to, summary_text};
use crate::cli::DemoArgs;

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let map = Map::from_toml(THREE_BOXES_TOML).context("embedded three-box map")?;
    let qmap = QualitativeMap::derive(map).context("embedded three-box map")?;
    let options = SimOptions {
        seed: 7,
        runs: 1,
        duration: args.duration,
        ..SimOptions::default()
    };
    // Models are fitted on another simulated log (another seed), then tested on this one.
    let training = SimOptions {
        seed: options.seed.wrapping_add(1_000_003),
        ..options.clone()
    };
    let (train_log, _) = simulate_to(&qmap, &training, Cursor::new(Vec::new()))?;
    let models = super::fit::fit_bytes(&train_log.into_inner())?;
    let (log, summary) = simulate_to(&qmap, &options, Cursor::new(Vec::new()))?;
    let bytes = log.into_inner();
    let replay = replay_all_modes(&bytes, Some(models))?;
    let report = replay.report().context("the demo log stores its map")?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report.to_json()).context("JSON")?
        );
        return Ok(());
    }
    println!(
        "PQS demo: {} mapped regions on the embedded three-box map; simulated {:.0} s of driving \
         ({:.1} MB log, seed {}): {}",
        qmap.mapped_regions().len(),
        args.duration,
        bytes.len() as f64 / 1e6,
        options.seed,
        summary_text(&summary)
    );
    println!();
    print_tables(&report, None);
    Ok(())
}
