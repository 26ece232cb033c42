//! `pqs live --map MAP`: the localiser as a ROS 2 node (see [`pqs_live::node`]).

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use futures::StreamExt;
use pqs_engine::{Localizer, LocalizerOptions};
use pqs_live::Network;
use pqs_live::ServiceMapping;
use pqs_live::node::{self, LiveOptions};
use roc_core::{DeriveOptions, QualitativeMap};

use crate::cli::{DdsArgs, LiveArgs, SchedulingArgs};
use pqs_log::files::load_map;
use pqs_log::files::load_models;

/// Logging for the live commands: `RUST_LOG`, by default `info` for PQS and warnings from the
/// DDS stack, on stderr.
pub fn init_logging() {
    let env = env_logger::Env::default().default_filter_or("info,rustdds=warn,ros2_client=warn");
    // A second initialisation (tests calling twice) is harmless.
    let _ = env_logger::Builder::from_env(env)
        .format_timestamp_micros()
        .try_init();
}

/// A stream that yields once per SIGINT or SIGTERM.
pub fn stop_signals() -> Result<futures::channel::mpsc::UnboundedReceiver<()>> {
    let (tx, rx) = futures::channel::mpsc::unbounded();
    ctrlc::set_handler(move || {
        log::info!("signal received: stopping");
        let _ = tx.unbounded_send(());
    })
    .context("cannot install the SIGINT/SIGTERM handler")?;
    Ok(rx)
}

/// `--realtime-priority`: SCHED_FIFO for the calling thread, which the threads it starts
/// afterwards (the DDS stack's, the signal handler's) inherit; call it before starting any. Under a busy machine's
/// time-sharing the node's p99 latency was 5–7 ms, under SCHED_FIFO 1.07–1.70 ms (README, Live).
pub fn apply_scheduling(scheduling: &SchedulingArgs) -> Result<()> {
    let Some(priority) = scheduling.realtime_priority else {
        return Ok(());
    };
    realtime(priority).with_context(|| {
        format!(
            "--realtime-priority {priority}: cannot run under SCHED_FIFO (it needs root, \
             CAP_SYS_NICE or an rtprio limit, see `ulimit -r`)"
        )
    })?;
    log::info!("scheduling: SCHED_FIFO at priority {priority}");
    Ok(())
}

#[cfg(unix)]
fn realtime(priority: u8) -> Result<()> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority).map_err(anyhow::Error::msg)?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| match e {
        // The errno as the system words it ("Operation not permitted").
        thread_priority::Error::OS(code) => std::io::Error::from_raw_os_error(code).into(),
        other => anyhow::Error::new(other),
    })
}

#[cfg(not(unix))]
fn realtime(_priority: u8) -> Result<()> {
    bail!("real-time scheduling is only supported on Unix")
}

/// The network settings of the DDS flags.
pub fn network(dds: &DdsArgs) -> Network {
    Network {
        domain_id: dds.domain_id,
        loopback_only: dds.loopback_only,
    }
}

/// Runs `pqs live`.
pub fn run(args: LiveArgs) -> Result<()> {
    init_logging();
    let mode = args.filter.0;
    if !(args.stats_every.is_finite() && args.stats_every >= 0.0) {
        bail!("--stats-every must be a non-negative number of seconds");
    }
    let models = args.models.as_deref().map(load_models).transpose()?;
    let map = load_map(&args.map)?;
    let derive = DeriveOptions {
        resolution: args.resolution,
        relations: args.relations,
        ..DeriveOptions::default()
    };
    let qmap = QualitativeMap::derive_with(map, derive)
        .map_err(pqs_log::LogError::Derive)
        .with_context(|| args.map.display().to_string())?;
    let localizer = Localizer::new(
        Arc::new(qmap),
        LocalizerOptions {
            modes: vec![mode],
            models,
            ..LocalizerOptions::default()
        },
    )
    .with_context(|| args.map.display().to_string())?;
    let options = LiveOptions {
        node_name: args.node_name,
        namespace: args.namespace,
        network: network(&args.dds),
        detections_topic: args.detections_topic,
        odometry_topic: (!args.no_odom).then_some(args.odom_topic),
        camera_info_topic: args.camera_info_topic,
        region_topic: args.region_topic,
        belief_topic: args.belief_topic,
        pose_topic: args.pose_topic,
        map_topic: args.map_topic,
        belief_markers_topic: args.belief_markers_topic,
        reset_topic: Some(args.reset_topic),
        reset_service: (!args.no_reset_service).then_some(args.reset_service),
        service_mapping: match args.service_mapping.as_str() {
            "cyclone" => ServiceMapping::Cyclone,
            "basic" => ServiceMapping::Basic,
            _ => ServiceMapping::Enhanced,
        },
        reliable_inputs: args.reliable,
        input_depth: args.queue_depth,
        stats_every_s: args.stats_every,
    };
    // The inputs checked first; then the scheduling, before any thread starts.
    apply_scheduling(&args.scheduling)?;
    let mut signals = stop_signals()?;
    let stop = async move {
        signals.next().await;
    };
    node::run(&options, localizer, stop)?;
    Ok(())
}
