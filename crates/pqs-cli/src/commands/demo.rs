//! `pqs demo`: the built-in default. For now: derive the embedded three-box map and print its
//! regions and rules. (The log issue grows it into simulate → replay → tables.)

use anyhow::{Context, Result};
use roc_core::{Map, QualitativeMap, THREE_BOXES_TOML};

use crate::cli::DemoArgs;
use crate::commands::map::info_text;
use crate::map_json;

/// Runs the demo.
pub fn run(args: DemoArgs) -> Result<()> {
    let map = Map::from_toml(THREE_BOXES_TOML).context("embedded three-box map")?;
    let started = std::time::Instant::now();
    let qmap = QualitativeMap::derive(map).context("embedded three-box map")?;
    let elapsed = started.elapsed();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&map_json::info(&qmap)).context("JSON")?
        );
        return Ok(());
    }
    println!("PQS demo: the qualitative map of the embedded three-box map (maps/three_boxes.toml)");
    print!("{}", info_text(&qmap));
    eprintln!("derived in {:.1} ms", elapsed.as_secs_f64() * 1e3);
    Ok(())
}
