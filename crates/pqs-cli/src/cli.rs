//! The command line, declared with clap's derive API.

use std::path::PathBuf;

use clap::builder::PossibleValue;
use clap::{Args, Parser, Subcommand, ValueEnum};
use pqs_filter::Mode;
use pqs_sim::flags::{SimFlags, parse_pair};
use roc_core::{DeriveOptions, RelationModel};

/// What `--filter` asks for: one mode (compared with PP and paper mode) or every mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterChoice {
    /// This mode.
    One(Mode),
    /// Every mode (the learned one only with models).
    All,
}

impl FilterChoice {
    /// The chosen mode; `None` for all.
    pub fn mode(self) -> Option<Mode> {
        match self {
            FilterChoice::One(m) => Some(m),
            FilterChoice::All => None,
        }
    }
}

impl ValueEnum for FilterChoice {
    fn value_variants<'a>() -> &'a [Self] {
        const CHOICES: [FilterChoice; Mode::ALL.len() + 1] = {
            let mut c = [FilterChoice::All; Mode::ALL.len() + 1];
            let mut k = 0;
            while k < Mode::ALL.len() {
                c[k] = FilterChoice::One(Mode::ALL[k]);
                k += 1;
            }
            c
        };
        &CHOICES
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(match self {
            FilterChoice::One(mode) => possible_mode(*mode),
            FilterChoice::All => PossibleValue::new("all"),
        })
    }
}

/// One mode, as `pqs live --filter` takes it (not `all`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeArg(pub Mode);

impl ValueEnum for ModeArg {
    fn value_variants<'a>() -> &'a [Self] {
        const MODES: [ModeArg; Mode::ALL.len()] = {
            let mut m = [ModeArg(Mode::Paper); Mode::ALL.len()];
            let mut k = 0;
            while k < Mode::ALL.len() {
                m[k] = ModeArg(Mode::ALL[k]);
                k += 1;
            }
            m
        };
        &MODES
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(possible_mode(self.0))
    }
}

/// A mode's name and aliases as clap shows and parses them.
fn possible_mode(mode: Mode) -> PossibleValue {
    PossibleValue::new(mode.name()).aliases(mode.aliases().iter().copied())
}

/// Localise a robot on a qualitative map of occlusions (Santos et al., JETAI 2016).
#[derive(Debug, Parser)]
#[command(name = "pqs", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inspect a map: its regions, relations seen from points, point location, a picture.
    #[command(subcommand)]
    Map(MapCommand),
    /// Simulate the paper's robot on a map and record a ROS 2 MCAP log.
    Simulate(SimulateArgs),
    /// Run PQS over a recorded ROS 2 MCAP log and report how well the robot was localised.
    Replay(ReplayArgs),
    /// Fit models (relation confusion, landmark visibility, region transitions) from a
    /// labelled log, for `--models` and the learned mode.
    Fit(FitArgs),
    /// The paper's experiment: simulate 3 runs on a map, replay them, print Tables 1–3.
    Experiment(ExperimentArgs),
    /// Run the built-in demo: simulate a short log on the embedded three-box map, replay it,
    /// print the tables.
    Demo(DemoArgs),
    /// Run the localiser live as a ROS 2 node (DDS through RustDDS, no ROS 2 installation):
    /// detections in, region, belief and pose out. Logs with RUST_LOG (default info); stops
    /// cleanly on SIGINT/SIGTERM.
    #[cfg(feature = "live")]
    Live(LiveArgs),
    /// Publish a log's detections, odometry and camera info over DDS (for `pqs live` or any
    /// ROS 2 node): at the log's pace, in lockstep with the node, or as a benchmark.
    #[cfg(feature = "live")]
    Play(PlayArgs),
}

/// DDS settings shared by `pqs live` and `pqs play`.
#[cfg(feature = "live")]
#[derive(Debug, Args)]
pub struct DdsArgs {
    /// DDS domain id (ROS_DOMAIN_ID), 0–232.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=232))]
    pub domain_id: u16,
    /// Keep DDS on 127.0.0.1: multicast, advertised locators and discovery on loopback only
    /// (RustDDS `with_only_networks`). Use it for tests and single-machine setups.
    #[arg(long)]
    pub loopback_only: bool,
}

/// Process scheduling of the live commands.
#[cfg(feature = "live")]
#[derive(Debug, Args)]
pub struct SchedulingArgs {
    /// Run under SCHED_FIFO at this real-time priority (1–99), the DDS threads included, so
    /// that ordinary (time-sharing) work on the machine does not delay a frame (needs root,
    /// CAP_SYS_NICE or an rtprio limit of at least this); by default the time-sharing
    /// scheduler.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    pub realtime_priority: Option<u8>,
}

/// `pqs live`.
#[cfg(feature = "live")]
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// The map file (TOML).
    #[arg(long)]
    pub map: PathBuf,
    #[command(flatten)]
    /// DDS.
    pub dds: DdsArgs,
    #[command(flatten)]
    /// Scheduling.
    pub scheduling: SchedulingArgs,
    /// Node name.
    #[arg(long, default_value = "pqs_localiser")]
    pub node_name: String,
    /// Node namespace; relative topic names resolve in it.
    #[arg(long, default_value = "/")]
    pub namespace: String,
    /// Filter mode whose region is published: pqs (= paper), soft, odometry, recovery,
    /// learned (needs --models), metric, best.
    #[arg(long, default_value = "best")]
    pub filter: ModeArg,
    /// Models from `pqs fit`, used by the learned and best modes.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Detections in (vision_msgs/msg/Detection2DArray, vision_msgs 4.x).
    #[arg(long, default_value = "/detections")]
    pub detections_topic: String,
    /// Odometry in (nav_msgs/msg/Odometry).
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// Do not subscribe to odometry.
    #[arg(long)]
    pub no_odom: bool,
    /// Camera intrinsics in (sensor_msgs/msg/CameraInfo); without it, the map's camera.
    #[arg(long)]
    pub camera_info_topic: Option<String>,
    /// Region out (std_msgs/msg/String: `R3`), reliable and transient local: late joiners
    /// get the last value.
    #[arg(long, default_value = "/pqs/region")]
    pub region_topic: String,
    /// Belief out (std_msgs/msg/Float64MultiArray over R1..RN; the dimension's label lists
    /// the region ids in entry order, comma-separated).
    #[arg(long, default_value = "/pqs/belief")]
    pub belief_topic: String,
    /// Pose out (geometry_msgs/msg/PoseWithCovarianceStamped in `map`: the belief's centroid,
    /// covariance from the regions' extent), to seed AMCL-style localisers.
    #[arg(long, default_value = "/pqs/pose")]
    pub pose_topic: String,
    /// The map out (visualization_msgs/msg/MarkerArray in `map`: landmark prisms, region
    /// outlines and ids), published once, reliable and transient local.
    #[arg(long, default_value = "/pqs/map")]
    pub map_topic: String,
    /// The belief out as markers (visualization_msgs/msg/MarkerArray: regions filled by
    /// belief, the answer outlined), when it changes visibly.
    #[arg(long, default_value = "/pqs/belief/markers")]
    pub belief_markers_topic: String,
    /// Reset to the uniform belief on a message here (std_msgs/msg/Empty).
    #[arg(long, default_value = "/pqs/reset")]
    pub reset_topic: String,
    /// Reset service (std_srvs/srv/Empty).
    #[arg(long, default_value = "/pqs/reset")]
    pub reset_service: String,
    /// Request/reply mapping of the reset service: enhanced (Fast DDS, the ROS 2 default),
    /// cyclone (rmw_cyclonedds) or basic.
    #[arg(long, default_value = "enhanced", value_parser = ["enhanced", "cyclone", "basic"])]
    pub service_mapping: String,
    /// Offer no reset service.
    #[arg(long)]
    pub no_reset_service: bool,
    /// Read inputs reliably (reliable publishers only) instead of best effort, the ROS 2 sensor
    /// profile that matches every publisher.
    #[arg(long)]
    pub reliable: bool,
    /// History depth of the input readers.
    #[arg(long, default_value_t = 10)]
    pub queue_depth: usize,
    /// Seconds between progress lines (0: none).
    #[arg(long, default_value_t = 10.0)]
    pub stats_every: f64,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Regions from observable relations (pairs within range and one field of view) or the
    /// paper's full signature; default: the map's `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
}

/// `pqs play`.
#[cfg(feature = "live")]
#[derive(Debug, Args)]
pub struct PlayArgs {
    /// The MCAP log.
    pub log: PathBuf,
    #[command(flatten)]
    /// DDS.
    pub dds: DdsArgs,
    #[command(flatten)]
    /// Scheduling.
    pub scheduling: SchedulingArgs,
    /// Node name.
    #[arg(long, default_value = "pqs_play")]
    pub node_name: String,
    /// Topic for the log's detections.
    #[arg(long, default_value = "/detections")]
    pub detections_topic: String,
    /// Topic for the log's odometry.
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// Do not publish odometry.
    #[arg(long)]
    pub no_odom: bool,
    /// Topic for the log's camera info (none by default).
    #[arg(long)]
    pub camera_info_topic: Option<String>,
    /// The node's region topic (listened to with --lockstep and --bench-rate).
    #[arg(long, default_value = "/pqs/region")]
    pub region_topic: String,
    /// The node's pose topic (timed with --bench-rate).
    #[arg(long, default_value = "/pqs/pose")]
    pub pose_topic: String,
    /// Play this many times faster than recorded (0: as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// One message at a time: odometry and camera info acknowledged, each detection answered
    /// on the region topic, so the node sees the log's exact order.
    #[arg(long, conflicts_with = "bench_rate")]
    pub lockstep: bool,
    /// Benchmark: the log's detections over and over at this rate (Hz), restamped; prints
    /// messages lost and latencies as JSON.
    #[arg(long)]
    pub bench_rate: Option<f64>,
    /// Benchmark length, s.
    #[arg(long, default_value_t = 10.0)]
    pub bench_duration: f64,
    /// Seconds to wait for the node (and, in lockstep, for each answer).
    #[arg(long, default_value_t = 20.0)]
    pub timeout: f64,
    /// With --lockstep: write the regions received as `frame,region` CSV rows.
    #[arg(long)]
    pub regions_csv: Option<PathBuf>,
    /// Tests: first publish this many undecodable messages on the detection topic.
    #[arg(long, default_value_t = 0, hide = true)]
    pub malformed: u32,
    /// Tests: publish each pair of detection messages in reverse order.
    #[arg(long, hide = true, conflicts_with = "lockstep")]
    pub swap_pairs: bool,
}

/// `pqs simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The map file (TOML).
    pub map: PathBuf,
    /// Output MCAP log.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The run: seed, duration, route, noise.
    #[command(flatten)]
    pub sim: SimFlags,
    /// A detector without depth: detections carry no centre estimate (a zero pose, as
    /// vision_msgs has it), only the box; with `--images`, a colour camera (no depth topic).
    #[arg(long)]
    pub no_depth: bool,
    /// Also render RGB-D images (rgb8 + 16UC1 mm depth, sensor_msgs/msg/Image) from the
    /// camera's true pose, next to the detections.
    #[arg(long)]
    pub images: bool,
    /// Image pairs per second with --images, Hz: with every k-th detection frame, so 30 / k
    /// (30, 15, 10, 7.5, …; other rates are rounded to the nearest, with a warning).
    #[arg(long, default_value_t = 30.0, requires = "images")]
    pub image_rate: f64,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Regions from observable relations (pairs within range and one field of view) or the
    /// paper's full signature; default: the map's `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
}

/// Topic choices shared by replay-like commands.
#[derive(Debug, Args, Default)]
pub struct TopicArgs {
    /// Detection topic (default: the first vision_msgs/msg/Detection2DArray topic).
    #[arg(long)]
    pub detections_topic: Option<String>,
    /// Odometry topic (default: the first nav_msgs/msg/Odometry topic); a topic named that
    /// the log lacks is an error.
    #[arg(long, conflicts_with = "no_odom")]
    pub odometry_topic: Option<String>,
    /// Read no odometry (as `pqs live --no-odom`): the filters predict without motion.
    #[arg(long)]
    pub no_odom: bool,
    /// Camera info topic (default: the first sensor_msgs/msg/CameraInfo topic).
    #[arg(long, conflicts_with = "no_camera_info")]
    pub camera_info_topic: Option<String>,
    /// Read no camera info: the map's camera is used.
    #[arg(long)]
    pub no_camera_info: bool,
    /// Ground-truth region topic (std_msgs/msg/String).
    #[arg(long, default_value = "/pqs/ground_truth/region")]
    pub ground_truth_topic: String,
    /// Colour image topic, sensor_msgs/msg/Image (default: the first image topic whose name
    /// does not contain "depth").
    #[arg(long)]
    pub image_topic: Option<String>,
    /// Registered depth image topic, 16UC1 mm or 32FC1 m (default: the first image topic whose
    /// name contains "depth").
    #[arg(long)]
    pub depth_topic: Option<String>,
    /// Segment the colour and depth images into detections even when the log has a detection
    /// topic (used by default only when it has none).
    #[arg(long)]
    pub from_images: bool,
}

/// `pqs replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// The map (default: the map `pqs simulate` stored in the log).
    #[arg(long)]
    pub map: Option<PathBuf>,
    #[command(flatten)]
    /// Topics.
    pub topics: TopicArgs,
    /// Filter mode compared with PP and paper-mode PQS, and published in `-o`:
    /// pqs (= paper), soft, odometry, recovery, learned (needs --models), metric, best, or all.
    #[arg(long, default_value = "best")]
    pub filter: FilterChoice,
    /// Write one CSV row per frame.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the report JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the confusion matrix of the chosen mode as an SVG heat map.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Write an annotated MCAP: every input message, plus /pqs/region, /pqs/belief, /pqs/pose.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Regions from observable relations (pairs within range and one field of view) or the
    /// paper's full signature; default: the map's `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
    /// Also print Table 1 (the confusion matrix) of the chosen mode.
    #[arg(long)]
    pub confusion: bool,
    /// Models from `pqs fit`, used by the learned and best modes.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The true map of a simulated log, when replaying on another map of the place (one
    /// `pqs map learn` made): frames are scored against the true pose mapped into `--map`'s
    /// frame by the rigid alignment of the landmark centres both maps have (by id), not
    /// against the logged region ids.
    #[arg(long, value_name = "MAP")]
    pub truth_map: Option<PathBuf>,
}

/// `pqs fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// A log with ground truth (`pqs simulate` writes one).
    pub log: PathBuf,
    /// The map (default: the map stored in the log).
    #[arg(long)]
    pub map: Option<PathBuf>,
    #[command(flatten)]
    /// Topics.
    pub topics: TopicArgs,
    /// Output JSON (default: `<map>.models.json` next to `--map`, else next to the log).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Regions from observable relations (pairs within range and one field of view) or the
    /// paper's full signature; default: the map's `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
}

/// `pqs experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The map file (default: the embedded three-box map).
    pub map: Option<PathBuf>,
    /// Random seed.
    #[arg(long, default_value_t = 2016)]
    pub seed: u64,
    /// Repeat the protocol over seeds: `N` (N seeds from `--seed` on) or `A..B` (A to B
    /// inclusive); reports mean, standard deviation, minimum and 95 % interval per mode.
    #[arg(long, value_name = "N|A..B", value_parser = parse_seeds, conflicts_with = "log")]
    pub seeds: Option<SeedRange>,
    /// Number of runs.
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    /// Driving time per run, seconds (3 × 105.4 s ≈ 9,500 frames at 30 Hz).
    #[arg(long, default_value_t = 105.4)]
    pub duration: f64,
    /// Keep the simulated log here (single seed only).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Write the report JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the results as Markdown, next to the paper's figures.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Regions from observable relations or the paper's full signature; default: the map's
    /// `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
    /// The route: `tour` (default) or `loops` (see `pqs simulate --help`).
    #[arg(long, default_value = "tour", value_name = "tour|loops")]
    pub route: pqs_sim::RouteKind,
}

/// `pqs map …`.
#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Landmarks, lines of sight and derived regions with their rules.
    Info(InfoArgs),
    /// The relations of every pair of landmarks seen from points.
    Observe(ObserveArgs),
    /// The region each point lies in.
    Locate(PointsArgs),
    /// Draw the map as SVG: footprints, lines of sight, regions.
    Render(RenderArgs),
    /// Write a seeded random map of boxes at a given density (for benchmarks and tests).
    Random(RandomArgs),
    /// Learn a map file from a log's odometry and depth detections (a factor graph over the
    /// robot's poses and the landmarks); never reads a map attached to the log.
    Learn(LearnArgs),
}

/// `pqs map learn`.
#[derive(Debug, Args)]
pub struct LearnArgs {
    /// The log (MCAP): detections with depth, odometry and, if it has them, camera info.
    pub log: PathBuf,
    /// Output map file (TOML).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also draw the learned footprints over the trajectory estimate (SVG); with `--truth`,
    /// the true footprints too, aligned.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Compare with the true map: per landmark the centre and size error after a rigid
    /// alignment on the centres, and the share of free points with the same signature.
    #[arg(long, value_name = "MAP")]
    pub truth: Option<PathBuf>,
    /// Print the summary (and the comparison) as JSON.
    #[arg(long)]
    pub json: bool,
    /// The camera's yaw on the robot, degrees [default: the log's /tf_static, from the
    /// odometry's child frame to the detections' frame; without it 90, the paper's Kinect
    /// facing left].
    #[arg(long, allow_hyphen_values = true)]
    pub camera_yaw_deg: Option<f64>,
    /// Height of the camera above the floor, m [default: the log's /tf_static; without it
    /// 0.45].
    #[arg(long)]
    pub mount_height: Option<f64>,
    /// The robot's radius written to the map, m.
    #[arg(long, default_value_t = 0.25)]
    pub robot_radius: f64,
    /// The sensor's range written to the map (`camera.max_range`), m.
    #[arg(long, default_value_t = 8.0)]
    pub max_range: f64,
    /// Relations the map file asks for.
    #[arg(long, default_value = "observable", value_name = "observable|full")]
    pub relations: RelationModel,
    /// A landmark seen from fewer keyframes is left out (with a warning).
    #[arg(long, default_value_t = 5)]
    pub min_keyframes: usize,
    /// Write every footprint as a box, also where a landmark seen from all round fits a
    /// polygon better.
    #[arg(long)]
    pub boxes_only: bool,
    /// The map's name (default: the output file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Detection topic (default: the first vision_msgs/msg/Detection2DArray topic).
    #[arg(long)]
    pub detections_topic: Option<String>,
    /// Odometry topic (default: the first nav_msgs/msg/Odometry topic).
    #[arg(long)]
    pub odometry_topic: Option<String>,
    /// Camera info topic (default: the first sensor_msgs/msg/CameraInfo topic).
    #[arg(long)]
    pub camera_info_topic: Option<String>,
}

/// `pqs map random`.
#[derive(Debug, Args)]
pub struct RandomArgs {
    /// Number of boxes.
    #[arg(long, default_value_t = 10)]
    pub landmarks: usize,
    /// Density: square metres of floor per box (rooms: 5–8).
    #[arg(long, default_value_t = 6.5)]
    pub area_per_landmark: f64,
    /// Random seed: the same seed writes the same map.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Relations the map file asks for.
    #[arg(long, default_value = "observable", value_name = "observable|full")]
    pub relations: RelationModel,
    /// Output TOML.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Options shared by the map subcommands.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// The map file (TOML).
    pub map: PathBuf,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
    /// Regions from observable relations (pairs within range and one field of view) or the
    /// paper's full signature; default: the map's `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
}

/// `pqs map info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also list the negligible regions (too thin for the robot) in the JSON: for debugging
    /// derivation; a full-signature map of many landmarks has thousands.
    #[arg(long)]
    pub negligible: bool,
}

/// `pqs map locate`.
#[derive(Debug, Args)]
pub struct PointsArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// A viewpoint `X,Y` in metres (world frame); repeat for more. Negative values are fine:
    /// `--at -2.5,3`.
    #[arg(long = "at", value_name = "X,Y", required = true, allow_hyphen_values = true, value_parser = parse_pair)]
    pub at: Vec<[f64; 2]>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `pqs map observe`: relations from points (no regions derived).
#[derive(Debug, Args)]
pub struct ObserveArgs {
    /// The map file (TOML).
    pub map: PathBuf,
    /// Which pairs are read: all (`full`), or only those within range and one field of view
    /// (`observable`, the others marked unobserved); default: the map's
    /// `perception.relations` (observable when unset).
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
    /// A viewpoint `X,Y` in metres (world frame); repeat for more. Negative values are fine:
    /// `--at -2.5,3`.
    #[arg(long = "at", value_name = "X,Y", required = true, allow_hyphen_values = true, value_parser = parse_pair)]
    pub at: Vec<[f64; 2]>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `pqs map render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// Output SVG file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Pixels per metre.
    #[arg(long, default_value_t = 60.0)]
    pub scale: f64,
    /// Print a JSON summary of what was written.
    #[arg(long)]
    pub json: bool,
}

/// `pqs demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Print the report JSON instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Print the paper's Tables 2 and 3 in full (a column per mode, a row per region) and the
    /// intervals, instead of the summary that fits 100 columns.
    #[arg(long, conflicts_with = "json")]
    pub tables: bool,
    /// Driving time of the simulated run, seconds.
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// Regions from observable relations (the default) or the paper's full signature.
    #[arg(long, value_name = "observable|full")]
    pub relations: Option<RelationModel>,
}

/// The seeds of `pqs experiment --seeds`: a count from `--seed` on, or an inclusive range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedRange {
    /// This many seeds, starting at `--seed`.
    Count(u64),
    /// From the first to the second, inclusive.
    Range(u64, u64),
}

impl SeedRange {
    /// The seeds, with `first` the `--seed` a count starts from.
    pub fn seeds(&self, first: u64) -> Vec<u64> {
        match *self {
            SeedRange::Count(n) => (0..n).map(|k| first.wrapping_add(k)).collect(),
            SeedRange::Range(a, b) => (a..=b).collect(),
        }
    }
}

/// Most seeds one `--seeds` runs: each is a whole experiment (seconds to a minute).
const MAX_SEEDS: u64 = 1000;

fn parse_seeds(s: &str) -> Result<SeedRange, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("\"{t}\" is not a seed (a whole number)"))
    };
    let range = match s.split_once("..") {
        Some((a, b)) => {
            let (a, b) = (num(a)?, num(b)?);
            if b < a {
                return Err(format!(
                    "empty range {a}..{b}: the last seed is below the first"
                ));
            }
            SeedRange::Range(a, b)
        }
        None => SeedRange::Count(num(s)?),
    };
    let count = match range {
        SeedRange::Count(n) => n,
        SeedRange::Range(a, b) => b - a + 1,
    };
    if count == 0 || count > MAX_SEEDS {
        return Err(format!("{count} seeds: give 1 to {MAX_SEEDS}"));
    }
    Ok(range)
}

impl SimulateArgs {
    /// The derivation options the flags ask for.
    pub fn derive(&self) -> DeriveOptions {
        DeriveOptions {
            resolution: self.resolution,
            relations: self.relations,
            ..DeriveOptions::default()
        }
    }
}

impl MapArgs {
    /// The derivation options the flags ask for.
    pub fn derive(&self) -> DeriveOptions {
        DeriveOptions {
            resolution: self.resolution,
            relations: self.relations,
            ..DeriveOptions::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn negative_points_parse() {
        assert_eq!(parse_pair("-2.5,3"), Ok([-2.5, 3.0]));
        assert!(parse_pair("nan,1").is_err());
        assert!(parse_pair("1;2").is_err());
    }
}
