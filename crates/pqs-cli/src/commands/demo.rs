//! `pqs demo`: the built-in default. Simulates a short log on the embedded three-box map (in
//! memory), replays it with every filter mode and prints the paper's tables.

use std::sync::Arc;

use anyhow::{Context, Result};
use pqs_cli::sim::SimOptions;
use roc_core::{DeriveOptions, Map, QualitativeMap, THREE_BOXES_TOML};

use super::fit::trained_simulation;
use super::replay::{print_tables, replay_all_modes};
use super::simulate::summary_text;
use crate::cli::DemoArgs;

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let map = Map::from_toml(THREE_BOXES_TOML).context("embedded three-box map")?;
    let derive = DeriveOptions {
        relations: args.relations,
        ..DeriveOptions::default()
    };
    let qmap =
        Arc::new(QualitativeMap::derive_with(map, derive).context("embedded three-box map")?);
    let options = SimOptions {
        seed: 7,
        runs: 1,
        duration: args.duration,
        ..SimOptions::default()
    };
    let (bytes, summary, models) = trained_simulation(&qmap, &options)?;
    let replay = replay_all_modes(&bytes, Some(models), Arc::clone(&qmap))?;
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
