//! `pqs simulate MAP -o log.mcap`: record a log of the paper's robot on a map.

use anyhow::Result;
pub use pqs_cli::driver::{simulate_to, summary_text};
use pqs_sim::flags::{check_sim_rates, sim_options};

use crate::cli::SimulateArgs;
use pqs_log::files::AtomicFile;
use pqs_log::files::load_qualitative_map;
use pqs_sim::render::ImageOptions;

/// Runs `pqs simulate`.
pub fn run(args: SimulateArgs) -> Result<()> {
    check_sim_rates(&args.sim)?;
    let qmap = load_qualitative_map(&args.map, args.derive())?;
    let mut options = sim_options(&args.sim)?;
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
