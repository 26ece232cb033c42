//! The simulator's settings as `pqs simulate` and `pqs.simulate` take them: one set of flags
//! (a `clap::Args` with feature `clap`), checked into [`SimOptions`] with errors that name the
//! flag at fault.

use std::path::PathBuf;

use thiserror::Error;

use crate::motion::{Trajectory, TrajectoryError};
use crate::{RouteKind, SimOptions};

/// Simulator flags that cannot be used.
#[derive(Debug, Error)]
pub enum SimError {
    /// A flag's value out of its range.
    #[error("{flag} {rule}")]
    BadFlag {
        /// The flag, as the CLI spells it.
        flag: &'static str,
        /// What its value must be.
        rule: &'static str,
    },
    /// The trajectory file cannot be read.
    #[error("cannot read {}", path.display())]
    TrajectoryRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The loops about the landmarks pass nowhere the robot fits.
    #[error(
        "the loops (radius {min}–{max} m about the landmarks' centre ({x:.2}, {y:.2})) pass nowhere the robot fits on this map: choose another --loop-radius, or --route tour"
    )]
    LoopsDoNotFit {
        /// Smallest loop radius, m.
        min: f64,
        /// Largest loop radius, m.
        max: f64,
        /// The centre's x, m.
        x: f64,
        /// The centre's y, m.
        y: f64,
    },
    /// No tour can be planned, and the loops it falls back to pass nowhere the robot fits.
    #[error(
        "no tour can be planned on this map (no mapped region has room for the robot with {margin} m to spare), and the loops (radius {min}–{max} m about ({x:.2}, {y:.2})) pass nowhere it fits either: give the landmarks more room, or pass --trajectory",
        margin = crate::ROUTE_MARGIN_M
    )]
    NoRoute {
        /// Smallest loop radius, m.
        min: f64,
        /// Largest loop radius, m.
        max: f64,
        /// The loops' centre's x, m.
        x: f64,
        /// The loops' centre's y, m.
        y: f64,
    },
    /// The trajectory file does not parse.
    #[error("{}", path.display())]
    Trajectory {
        /// The file.
        path: PathBuf,
        /// Where and why.
        source: TrajectoryError,
    },
}

fn bad(flag: &'static str, rule: &'static str) -> SimError {
    SimError::BadFlag { flag, rule }
}

/// The simulator's settings as `pqs simulate` and `pqs.simulate` take them (flags, before
/// validation: [`sim_options`] checks them and names the flag at fault).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct SimFlags {
    /// Random seed: the same seed writes the same bytes.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub seed: u64,
    /// Number of runs, each starting somewhere new on the loop.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 1))]
    pub runs: u32,
    /// Driving time per run, seconds (at 30 Hz, 334 s is about 10,000 frames).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 60.0))]
    pub duration: f64,
    /// Follow this trajectory (CSV lines `t,x,y,yaw_deg`) instead of driving loops.
    #[cfg_attr(feature = "clap", arg(long, conflicts_with_all = ["runs", "duration"]))]
    pub trajectory: Option<PathBuf>,
    /// People entering the scene per minute (they occlude landmarks); at most one enters per
    /// frame, so rates near 1,800 (30 Hz) and above act alike.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 2.0))]
    pub people_per_minute: f64,
    /// Range of loop radii about the landmarks' centre, m (one drawn per loop).
    #[cfg_attr(feature = "clap", arg(long, value_name = "MIN,MAX", value_parser = parse_pair))]
    pub loop_radius: Option<[f64; 2]>,
    /// Standard deviation of the random veering off course, degrees.
    #[cfg_attr(feature = "clap", arg(long))]
    pub veer_deg: Option<f64>,
    /// Chance the detector misses a fully visible landmark.
    #[cfg_attr(feature = "clap", arg(long))]
    pub miss_rate: Option<f64>,
    /// Landmarks showing less than this share of their width are not detected.
    #[cfg_attr(feature = "clap", arg(long))]
    pub min_visible: Option<f64>,
    /// The route: `tour` (default), a closed route through free space visiting every mapped
    /// region it can reach, or `loops` about the landmarks (the paper's).
    #[cfg_attr(
        feature = "clap",
        arg(long, default_value = "tour", value_name = "tour|loops")
    )]
    pub route: RouteKind,
}

impl Default for SimFlags {
    fn default() -> Self {
        SimFlags {
            seed: 1,
            runs: 1,
            duration: 60.0,
            trajectory: None,
            people_per_minute: 2.0,
            loop_radius: None,
            veer_deg: None,
            miss_rate: None,
            min_visible: None,
            route: RouteKind::default(),
        }
    }
}

/// Two finite numbers `X,Y` (a point, or a range `MIN,MAX`), as flags take them.
pub fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got \"{s}\""))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("\"{t}\" is not a finite number"))
    };
    Ok([num(x)?, num(y)?])
}

/// `--runs` and `--duration` (s) of `pqs simulate`, `pqs experiment` and `pqs demo`: at least
/// one run, of a positive duration.
pub fn check_runs_and_duration(runs: u32, duration: f64) -> Result<(), SimError> {
    // Zero of either used to write an empty log, or quietly one run.
    if !(duration.is_finite() && duration > 0.0) {
        return Err(bad("--duration", "must be a positive number of seconds"));
    }
    // Shorter than a frame wrote a log with no message, replayed into tables of nothing.
    if duration * crate::SimOptions::default().detection_hz < 1.0 {
        return Err(bad("--duration", "must last at least one frame (1/30 s)"));
    }
    if runs == 0 {
        return Err(bad("--runs", "must be at least 1"));
    }
    Ok(())
}

/// The checks of `pqs simulate` made before its map is loaded.
pub fn check_sim_rates(flags: &SimFlags) -> Result<(), SimError> {
    check_runs_and_duration(flags.runs, flags.duration)?;
    if !(flags.people_per_minute.is_finite() && flags.people_per_minute >= 0.0) {
        return Err(bad("--people-per-minute", "must be non-negative"));
    }
    Ok(())
}

/// The simulator's options from its flags, checked (messages name the flags); reads the
/// trajectory file.
pub fn sim_options(flags: &SimFlags) -> Result<SimOptions, SimError> {
    check_sim_rates(flags)?;
    let trajectory = match &flags.trajectory {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|source| SimError::TrajectoryRead {
                    path: path.clone(),
                    source,
                })?;
            Some(
                Trajectory::parse(&text).map_err(|source| SimError::Trajectory {
                    path: path.clone(),
                    source,
                })?,
            )
        }
        None => None,
    };
    let mut options = SimOptions {
        seed: flags.seed,
        runs: flags.runs,
        duration: flags.duration,
        trajectory,
        route: flags.route,
        ..SimOptions::default()
    };
    options.people.per_minute = flags.people_per_minute;
    if let Some([lo, hi]) = flags.loop_radius {
        if !(lo > 0.0 && hi >= lo) {
            return Err(bad("--loop-radius MIN,MAX", "needs 0 < MIN <= MAX"));
        }
        options.drive.radius = (lo, hi);
    }
    for (value, flag) in [
        (flags.miss_rate, "--miss-rate"),
        (flags.min_visible, "--min-visible"),
    ] {
        if value.is_some_and(|v| !(0.0..=1.0).contains(&v)) {
            return Err(bad(flag, "must be in [0, 1]"));
        }
    }
    if let Some(v) = flags.miss_rate {
        options.noise.miss_rate = v;
    }
    if let Some(v) = flags.min_visible {
        options.noise.min_visible_fraction = v;
    }
    if let Some(v) = flags.veer_deg {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad("--veer-deg", "must be non-negative"));
        }
        options.drive.veer_sigma = v.to_radians();
    }
    Ok(options)
}

/// The checks of `pqs simulate` that need its map: the loops the robot drives (asked for, or
/// where no tour can be planned) must pass somewhere it fits, at their smallest and largest
/// radius.
pub fn check_route(qmap: &roc_core::QualitativeMap, options: &SimOptions) -> Result<(), SimError> {
    if options.trajectory.is_some() {
        return Ok(());
    }
    let map = qmap.map();
    let (min, max) = options.drive.radius;
    if crate::motion::loops_fit(map, min) && crate::motion::loops_fit(map, max) {
        return Ok(());
    }
    let c = crate::motion::landmarks_center(map);
    match options.route {
        crate::RouteKind::Loops => Err(SimError::LoopsDoNotFit {
            min,
            max,
            x: c.x,
            y: c.y,
        }),
        // Planned only here, where the fallback would fail: the simulator plans it again.
        crate::RouteKind::Tour
            if crate::route::plan_route(qmap, map.robot_radius + crate::ROUTE_MARGIN_M)
                .is_none() =>
        {
            Err(SimError::NoRoute {
                min,
                max,
                x: c.x,
                y: c.y,
            })
        }
        crate::RouteKind::Tour => Ok(()),
    }
}
