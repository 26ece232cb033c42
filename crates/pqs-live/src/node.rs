//! `pqs live`: the localiser as a ROS 2 node.
//!
//! Subscribes to detections (and optionally odometry and camera info), hands each message to a
//! [`Localizer`] stamped with its header time (the receive time when the stamp is zero), and
//! publishes every frame's region (latched), belief and pose. One thread runs the
//! node: inputs are taken camera info first, then odometry, then detections, so a message that
//! arrived before a detection is used by that detection's frame, as in a log.
//!
//! It keeps running through what live topics do: a malformed message is logged and skipped, a
//! message older than the last one of its topic is logged and dropped, and a publisher that
//! goes away and comes back is matched again by DDS discovery (a pause longer than
//! [`RUN_GAP_S`] starts a new run, as in a log).

use std::pin::pin;
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures::stream::{FusedStream, StreamExt};
use futures::{FutureExt, select_biased};
use log::{debug, info, warn};
use pqs_filter::Detection;
use roc_core::QualitativeMap;
use ros2_client::{
    Message, MessageInfo, Node, NodeName, NodeOptions, Publisher, ServiceMapping, ServiceTypeName,
    Subscription,
};
use serde::{Deserialize, Serialize};

use super::{
    LiveError, Network, advertise, context, latched_qos, now_ns, reliable_qos, sensor_qos,
    subscribe, topic_name,
};
use pqs_engine::{Localizer, RUN_GAP_S};
use pqs_ros::convert::to_detections;
use pqs_ros::markers::{BeliefMarkers, map_markers};
use pqs_ros::msgs::{
    CameraInfo, Detection2DArray, Float64MultiArray, MarkerArray, Odometry,
    PoseWithCovarianceStamped, StringMsg,
};
use pqs_ros::published::{belief_label, belief_message, belief_pose, region_message};
use pqs_ros::topics::{
    BELIEF_MARKERS, CAMERA_INFO_TYPE, DETECTIONS_TYPE, FLOAT_ARRAY_TYPE, MAP_MARKERS,
    MARKER_ARRAY_TYPE, ODOMETRY_TYPE, POSE_COV_TYPE, STRING_TYPE,
};

/// `std_msgs/msg/Empty` (and `std_srvs/srv/Empty`'s request and response): ROS 2 gives an empty
/// message one placeholder byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Empty {
    /// Always 0 (rosidl's `structure_needs_at_least_one_member`).
    pub structure_needs_at_least_one_member: u8,
}

impl Message for Empty {}

/// The ROS type of the reset topic.
pub const EMPTY_TYPE: &str = "std_msgs/msg/Empty";

/// How the node is named, where it listens and what it publishes.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Node name.
    pub node_name: String,
    /// Node namespace (`/` for none); relative topic names resolve in it.
    pub namespace: String,
    /// Domain and interfaces.
    pub network: Network,
    /// `vision_msgs/msg/Detection2DArray` input.
    pub detections_topic: String,
    /// `nav_msgs/msg/Odometry` input, if any.
    pub odometry_topic: Option<String>,
    /// `sensor_msgs/msg/CameraInfo` input, if any.
    pub camera_info_topic: Option<String>,
    /// Region output (`std_msgs/msg/String`, latched).
    pub region_topic: String,
    /// Belief output (`std_msgs/msg/Float64MultiArray`).
    pub belief_topic: String,
    /// Pose output (`geometry_msgs/msg/PoseWithCovarianceStamped`).
    pub pose_topic: String,
    /// The map as `visualization_msgs/msg/MarkerArray`, published once, latched.
    pub map_topic: String,
    /// The belief as `visualization_msgs/msg/MarkerArray`, when it changes visibly.
    pub belief_markers_topic: String,
    /// Reset topic (`std_msgs/msg/Empty`), if any.
    pub reset_topic: Option<String>,
    /// Reset service (`std_srvs/srv/Empty`), if any.
    pub reset_service: Option<String>,
    /// How the reset service maps requests and replies onto DDS: `Enhanced` (Fast DDS, the
    /// ROS 2 default), `Cyclone` (rmw_cyclonedds) or `Basic`.
    pub service_mapping: ServiceMapping,
    /// Read the inputs reliably (then only reliable publishers match) instead of best effort.
    pub reliable_inputs: bool,
    /// History depth of the input readers.
    pub input_depth: usize,
    /// Seconds between progress lines in the log (0: none).
    pub stats_every_s: f64,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            node_name: "pqs_localiser".into(),
            namespace: "/".into(),
            network: Network {
                domain_id: 0,
                loopback_only: false,
            },
            detections_topic: "/detections".into(),
            odometry_topic: Some("/odom".into()),
            camera_info_topic: None,
            region_topic: "/pqs/region".into(),
            belief_topic: "/pqs/belief".into(),
            pose_topic: "/pqs/pose".into(),
            map_topic: MAP_MARKERS.into(),
            belief_markers_topic: BELIEF_MARKERS.into(),
            reset_topic: Some("/pqs/reset".into()),
            reset_service: Some("/pqs/reset".into()),
            service_mapping: ServiceMapping::Enhanced,
            reliable_inputs: false,
            input_depth: 10,
            stats_every_s: 10.0,
        }
    }
}

/// What a node did, for its last log line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveSummary {
    /// Frames made (detection messages used).
    pub frames: u64,
    /// Odometry and camera info messages used.
    pub other_messages: u64,
    /// Messages that did not decode.
    pub malformed: u64,
    /// Messages older than the last of their topic, dropped.
    pub out_of_order: u64,
    /// Resets (topic and service).
    pub resets: u64,
    /// Outputs that could not be published.
    pub publish_errors: u64,
}

/// One input topic: its name, and the stamp of its last message used.
struct Input {
    topic: String,
    last_ns: Option<u64>,
}

impl Input {
    fn new(topic: &str) -> Input {
        Input {
            topic: topic.to_owned(),
            last_ns: None,
        }
    }
}

/// Index of the detections, odometry and camera info in [`Inputs`].
const DET: usize = 0;
/// See [`DET`].
const ODOM: usize = 1;
/// See [`DET`].
const INFO: usize = 2;

/// The inputs, which share one timeline.
struct Inputs([Input; 3]);

impl Inputs {
    /// The time to stamp a message of input `k` with (its header stamp, or now when that is
    /// zero), or `None` when it is older than the last one of its topic. A jump back by more
    /// than [`RUN_GAP_S`] is a new timeline (a log played again, a simulator restarted), not
    /// disorder: the filters and odometry are reset, as for a new run of a log, and every
    /// input starts over.
    fn admit(
        &mut self,
        k: usize,
        stamp_ns: u64,
        summary: &mut LiveSummary,
        localizer: &mut Localizer,
    ) -> Option<u64> {
        let t = if stamp_ns == 0 { now_ns() } else { stamp_ns };
        let input = &self.0[k];
        if let Some(last) = input.last_ns
            && t < last
        {
            let back = (last - t) as f64 * 1e-9;
            if back > RUN_GAP_S {
                info!(
                    "{}: time went back {back:.3} s: a new timeline, starting a new run",
                    input.topic
                );
                localizer.reset();
                for i in &mut self.0 {
                    i.last_ns = None;
                }
            } else {
                summary.out_of_order += 1;
                warn!(
                    "{}: dropped a message stamped {:.6} s, older than the last one ({:.6} s)",
                    input.topic,
                    t as f64 * 1e-9,
                    last as f64 * 1e-9
                );
                return None;
            }
        }
        self.0[k].last_ns = Some(t);
        Some(t)
    }
}

/// The outputs: region, belief, pose and the belief's markers per frame (the map's markers
/// are published once, at start).
struct Outputs {
    /// The map's markers, published once at start (kept: a latched publisher that is dropped
    /// stops answering late joiners).
    _map: Publisher<MarkerArray>,
    region: Publisher<StringMsg>,
    belief: Publisher<Float64MultiArray>,
    pose: Publisher<PoseWithCovarianceStamped>,
    belief_markers: Publisher<MarkerArray>,
    markers: BeliefMarkers,
    label: String,
}

impl Outputs {
    /// Publishes the last mode's region, belief and pose at `time_ns`, and the belief's markers
    /// when they changed visibly.
    fn publish(
        &mut self,
        localizer: &Localizer,
        best: usize,
        time_ns: u64,
        summary: &mut LiveSummary,
    ) {
        let qmap = localizer.qmap();
        let Some(belief) = localizer.belief(localizer.modes().len().saturating_sub(1)) else {
            return;
        };
        let results = [
            self.region
                .publish(region_message(qmap, best))
                .map_err(|e| format!("region: {e:?}")),
            self.belief
                .publish(belief_message(&self.label, belief))
                .map_err(|e| format!("belief: {e:?}")),
            self.pose
                .publish(belief_pose(qmap, belief, time_ns))
                .map_err(|e| format!("pose: {e:?}")),
            match self.markers.update(belief, best, time_ns) {
                Some(m) => self
                    .belief_markers
                    .publish(m)
                    .map_err(|e| format!("belief markers: {e:?}")),
                None => Ok(()),
            },
        ];
        for r in results {
            if let Err(e) = r {
                summary.publish_errors += 1;
                warn!("publishing {e}");
            }
        }
    }
}

fn node_name(options: &LiveOptions) -> Result<NodeName, LiveError> {
    NodeName::new(&options.namespace, &options.node_name).map_err(|e| LiveError::Name {
        name: format!("{} in {}", options.node_name, options.namespace),
        why: format!("{e:?}"),
    })
}

/// The node's inputs: detections always, the others when switched on.
struct Subscriptions {
    detections: Subscription<Detection2DArray>,
    odometry: Option<Subscription<Odometry>>,
    camera_info: Option<Subscription<CameraInfo>>,
    reset: Option<Subscription<Empty>>,
}

impl Subscriptions {
    fn new(node: &mut Node, options: &LiveOptions) -> Result<Subscriptions, LiveError> {
        let qos = if options.reliable_inputs {
            reliable_qos(options.input_depth)
        } else {
            sensor_qos(options.input_depth)
        };
        Ok(Subscriptions {
            detections: subscribe(
                node,
                &options.detections_topic,
                DETECTIONS_TYPE,
                qos.clone(),
            )?,
            odometry: match &options.odometry_topic {
                Some(t) => Some(subscribe(node, t, ODOMETRY_TYPE, qos.clone())?),
                None => None,
            },
            camera_info: match &options.camera_info_topic {
                Some(t) => Some(subscribe(node, t, CAMERA_INFO_TYPE, qos)?),
                None => None,
            },
            reset: match &options.reset_topic {
                Some(t) => Some(subscribe(node, t, EMPTY_TYPE, reliable_qos(10))?),
                None => None,
            },
        })
    }
}

impl Outputs {
    /// The publishers of every frame's outputs; the map's markers are published now, latched,
    /// so a viewer that joins later still gets them.
    fn new(
        node: &mut Node,
        options: &LiveOptions,
        qmap: &QualitativeMap,
    ) -> Result<Outputs, LiveError> {
        let map =
            advertise::<MarkerArray>(node, &options.map_topic, MARKER_ARRAY_TYPE, latched_qos())?;
        map.publish(map_markers(qmap, now_ns()).array)
            .map_err(LiveError::dds)?;
        Ok(Outputs {
            region: advertise(node, &options.region_topic, STRING_TYPE, latched_qos())?,
            belief: advertise(
                node,
                &options.belief_topic,
                FLOAT_ARRAY_TYPE,
                reliable_qos(10),
            )?,
            pose: advertise(node, &options.pose_topic, POSE_COV_TYPE, reliable_qos(10))?,
            belief_markers: advertise(
                node,
                &options.belief_markers_topic,
                MARKER_ARRAY_TYPE,
                reliable_qos(10),
            )?,
            _map: map,
            markers: BeliefMarkers::new(qmap),
            label: belief_label(qmap),
        })
    }
}

/// What the node does with each event: the localiser, the inputs' timeline, the outputs and
/// the tallies.
struct Handler {
    localizer: Localizer,
    inputs: Inputs,
    outputs: Outputs,
    /// The last frame's detections (kept to reuse the allocation).
    detections: Vec<Detection>,
    summary: LiveSummary,
    /// Time spent handling events since the last progress line.
    busy: Duration,
    /// How long the last frames took, from their arrival to their last output.
    frame_times: FrameTimes,
}

/// The handling times of the last [`FrameTimes::KEPT`] frames, s, for the last log line: what
/// the node itself adds to the latency, apart from DDS.
#[derive(Debug, Default)]
struct FrameTimes {
    seconds: Vec<f32>,
    next: usize,
}

impl FrameTimes {
    /// Frames kept (a ring: a long run reports its last hour at 30 Hz).
    const KEPT: usize = 1 << 17;

    fn push(&mut self, d: Duration) {
        let s = d.as_secs_f32();
        if self.seconds.len() < Self::KEPT {
            self.seconds.push(s);
        } else {
            self.seconds[self.next] = s;
        }
        self.next = (self.next + 1) % Self::KEPT;
    }

    /// `(p50, p99)` in ms, `None` before the first frame.
    fn percentiles_ms(&self) -> Option<(f64, f64)> {
        let mut v = self.seconds.clone();
        if v.is_empty() {
            return None;
        }
        v.sort_unstable_by(f32::total_cmp);
        let at = |q: f64| f64::from(v[((v.len() - 1) as f64 * q).round() as usize]) * 1e3;
        Some((at(0.5), at(0.99)))
    }
}

impl Handler {
    fn handle(&mut self, event: Event) {
        let started = Instant::now();
        let (localizer, summary) = (&mut self.localizer, &mut self.summary);
        match event {
            Event::Info(Ok((m, _))) => {
                debug!("camera info stamped {}", m.header.stamp.to_nanos());
                if self
                    .inputs
                    .admit(INFO, m.header.stamp.to_nanos(), summary, localizer)
                    .is_some()
                {
                    match m.intrinsics() {
                        Some(k) => {
                            localizer.on_camera_info(k);
                            summary.other_messages += 1;
                        }
                        None => {
                            summary.malformed += 1;
                            warn!("skipped a camera info with unusable intrinsics");
                        }
                    }
                }
            }
            Event::Odom(Ok((m, _))) => {
                debug!("odometry stamped {}", m.header.stamp.to_nanos());
                if let Some(t) =
                    self.inputs
                        .admit(ODOM, m.header.stamp.to_nanos(), summary, localizer)
                {
                    let p = m.pose.pose.position;
                    if localizer.on_odometry(t, p.x, p.y, m.pose.pose.orientation.yaw()) {
                        summary.other_messages += 1;
                    } else {
                        summary.malformed += 1;
                        warn!("skipped an odometry message whose position is not finite");
                    }
                }
            }
            Event::Detections(Ok((m, _))) => {
                debug!("detections stamped {}", m.header.stamp.to_nanos());
                if let Some(t) =
                    self.inputs
                        .admit(DET, m.header.stamp.to_nanos(), summary, localizer)
                {
                    to_detections(m, &mut self.detections);
                    let frame = localizer.on_detections(t, &self.detections);
                    summary.frames += 1;
                    let best = frame.outputs.last().copied().unwrap_or(0);
                    self.outputs
                        .publish(localizer, best, frame.time_ns, summary);
                    self.frame_times.push(started.elapsed());
                    debug!(
                        "frame {} at {:.6} s: {} landmarks → {}",
                        frame.index,
                        frame.time_ns as f64 * 1e-9,
                        frame.objects,
                        localizer
                            .qmap()
                            .regions()
                            .get(best)
                            .map_or("?", |r| r.id.as_str())
                    );
                }
            }
            Event::Info(Err(e)) | Event::Odom(Err(e)) | Event::Detections(Err(e)) => {
                summary.malformed += 1;
                warn!("skipped a message that does not decode: {e:?}");
            }
            Event::Reset(why) => {
                localizer.reset();
                summary.resets += 1;
                info!("reset to the uniform belief ({why})");
            }
        }
        self.busy += started.elapsed();
    }

    /// The progress line of the last `elapsed`.
    fn log_progress(&mut self, elapsed: Duration) {
        let s = &self.summary;
        info!(
            "{} frames, {} malformed, {} out of order; busy {:.1} % of the last {:.0} s",
            s.frames,
            s.malformed,
            s.out_of_order,
            100.0 * self.busy.as_secs_f64() / elapsed.as_secs_f64().max(1e-9),
            elapsed.as_secs_f64()
        );
        self.busy = Duration::ZERO;
    }
}

/// Runs the node until `stop` completes; `localizer` holds the map and the filter modes (the
/// last mode's region is published). Returns what it did.
pub fn run(
    options: &LiveOptions,
    localizer: Localizer,
    stop: impl std::future::Future<Output = ()>,
) -> Result<LiveSummary, LiveError> {
    let qmap = Arc::clone(localizer.qmap());
    let ctx = context(options.network)?;
    let mut node = ctx
        .new_node(node_name(options)?, NodeOptions::new().enable_rosout(true))
        .map_err(LiveError::dds)?;
    let subscriptions = Subscriptions::new(&mut node, options)?;
    let outputs = Outputs::new(&mut node, options, &qmap)?;
    let server = match &options.reset_service {
        Some(name) => Some(
            node.create_server::<Empty, Empty>(
                options.service_mapping,
                &topic_name(name)?,
                &ServiceTypeName::new("std_srvs", "Empty"),
                reliable_qos(10),
                reliable_qos(10),
            )
            .map_err(LiveError::dds)?,
        ),
        None => None,
    };
    let spinner = node.spinner().map_err(LiveError::dds)?;
    info!(
        "node {} on domain {}{}: {} → {}, {}, {} ({} mode, {} regions)",
        node.fully_qualified_name(),
        options.network.domain_id,
        if options.network.loopback_only {
            " (loopback only)"
        } else {
            ""
        },
        options.detections_topic,
        options.region_topic,
        options.belief_topic,
        options.pose_topic,
        localizer.modes().last().map_or("?", |m| m.name()),
        qmap.mapped_regions().len(),
    );
    info!("ready");

    let mut handler = Handler {
        localizer,
        inputs: Inputs([
            Input::new(&options.detections_topic),
            Input::new(options.odometry_topic.as_deref().unwrap_or("/odom")),
            Input::new(
                options
                    .camera_info_topic
                    .as_deref()
                    .unwrap_or("/camera_info"),
            ),
        ]),
        outputs,
        detections: Vec::new(),
        summary: LiveSummary::default(),
        busy: Duration::ZERO,
        frame_times: FrameTimes::default(),
    };
    let subs = &subscriptions;
    let mut det_stream = optional_stream(Some(subs.detections.async_stream().boxed_local()));
    let mut odom_stream = optional_stream(
        subs.odometry
            .as_ref()
            .map(|s| s.async_stream().boxed_local()),
    );
    let mut info_stream = optional_stream(
        subs.camera_info
            .as_ref()
            .map(|s| s.async_stream().boxed_local()),
    );
    let mut reset_stream =
        optional_stream(subs.reset.as_ref().map(|s| s.async_stream().boxed_local()));
    let mut service_stream = optional_stream(
        server
            .as_ref()
            .map(|s| s.receive_request_stream().boxed_local()),
    );
    let mut stop = pin!(stop.fuse());
    let mut spin = pin!(spinner.spin().fuse());
    let mut last_stats = Instant::now();
    let stats_every = Duration::from_secs_f64(options.stats_every_s.max(0.0));

    futures::executor::block_on(async {
        loop {
            let event = select_biased! {
                () = stop => break,
                r = info_stream.next() => match r { Some(r) => Event::Info(r), None => continue },
                r = odom_stream.next() => match r { Some(r) => Event::Odom(r), None => continue },
                r = reset_stream.next() => match r {
                    Some(Ok(_)) => Event::Reset("topic"),
                    Some(Err(e)) => { warn!("reset topic: {e:?}"); continue }
                    None => continue,
                },
                r = service_stream.next() => match r {
                    Some(Ok((id, _))) => {
                        if let Some(server) = &server
                            && let Err(e) = server.async_send_response(id, Empty::default()).await
                        {
                            warn!("reset service: cannot answer: {e:?}");
                        }
                        Event::Reset("service")
                    }
                    Some(Err(e)) => { warn!("reset service: {e:?}"); continue }
                    None => continue,
                },
                r = det_stream.next() => match r { Some(r) => Event::Detections(r), None => continue },
                r = spin => {
                    if let Err(e) = r {
                        warn!("the node's spinner stopped: {e:?}");
                    }
                    continue;
                }
            };
            handler.handle(event);
            if !stats_every.is_zero() && last_stats.elapsed() >= stats_every {
                handler.log_progress(last_stats.elapsed());
                last_stats = Instant::now();
            }
        }
    });
    // The spinner stopped with the loop (its future is gone); the node goes with `node`.
    drop(node);
    let s = handler.summary;
    let took = handler
        .frame_times
        .percentiles_ms()
        .map_or(String::new(), |(p50, p99)| {
            format!("; a frame took p50 {p50:.3} ms, p99 {p99:.3} ms from arrival to last output")
        });
    info!(
        "stopped: {} frames, {} other messages, {} malformed, {} out of order, {} resets{took}",
        s.frames, s.other_messages, s.malformed, s.out_of_order, s.resets
    );
    Ok(s)
}

/// The result of reading one input.
type Read<M> = ros2_client::ReadResult<(M, MessageInfo)>;

/// One thing for the node to do.
// One lives on the stack at a time; boxing the odometry would allocate per message.
#[allow(clippy::large_enum_variant)]
enum Event {
    Info(Read<CameraInfo>),
    Odom(Read<Odometry>),
    Detections(Read<Detection2DArray>),
    Reset(&'static str),
}

/// A stream, or one that never yields when the input is switched off.
fn optional_stream<'a, T: 'a>(
    s: Option<futures::stream::LocalBoxStream<'a, T>>,
) -> impl FusedStream<Item = T> + Unpin + 'a {
    s.unwrap_or_else(|| futures::stream::pending().boxed_local())
        .fuse()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_give_the_median_and_p99_of_the_last_frames() {
        let mut t = FrameTimes::default();
        assert_eq!(t.percentiles_ms(), None);
        // 1..=100 ms: the median rounds to the 51st value, p99 to the 99th.
        for ms in 1..=100u64 {
            t.push(Duration::from_millis(ms));
        }
        let (p50, p99) = t.percentiles_ms().expect("frames");
        assert!(
            (p50 - 51.0).abs() < 1e-3 && (p99 - 99.0).abs() < 1e-3,
            "{p50} {p99}"
        );
        // Past the ring's size the oldest go: all that is left is the 5 ms frames.
        for _ in 0..FrameTimes::KEPT {
            t.push(Duration::from_millis(5));
        }
        let (p50, p99) = t.percentiles_ms().expect("frames");
        assert!(
            (p50 - 5.0).abs() < 1e-3 && (p99 - 5.0).abs() < 1e-3,
            "{p50} {p99}"
        );
    }
}
