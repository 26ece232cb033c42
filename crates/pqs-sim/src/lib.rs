//! # pqs-sim: the simulator
//!
//! A robot touring the map (or driving loops around the landmarks as in the paper's
//! experiment, §7) with a detector, odometry, a camera and people walking through, and on
//! request RGB-D images ([`render`]); its messages go to a [`sink::SimSink`]: a ROS 2 MCAP log,
//! a localiser as they are made, or both.

pub mod flags;
pub mod frames;
pub mod motion;
pub mod people;
pub mod render;
pub mod rng;
pub mod route;
pub mod sensors;
pub mod sink;

use std::io::{Seek, Write};

use roc_core::camera::{Intrinsics, modal_boxes, world_from_camera};
use roc_core::{Location, QualitativeMap};

use motion::{DriveOptions, LoopDriver, Pose2, Trajectory, landmarks_center};
use people::{People, PeopleOptions};
use pqs_log::LogError;
use pqs_log::LogWriter;
use pqs_ros::markers::PathMarkers;
use pqs_ros::msgs::*;
use pqs_ros::topics::*;
use render::{ImageOptions, RenderedFrame, Renderer};
use rng::SimRng;
use route::{Route, RouteDriver, plan_route};
use sensors::{Odometer, SensorNoise};
use sink::{LogSink, SimSink};

/// Log time of the first message: 2026-01-01T00:00:00Z, so logs do not depend on the clock.
pub const START_NS: u64 = 1_767_225_600 * 1_000_000_000;

/// Silence between the simulated runs of one log, s: longer than the gap after which replay
/// starts a new run ([`pqs_engine::RUN_GAP_S`]), so each run is scored as one.
pub const RUN_SPACING_S: f64 = 30.0;
const _: () = assert!(RUN_SPACING_S > pqs_engine::RUN_GAP_S);

/// Which route the simulated robot drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RouteKind {
    /// A closed route through free space visiting every mapped region it can reach
    /// ([`route::plan_route`]), looking around on the spot when nothing has been in view for
    /// a while; loops when no region has room for the robot. The default.
    #[default]
    Tour,
    /// Loops about the landmarks' centre with left turns only (the paper's §7).
    Loops,
}

impl std::fmt::Display for RouteKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RouteKind::Tour => "tour",
            RouteKind::Loops => "loops",
        })
    }
}

impl std::str::FromStr for RouteKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "tour" => Ok(RouteKind::Tour),
            "loops" => Ok(RouteKind::Loops),
            other => Err(format!(
                "unknown route \"{other}\" (expected tour or loops)"
            )),
        }
    }
}

/// Clearance the planned route keeps from footprints and walls beyond the robot's radius, m.
pub const ROUTE_MARGIN_M: f64 = 0.25;

enum Driver {
    Loops(LoopDriver),
    Route(RouteDriver),
}

impl Driver {
    fn pose(&self) -> Pose2 {
        match self {
            Driver::Loops(d) => d.pose(),
            Driver::Route(d) => d.pose(),
        }
    }
    fn step(&mut self, map: &roc_core::Map, dt: f64, rng: &mut SimRng) -> Pose2 {
        match self {
            Driver::Loops(d) => d.step(map, dt, rng),
            Driver::Route(d) => d.step(map, dt, rng),
        }
    }
}

/// What to simulate.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Seed: the same seed gives the same bytes.
    pub seed: u64,
    /// Number of runs (each a fresh start somewhere on the loop).
    pub runs: u32,
    /// Driving time per run, s (ignored with a trajectory).
    pub duration: f64,
    /// Follow this trajectory instead of driving loops (one run).
    pub trajectory: Option<Trajectory>,
    /// Detection rate, Hz.
    pub detection_hz: f64,
    /// Odometry rate, Hz.
    pub odometry_hz: f64,
    /// Camera info rate, Hz.
    pub camera_info_hz: f64,
    /// Speed, veer and turn rate of the driver (and the loops' radius).
    pub drive: DriveOptions,
    /// Which route the robot drives.
    pub route: RouteKind,
    /// People walking through.
    pub people: PeopleOptions,
    /// Sensor noise.
    pub noise: SensorNoise,
    /// Also render RGB-D images (`None`: detections only, as before).
    pub images: Option<ImageOptions>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            seed: 1,
            runs: 1,
            duration: 60.0,
            trajectory: None,
            detection_hz: 30.0,
            odometry_hz: 10.0,
            camera_info_hz: 1.0,
            drive: DriveOptions::default(),
            route: RouteKind::default(),
            people: PeopleOptions::default(),
            noise: SensorNoise::default(),
            images: None,
        }
    }
}

/// What a simulation wrote.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimSummary {
    /// Detection frames.
    pub frames: u64,
    /// All messages.
    pub messages: u64,
    /// Frames by number of landmarks detected (0, 1, 2, 3+).
    pub objects: [u64; 4],
    /// RGB-D image pairs rendered.
    pub images: u64,
    /// Mapped regions the robot was in for at least one frame.
    pub regions_visited: usize,
    /// Mapped regions of the map.
    pub regions_mapped: usize,
    /// With a planned route: mapped regions it has no waypoint in (no free cell reachable).
    pub regions_unreachable: Option<usize>,
    /// With a planned route: the length of one lap, m.
    pub route_length: Option<f64>,
    /// Frames whose true pose was inside a footprint or outside the bounds (a trajectory
    /// through a box): they cannot be scored.
    pub frames_off_map: u64,
}

fn header(time_ns: u64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(time_ns),
        frame_id: frame.to_owned(),
    }
}

fn camera_info(k: &Intrinsics, time_ns: u64) -> CameraInfo {
    CameraInfo {
        header: header(time_ns, OPTICAL_FRAME),
        height: k.height,
        width: k.width,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

fn pose_msg(p: Pose2) -> Pose {
    Pose {
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: Quaternion::from_yaw(p.yaw),
    }
}

/// The true visible boxes of a rendered frame as detections: the box of each landmark's
/// pixels, its visible share (of the modal box) as the score, its true centre as the pose.
fn true_boxes(
    map: &roc_core::Map,
    frame: &RenderedFrame,
    modal: &[roc_core::camera::ModalBox],
    hdr: &Header,
) -> Detection2DArray {
    let n = map.landmarks().len();
    let detections = frame
        .visible_boxes(n)
        .into_iter()
        .enumerate()
        .filter_map(|(i, b)| {
            let ([u0, v0, u1, v1], _) = b?;
            let m = modal.iter().find(|m| m.landmark == i);
            let [x, y, z] = m.map_or([0.0; 3], |m| m.center_optical);
            Some(sensors::detection_2d(
                hdr,
                &map.landmarks()[i].id,
                m.map_or(0.0, |m| m.visible_fraction),
                Point { x, y, z },
                [u0, v0, u1, v1],
            ))
        })
        .collect();
    Detection2DArray {
        header: hdr.clone(),
        detections,
    }
}

/// Simulates `options.runs` runs on `qmap` and writes them to `writer` (which it finishes).
/// `progress` is called with the share done in `[0, 1]`.
pub fn simulate<W: Write + Seek>(
    qmap: &QualitativeMap,
    options: &SimOptions,
    writer: LogWriter<W>,
    progress: impl FnMut(f64),
) -> Result<(W, SimSummary), LogError> {
    let mut sink = LogSink::new(writer, qmap, options)?;
    let summary = simulate_into(qmap, options, &mut sink, progress)?;
    Ok((sink.finish()?, summary))
}

/// Simulates `options.runs` runs on `qmap` into `sink`, message by message in log order.
/// `progress` is called with the share done in `[0, 1]`.
pub fn simulate_into(
    qmap: &QualitativeMap,
    options: &SimOptions,
    sink: &mut impl SimSink,
    mut progress: impl FnMut(f64),
) -> Result<SimSummary, LogError> {
    let map = qmap.map();
    let k = Intrinsics::from_camera(&map.camera);
    let mut summary = SimSummary::default();
    let mut path = PathMarkers::new();
    let mut last_time_ns = 0;
    let mut renderer = options
        .images
        .map(|o| (Renderer::new(o, options.noise), RenderedFrame::default()));
    let image_every = options.images.map_or(1, |o| {
        (options.detection_hz / o.rate_hz.max(1e-9))
            .round()
            .clamp(1.0, u64::MAX as f64) as u64
    });

    let mut master = SimRng::new(options.seed);
    let runs = if options.trajectory.is_some() {
        1
    } else {
        options.runs.max(1)
    };
    let duration = options
        .trajectory
        .as_ref()
        .map_or(options.duration, Trajectory::duration)
        .max(0.0);
    let dt = 1.0 / options.detection_hz;
    let frames_per_run = (duration * options.detection_hz).round() as u64;
    let odom_every = (options.detection_hz / options.odometry_hz)
        .round()
        .max(1.0) as u64;
    let info_every = (options.detection_hz / options.camera_info_hz)
        .round()
        .max(1.0) as u64;
    let total = frames_per_run * u64::from(runs);
    let route: Option<Route> = match (options.route, &options.trajectory) {
        (RouteKind::Tour, None) => plan_route(qmap, map.robot_radius + ROUTE_MARGIN_M),
        _ => None,
    };
    summary.regions_unreachable = route.as_ref().map(|r| r.unreachable_regions);
    summary.route_length = route.as_ref().map(Route::length);
    summary.regions_mapped = qmap.mapped_regions().len();
    let mut visited = vec![false; qmap.mapped_regions().len()];
    let mut run_start = START_NS;
    for run in 0..runs {
        let mut drive_rng = master.fork(3 * u64::from(run));
        let mut people_rng = master.fork(3 * u64::from(run) + 1);
        let mut sensor_rng = master.fork(3 * u64::from(run) + 2);
        // Images draw from their own stream, so the rest of the log is the same without them.
        let mut image_rng = SimRng::new(
            options.seed ^ 0x5EED_1A6E_0000_0000 ^ u64::from(run).wrapping_mul(0x9E37_79B9),
        );
        let mut driver = match &route {
            Some(r) => Driver::Route(RouteDriver::new(r, map, options.drive, &mut drive_rng)),
            None => Driver::Loops(LoopDriver::new(map, options.drive, &mut drive_rng)),
        };
        let center = landmarks_center(map);
        let mut people = People::new(options.people, center, 7.0);
        let mut odometer = Odometer::default();
        let mut last_odom: Option<(u64, Pose2)> = None;
        for frame in 0..frames_per_run {
            let t = frame as f64 * dt;
            let time_ns = run_start + (t * 1e9).round() as u64;
            let truth = match &options.trajectory {
                Some(tr) => tr.at(t),
                None if frame == 0 => driver.pose(),
                None => driver.step(map, dt, &mut drive_rng),
            };
            people.step(dt, &mut people_rng);
            odometer.step(truth, &options.noise, &mut sensor_rng);
            if run == 0 && frame == 0 {
                sink.transforms(time_ns, &frames::camera_mount(time_ns, &map.camera), true)?;
                summary.messages += 1;
            }

            let location = qmap.locate(truth.point());
            match location {
                Location::Mapped(r) => visited[r] = true,
                Location::Inside(_) | Location::Outside => summary.frames_off_map += 1,
                Location::Negligible(_) => {}
            }
            let region = match location {
                Location::Mapped(r) | Location::Negligible(Some(r)) => qmap.regions()[r].id.clone(),
                Location::Negligible(None) => "negligible".to_owned(),
                Location::Inside(l) => format!("inside:{}", map.landmarks()[l].id),
                Location::Outside => "outside".to_owned(),
            };
            sink.ground_truth(
                time_ns,
                &StringMsg { data: region },
                &PoseStamped {
                    header: header(time_ns, MAP_FRAME),
                    pose: pose_msg(truth),
                },
            )?;
            summary.messages += 2;
            last_time_ns = time_ns;
            if let Some(segment) = path.push(time_ns, truth.point()) {
                sink.path(time_ns, &segment)?;
                summary.messages += 1;
            }
            if frame % info_every == 0 {
                sink.camera_info(time_ns, &camera_info(&k, time_ns))?;
                summary.messages += 1;
            }
            if frame % odom_every == 0 {
                let odom_pose = odometer.pose;
                let (v, w) = match last_odom {
                    Some((t0, p0)) => {
                        let span = (time_ns - t0) as f64 * 1e-9;
                        let ds =
                            ((odom_pose.x - p0.x).powi(2) + (odom_pose.y - p0.y).powi(2)).sqrt();
                        (
                            ds / span,
                            roc_core::angle::wrap(odom_pose.yaw - p0.yaw) / span,
                        )
                    }
                    None => (0.0, 0.0),
                };
                last_odom = Some((time_ns, odom_pose));
                let mut msg = Odometry {
                    header: header(time_ns, ODOM_FRAME),
                    child_frame_id: BASE_FRAME.into(),
                    pose: PoseWithCovariance {
                        pose: pose_msg(odom_pose),
                        covariance: Covariance::default(),
                    },
                    twist: TwistWithCovariance::default(),
                };
                msg.twist.twist.linear.x = v;
                msg.twist.twist.angular.z = w;
                for (i, var) in [(0, 0.01), (7, 0.01), (35, 0.005)] {
                    msg.pose.covariance.0[i] = var;
                }
                sink.odometry(time_ns, &msg)?;
                let tf = frames::moving_frames(time_ns, truth, odom_pose);
                sink.transforms(time_ns, &tf, false)?;
                summary.messages += 2;
            }

            let occluders = people.occluders(truth.point(), map.robot_radius);
            let world_from_cam = world_from_camera(&truth.isometry(), &map.camera);
            let boxes = modal_boxes(map, &world_from_cam, &occluders);
            let hdr = header(time_ns, OPTICAL_FRAME);
            let detections =
                sensors::detections(map, &boxes, &options.noise, &hdr, &mut sensor_rng);
            summary.objects[detections.len().min(3)] += 1;
            sink.detections(
                time_ns,
                &Detection2DArray {
                    header: hdr,
                    detections,
                },
            )?;
            summary.messages += 1;
            if let Some((renderer, frame_px)) = renderer.as_mut()
                && frame % image_every == 0
            {
                renderer.render(
                    map,
                    &k,
                    &world_from_cam,
                    &occluders,
                    &mut image_rng,
                    frame_px,
                );
                let depth = frame_px.depth_bytes();
                let image = |encoding: &str, step: u32, data| Image {
                    header: header(time_ns, OPTICAL_FRAME),
                    height: k.height,
                    width: k.width,
                    encoding: encoding.into(),
                    is_bigendian: 0,
                    step,
                    data,
                };
                let truth = true_boxes(map, frame_px, &boxes, &header(time_ns, OPTICAL_FRAME));
                sink.images(
                    time_ns,
                    &image("rgb8", 3 * k.width, &frame_px.rgb),
                    &image("16UC1", 2 * k.width, &depth),
                    &truth,
                )?;
                summary.messages += 3;
                summary.images += 1;
            }
            summary.frames += 1;
            if summary.frames % 256 == 0 && total > 0 {
                progress(summary.frames as f64 / total as f64);
            }
        }
        if let Some(segment) = path.end_run(last_time_ns) {
            sink.path(last_time_ns, &segment)?;
            summary.messages += 1;
        }
        run_start += ((duration + RUN_SPACING_S) * 1e9).round() as u64;
    }
    progress(1.0);
    summary.regions_visited = visited.iter().filter(|&&v| v).count();
    Ok(summary)
}
