//! `pqs play LOG`: a log's messages over DDS (see [`pqs_live::play`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use pqs_live::play::{self, Pace, PlayOptions};
use pqs_log::files::open_log;

use super::live::{apply_scheduling, init_logging, network};
use crate::cli::PlayArgs;
use crate::stdout::outln;

/// Runs `pqs play`.
pub fn run(args: PlayArgs) -> Result<()> {
    init_logging();
    let pace = match (args.lockstep, args.bench_rate) {
        (true, _) => Pace::Lockstep,
        (false, Some(rate_hz)) => {
            if !(rate_hz.is_finite() && rate_hz > 0.0) {
                bail!("--bench-rate must be a positive rate in Hz");
            }
            if !(args.bench_duration.is_finite() && args.bench_duration > 0.0) {
                bail!("--bench-duration must be a positive number of seconds");
            }
            Pace::Bench {
                rate_hz,
                duration_s: args.bench_duration,
            }
        }
        (false, None) => {
            if !(args.speed.is_finite() && args.speed >= 0.0) {
                bail!("--speed must be non-negative");
            }
            Pace::Speed(args.speed)
        }
    };
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        bail!("--timeout must be a positive number of seconds");
    }
    if args.regions_csv.is_some() && !args.lockstep {
        bail!("--regions-csv needs --lockstep");
    }
    let (file, _) = open_log(&args.log)?;
    // The inputs checked first; then the scheduling, before any thread starts.
    apply_scheduling(&args.scheduling)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("cannot install the SIGINT/SIGTERM handler")?;
    let options = PlayOptions {
        network: network(&args.dds),
        node_name: args.node_name,
        detections_topic: args.detections_topic,
        odometry_topic: (!args.no_odom).then_some(args.odom_topic),
        camera_info_topic: args.camera_info_topic,
        region_topic: args.region_topic,
        pose_topic: args.pose_topic,
        pace,
        timeout_s: args.timeout,
        regions_csv: args.regions_csv,
        malformed: args.malformed,
        swap_pairs: args.swap_pairs,
    };
    let summary = play::play(std::io::BufReader::new(file), &options, &stop)
        .with_context(|| args.log.display().to_string())?;
    outln!(
        "{}",
        serde_json::to_string_pretty(&summary).context("JSON")?
    )?;
    Ok(())
}
