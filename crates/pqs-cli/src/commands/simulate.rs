//! `pqs simulate MAP -o log.mcap`: record a log of the paper's robot on a map.

use anyhow::Result;
use pqs_cli::driver::{SimFlags, check_sim_rates, sim_options};
pub use pqs_cli::driver::{simulate_to, summary_text};

use super::output::AtomicFile;
use crate::cli::SimulateArgs;
use crate::map_load::load_qualitative_map;
use pqs_cli::sim::render::ImageOptions;

/// Runs `pqs simulate`.
pub fn run(args: SimulateArgs) -> Result<()> {
    let flags = SimFlags {
        seed: args.seed,
        runs: args.runs,
        duration: args.duration,
        trajectory: args.trajectory.clone(),
        people_per_minute: args.people_per_minute,
        loop_radius: args.loop_radius,
        veer_deg: args.veer_deg,
        miss_rate: args.miss_rate,
        min_visible: args.min_visible,
        route: args.route,
    };
    check_sim_rates(&flags)?;
    let qmap = load_qualitative_map(&args.map, args.derive())?;
    let mut options = sim_options(&flags)?;
    if args.no_depth {
        options.noise.max_depth = 0.0;
    }
    if args.images {
        if !(args.image_rate.is_finite() && args.image_rate > 0.0) {
            anyhow::bail!("--image-rate must be a positive number of Hz");
        }
        options.images = Some(ImageOptions {
            rate_hz: args.image_rate,
            ..ImageOptions::default()
        });
    }
    let mut out = AtomicFile::create(&args.output)?;
    let (_, summary) = simulate_to(&qmap, &options, out.file())?;
    out.commit()?;
    let size = std::fs::metadata(&args.output)
        .map(|m| m.len())
        .unwrap_or(0);
    println!(
        "wrote {}: {}, {:.1} MB",
        args.output.display(),
        summary_text(&summary),
        size as f64 / 1e6
    );
    Ok(())
}
