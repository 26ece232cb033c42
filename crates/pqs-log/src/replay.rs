//! Replay: a log's records → detections → perception → PP and the filters → per-frame results.
//!
//! [`Replay`] is fed records in file order ([`Replay::feed`]) and answers a [`Frame`] for each
//! detection message; the caller decides what to write (tables, CSV, an annotated log). It
//! never panics on bad data: messages it cannot use are counted in [`Problems`].
//!
//! Frames come from one [`Source`]: the detection topic, or (when the log has none, or when
//! asked with [`TopicChoice::from_images`]) colour and registered depth images, segmented by
//! [`pqs_vision::Segmenter`] into the same detections.

use std::collections::{BTreeMap, VecDeque};
use std::io::Read;
use std::sync::Arc;

use pqs_engine::{Localizer, LocalizerOptions};
use pqs_filter::evaluation::Report;
use pqs_filter::perception::PerceptionWarnings;
use pqs_filter::{Detection, FitOptions, LearnedModels, Mode};
use roc_core::camera::Intrinsics;
use roc_core::{DeriveOptions, Map, QualitativeMap};

use crate::error::{LogError, WantedTopic};
use crate::{ChannelInfo, LogReader, LogRecord, MAP_ATTACHMENT, SIMULATION_METADATA};
use pqs_ros::convert::{same_type, to_detections_v3};
use pqs_ros::msgs::{self, CameraInfo, IMAGE_TYPE, Image};
use pqs_ros::schema::{self, DetectionLayout};
use pqs_ros::topics::*;
use pqs_ros::{CdrError, decode, decode_borrowed};
use pqs_vision::{
    ColorEncoding, ColorImage, DepthEncoding, DepthImage, SegmentOptions, Segmenter, VisionError,
};

pub use pqs_engine::{Frame, PP_VIEW, RUN_GAP_S};

/// Inputs kept before the map is known (a log whose map attachment comes after its first
/// messages), at most this many: only the last ones change what the first frames see.
const EARLY_INPUTS: usize = 1024;

/// Which topics to use; `None` chooses by type (ground truth by its topic name).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicChoice {
    /// Detection topic.
    pub detections: Option<String>,
    /// Odometry topic.
    pub odometry: Option<String>,
    /// Camera info topic.
    pub camera_info: Option<String>,
    /// Ground-truth region topic.
    pub ground_truth: Option<String>,
    /// Colour image topic (default: the first `sensor_msgs/msg/Image` topic whose name does
    /// not contain `depth`).
    pub color_image: Option<String>,
    /// Registered depth image topic (default: the first image topic whose name contains
    /// `depth`).
    pub depth_image: Option<String>,
    /// Segment the images even when the log has detections (which are then ignored).
    pub from_images: bool,
    /// Read no odometry: the filters predict without motion.
    pub no_odometry: bool,
    /// Read no camera info: the map's camera is used.
    pub no_camera_info: bool,
}

impl TopicChoice {
    /// The topics the user named, each with the slot it fills.
    fn named(&self) -> impl Iterator<Item = (&str, Slot)> {
        [
            (&self.detections, Slot::Detections),
            (&self.odometry, Slot::Odometry),
            (&self.camera_info, Slot::CameraInfo),
            (&self.ground_truth, Slot::GroundTruth),
            (&self.depth_image, Slot::DepthImage),
            (&self.color_image, Slot::ColorImage),
        ]
        .into_iter()
        .filter_map(|(choice, slot)| choice.as_deref().map(|topic| (topic, slot)))
    }
}

/// Where a replay's frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `vision_msgs/msg/Detection2DArray` messages.
    Detections,
    /// Colour + depth `sensor_msgs/msg/Image` pairs, segmented.
    Images,
}

impl Source {
    /// `detections` or `images` (the report's `source` field).
    pub fn name(self) -> &'static str {
        match self {
            Source::Detections => "detections",
            Source::Images => "images",
        }
    }
}

/// Counts of messages that could not be used, by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Problems {
    /// Messages on a chosen topic whose encoding is not `cdr`.
    pub wrong_encoding: u64,
    /// Messages on a chosen topic whose schema does not parse or has an unknown layout.
    pub bad_schema: u64,
    /// Messages that do not decode.
    pub undecodable: u64,
    /// Image messages that cannot be segmented: size not matching `step`/`width`/`height`,
    /// unknown encoding, empty, depth not registered to the colour image.
    pub bad_images: u64,
    /// Colour or depth images that found no partner within [`IMAGE_PAIRING_NS`] of their
    /// stamp.
    pub unpaired_images: u64,
    /// With images: why some of the map's landmarks cannot be found by colour.
    pub colour_problems: Vec<String>,
    /// Detections skipped by perception (unknown id, bad box, …).
    pub perception: PerceptionWarnings,
    /// Channels of a wanted type ignored because another was chosen first.
    pub ignored_channels: Vec<String>,
    /// Why the accuracy is scored against the true pose located on the replayed map rather
    /// than the log's true region ids (they name another map's regions), if it is.
    pub truth_from_pose: Option<String>,
    /// The first few problems in words.
    pub examples: Vec<String>,
}

impl Problems {
    /// Messages skipped for any reason (perception warnings not included).
    pub fn messages(&self) -> u64 {
        self.wrong_encoding
            + self.bad_schema
            + self.undecodable
            + self.bad_images
            + self.unpaired_images
    }

    fn note(&mut self, text: String) {
        if self.examples.len() < 5 {
            self.examples.push(text);
        }
    }
}

/// Options of a replay.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// The map to use instead of the one stored in the log.
    pub map: Option<Map>,
    /// The map already derived (used before `map` and the log's own): saves deriving it again
    /// when the caller has it.
    pub qmap: Option<Arc<QualitativeMap>>,
    /// Topic choices.
    pub topics: TopicChoice,
    /// Region derivation.
    pub derive: DeriveOptions,
    /// What the localiser runs and records; its `truth_frame` scores against the true pose
    /// (`/pqs/ground_truth/pose`).
    pub localizer: LocalizerOptions,
}

/// The inputs a replay takes one channel each of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    Detections,
    Odometry,
    CameraInfo,
    GroundTruth,
    GroundTruthPose,
    ColorImage,
    DepthImage,
}

impl Slot {
    /// How many slots there are (the last is the highest).
    const COUNT: usize = Slot::DepthImage as usize + 1;

    /// The message type the slot reads.
    fn message_type(self) -> &'static str {
        match self {
            Slot::Detections => DETECTIONS_TYPE,
            Slot::Odometry => ODOMETRY_TYPE,
            Slot::CameraInfo => CAMERA_INFO_TYPE,
            Slot::GroundTruthPose => POSE_STAMPED_TYPE,
            Slot::ColorImage | Slot::DepthImage => IMAGE_TYPE,
            Slot::GroundTruth => STRING_TYPE,
        }
    }
}

/// What a channel's messages are to the replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// The input of its slot.
    Input(Slot),
    /// A wanted topic whose messages cannot be used: each is counted.
    BadSchema,
    /// A wanted topic not in CDR: each message is counted.
    WrongEncoding,
    Other,
}

/// An input that came before the map, handed to the localiser once it is made.
#[derive(Debug, Clone)]
enum EarlyInput {
    CameraInfo(Intrinsics),
    Odometry {
        time_ns: u64,
        x: f64,
        y: f64,
        yaw: f64,
    },
    GroundTruthRegion(String),
}

/// Replays one log: routes its records to a [`Localizer`].
pub struct Replay {
    options: ReplayOptions,
    roles: BTreeMap<u16, Role>,
    /// The channel chosen for each [`Slot`].
    chosen: [Option<u16>; Slot::COUNT],
    /// How the chosen detection channel lays its messages out.
    detection_layout: DetectionLayout,
    localizer: Option<Localizer>,
    /// Inputs before the map is known.
    early: VecDeque<EarlyInput>,
    problems: Problems,
    /// The last ground-truth pose message, decoded once, by the next frame.
    truth_pose_bytes: Vec<u8>,
    /// The last true region id read (its allocation reused message after message).
    truth_id: String,
    seen_topics: Vec<(String, String)>,
    /// The first topic the user named whose type is not its flag's: (topic, type, wanted).
    named_wrong_type: Option<(String, String, &'static str)>,
    /// Frames with a landmark in view.
    frames_seeing: u64,
    detections: Vec<Detection>,
    source: Option<Source>,
    images: ImagePath,
    /// What the log says its ground-truth region ids refer to: the attached map's text and
    /// the simulation's relations and resolution (m).
    truth_map: TruthMap,
}

/// The map a simulated log's true region ids name (see [`Replay::check_truth_map`]).
#[derive(Debug, Clone, Default)]
struct TruthMap {
    source: Option<String>,
    relations: Option<roc_core::RelationModel>,
    resolution: Option<f64>,
}

/// A colour or depth image waiting for its partner: stamp, size, step, encoding, bytes.
#[derive(Debug, Clone)]
struct Pending<E> {
    stamp_ns: Option<u64>,
    width: u32,
    height: u32,
    step: u32,
    encoding: Option<E>,
    big_endian: bool,
    data: Vec<u8>,
}

impl<E> Default for Pending<E> {
    fn default() -> Self {
        Pending {
            stamp_ns: None,
            width: 0,
            height: 0,
            step: 0,
            encoding: None,
            big_endian: false,
            data: Vec::new(),
        }
    }
}

impl<E> Pending<E> {
    fn store(&mut self, stamp_ns: u64, m: &Image<'_>, encoding: E) {
        self.stamp_ns = Some(stamp_ns);
        self.width = m.width;
        self.height = m.height;
        self.step = m.step;
        self.encoding = Some(encoding);
        self.big_endian = m.is_bigendian != 0;
        self.data.clear();
        self.data.extend_from_slice(m.data);
    }
}

/// A colour and a depth image pair when their stamps are at most this far apart, ns: drivers
/// stamp registered depth a few ms off the colour image, and less than a frame at 30 Hz, so
/// no image pairs twice.
pub const IMAGE_PAIRING_NS: u64 = 20_000_000;

/// Images of each kind kept waiting for a partner: enough for depth written a frame or two
/// after its colour image.
const IMAGES_WAITING: usize = 4;

/// The image path's state: the images waiting for a partner (oldest first), the topics used.
#[derive(Default)]
struct ImagePath {
    color: VecDeque<Pending<ColorEncoding>>,
    depth: VecDeque<Pending<DepthEncoding>>,
    color_topic: Option<String>,
    depth_topic: Option<String>,
    /// Whether the map's colours were checked for the segmentation.
    colours_checked: bool,
}

/// Queues `m` (stamped `stamp`) as the newest of `queue`; the oldest is dropped (and counted
/// in `unpaired`) when too many wait.
fn wait_for_partner<E>(
    queue: &mut VecDeque<Pending<E>>,
    stamp: u64,
    m: &Image<'_>,
    encoding: E,
    unpaired: &mut u64,
) {
    let mut slot = if queue.len() == IMAGES_WAITING {
        *unpaired += 1;
        queue.pop_front().unwrap_or_default()
    } else {
        Pending::default()
    };
    slot.store(stamp, m, encoding);
    queue.push_back(slot);
}

/// The waiting image of `queue` nearest to `stamp` within [`IMAGE_PAIRING_NS`], if any.
fn partner<E>(queue: &VecDeque<Pending<E>>, stamp: u64) -> Option<usize> {
    queue
        .iter()
        .enumerate()
        .filter_map(|(k, p)| Some((k, p.stamp_ns?.abs_diff(stamp))))
        .filter(|&(_, d)| d <= IMAGE_PAIRING_NS)
        .min_by_key(|&(_, d)| d)
        .map(|(k, _)| k)
}

impl Replay {
    /// A replay with `options`; the map comes from the options or the log's attachment.
    pub fn new(options: ReplayOptions) -> Result<Replay, LogError> {
        let mut replay = Replay {
            options,
            roles: BTreeMap::new(),
            chosen: [None; Slot::COUNT],
            detection_layout: DetectionLayout::V4,
            localizer: None,
            early: VecDeque::new(),
            problems: Problems::default(),
            truth_pose_bytes: Vec::new(),
            truth_id: String::new(),
            seen_topics: Vec::new(),
            named_wrong_type: None,
            frames_seeing: 0,
            detections: Vec::new(),
            source: None,
            images: ImagePath::default(),
            truth_map: TruthMap::default(),
        };
        if replay.options.localizer.modes.is_empty() {
            replay.options.localizer.modes.push(Mode::Paper);
        }
        if let Some(qmap) = replay.options.qmap.take() {
            replay.start_derived(qmap)?;
        } else if let Some(map) = replay.options.map.take() {
            replay.start(map)?;
        }
        Ok(replay)
    }

    /// The localiser, once the map is known.
    pub fn localizer(&self) -> Option<&Localizer> {
        self.localizer.as_ref()
    }

    /// Back to the uniform belief now ([`Localizer::reset`]).
    pub fn reset(&mut self) {
        if let Some(l) = &mut self.localizer {
            l.reset();
        }
        self.early
            .retain(|e| !matches!(e, EarlyInput::Odometry { .. }));
    }

    /// The filter modes, in output order.
    pub fn modes(&self) -> &[Mode] {
        &self.options.localizer.modes
    }

    /// The qualitative map, once known.
    pub fn qmap(&self) -> Option<&Arc<QualitativeMap>> {
        self.localizer.as_ref().map(Localizer::qmap)
    }

    /// The belief of filter `k` (mode order), once the map is known.
    pub fn belief(&self, k: usize) -> Option<&[f64]> {
        self.localizer.as_ref()?.belief(k)
    }

    /// The problems met so far.
    pub fn problems(&self) -> Problems {
        let mut p = self.problems.clone();
        p.perception = self
            .localizer
            .as_ref()
            .map_or_else(PerceptionWarnings::default, Localizer::perception_warnings);
        p
    }

    /// Frames replayed so far.
    pub fn frames(&self) -> u64 {
        self.localizer.as_ref().map_or(0, Localizer::frames)
    }

    /// Models fitted from the frames so far (with [`LocalizerOptions::fit`]).
    pub fn fitted_models(&self, options: FitOptions) -> Option<LearnedModels> {
        self.localizer.as_ref()?.fitted_models(options)
    }

    /// The tables over the frames so far (`None` before the map is known).
    pub fn report(&self) -> Option<Report> {
        self.localizer.as_ref().map(Localizer::report)
    }

    /// When the log's true region ids name the regions of another map than the one replayed
    /// on (another map file, other relations or resolution), scores against the true pose
    /// instead: `pqs replay log --relations full` of a log simulated with observable regions
    /// compared region "R3" of one map with region "R3" of the other.
    fn check_truth_map(&mut self) {
        // Already scored against the true pose in a frame the caller gave (`--truth-map`):
        // the log's region ids are ignored, and there is nothing to say about them.
        if self.options.localizer.truth_frame.is_some() {
            return;
        }
        let Some(localizer) = self.localizer.as_mut() else {
            return;
        };
        let qmap = localizer.qmap().clone();
        let t = &self.truth_map;
        // Relations and resolution first: other relations also restate the map's text. The
        // attachment comes before the metadata, so a later record may give a better reason.
        let reason = if let Some(r) = t.relations.filter(|&r| r != qmap.relations()) {
            Some(format!(
                "the log's true regions are those of its map with {r} relations, not {}",
                qmap.relations()
            ))
        } else if let Some(r) = t
            .resolution
            .filter(|&r| (r - qmap.options().resolution).abs() > 1e-12)
        {
            Some(format!(
                "the log's true regions are those of its map at resolution {r} m, not {} m",
                qmap.options().resolution
            ))
        } else if t
            .source
            .as_deref()
            .is_some_and(|s| s != qmap.map().source())
        {
            Some(
                "the log's true regions are those of the map attached to it, not this one; a \
                 map of the same place in another frame (a learned one) needs the true map to \
                 align with (`pqs replay --truth-map`)"
                    .into(),
            )
        } else {
            None
        };
        if let Some(reason) = reason {
            localizer.score_from_true_pose();
            self.problems.truth_from_pose = Some(reason);
        }
    }

    fn start(&mut self, map: Map) -> Result<(), LogError> {
        let qmap =
            QualitativeMap::derive_with(map, self.options.derive).map_err(LogError::Derive)?;
        self.start_derived(Arc::new(qmap))
    }

    fn start_derived(&mut self, qmap: Arc<QualitativeMap>) -> Result<(), LogError> {
        let mut localizer = Localizer::new(qmap, self.options.localizer.clone())?;
        for input in self.early.drain(..) {
            match input {
                EarlyInput::CameraInfo(k) => localizer.on_camera_info(k),
                EarlyInput::Odometry { time_ns, x, y, yaw } => {
                    if !localizer.on_odometry(time_ns, x, y, yaw) {
                        self.problems.undecodable += 1;
                    }
                }
                EarlyInput::GroundTruthRegion(id) => localizer.on_ground_truth_region(&id),
            }
        }
        self.localizer = Some(localizer);
        Ok(())
    }

    /// An input for the localiser, kept for it while the map is not known.
    fn early(&mut self, input: EarlyInput) {
        if self.early.len() == EARLY_INPUTS {
            self.early.pop_front();
        }
        self.early.push_back(input);
    }

    fn classify(&mut self, channel: &ChannelInfo) -> Role {
        self.seen_topics
            .push((channel.topic.clone(), channel.schema_name.clone()));
        let t = &self.options.topics;
        let want = |choice: &Option<String>, wanted_type: &str| match choice {
            Some(topic) => *topic == channel.topic,
            None => same_type(&channel.schema_name, wanted_type),
        };
        // A topic the user named takes its flag's slot, whatever type-based default would
        // claim it first.
        let named = t
            .named()
            .find(|&(topic, _)| topic == channel.topic)
            .map(|(_, slot)| slot);
        // Ground truth is never a detector's output (simulated logs carry the true boxes too).
        let truth_topic = t.detections.is_none() && channel.topic.starts_with("/pqs/ground_truth/");
        let slot_role = if named.is_some() {
            named
        } else if want(&t.detections, DETECTIONS_TYPE) && !truth_topic {
            Some(Slot::Detections)
        } else if want(&t.odometry, ODOMETRY_TYPE) {
            Some(Slot::Odometry)
        } else if want(&t.camera_info, CAMERA_INFO_TYPE) {
            Some(Slot::CameraInfo)
        } else if t.ground_truth.as_deref().unwrap_or(GROUND_TRUTH_REGION) == channel.topic {
            Some(Slot::GroundTruth)
        } else if channel.topic == GROUND_TRUTH_POSE {
            Some(Slot::GroundTruthPose)
        } else if t.depth_image.as_deref() == Some(channel.topic.as_str()) {
            Some(Slot::DepthImage)
        } else if t.color_image.as_deref() == Some(channel.topic.as_str()) {
            Some(Slot::ColorImage)
        } else if same_type(&channel.schema_name, IMAGE_TYPE) {
            // By name: depth topics say so (`/camera/depth/image_raw`, `…/aligned_depth_to_color/…`).
            let depth = channel.topic.to_ascii_lowercase().contains("depth");
            match (depth, &t.depth_image, &t.color_image) {
                (true, None, _) => Some(Slot::DepthImage),
                (false, _, None) => Some(Slot::ColorImage),
                _ => None,
            }
        } else {
            None
        };
        let Some(slot) = slot_role else {
            return Role::Other;
        };
        if (slot == Slot::Odometry && t.no_odometry)
            || (slot == Slot::CameraInfo && t.no_camera_info)
        {
            return Role::Other;
        }
        if let Some(first) = self.chosen[slot as usize]
            && first != channel.id
        {
            self.problems.ignored_channels.push(channel.topic.clone());
            return Role::Other;
        }
        self.chosen[slot as usize] = Some(channel.id);
        // A named topic of another type is the user's mistake, not a damaged log.
        if named.is_some()
            && !same_type(&channel.schema_name, slot.message_type())
            && self.named_wrong_type.is_none()
        {
            self.named_wrong_type = Some((
                channel.topic.clone(),
                channel.schema_name.clone(),
                slot.message_type(),
            ));
        }
        if channel.schema_encoding != "ros2msg" {
            // The layout is checked from ros2msg text; other schema encodings (ros2idl,
            // jsonschema, …) cannot be checked, so their bytes are not trusted.
            return self.bad_schema(
                channel,
                format!(
                    "schema encoding {:?}: PQS reads ros2msg schemas, as rosbag2 writes them",
                    channel.schema_encoding
                ),
            );
        }
        if slot == Slot::Detections {
            let text = String::from_utf8_lossy(&channel.schema_data);
            match schema::detection_layout(&text) {
                Ok(Some(layout)) => self.detection_layout = layout,
                Ok(None) => {
                    return self.bad_schema(channel, "a Detection2DArray layout PQS does not know (neither vision_msgs 4.x nor 3.x)".into());
                }
                Err(e) => return self.bad_schema(channel, e.to_string()),
            }
        } else {
            let wanted = slot.message_type();
            let text = String::from_utf8_lossy(&channel.schema_data);
            match schema::matches_known(wanted, &text) {
                Ok(true) => {}
                Ok(false) => {
                    return self.bad_schema(channel, format!("its schema is not {wanted}"));
                }
                Err(e) => return self.bad_schema(channel, e.to_string()),
            }
        }
        match slot {
            Slot::ColorImage => self.images.color_topic = Some(channel.topic.clone()),
            Slot::DepthImage => self.images.depth_topic = Some(channel.topic.clone()),
            _ => {}
        }
        if channel.message_encoding != "cdr" {
            self.problems.note(format!(
                "{}: message encoding {:?}, not cdr",
                channel.topic, channel.message_encoding
            ));
            return Role::WrongEncoding;
        }
        Role::Input(slot)
    }

    fn bad_schema(&mut self, channel: &ChannelInfo, why: String) -> Role {
        self.problems.note(format!(
            "{} ({}): {why}",
            channel.topic, channel.schema_name
        ));
        Role::BadSchema
    }

    /// Takes one record of the log; a detection message gives a frame.
    pub fn feed(&mut self, record: &LogRecord<'_>) -> Result<Option<Frame>, LogError> {
        match record {
            LogRecord::Channel(channel) => {
                let role = self.classify(channel);
                self.roles.insert(channel.id, role);
                Ok(None)
            }
            LogRecord::Attachment { name, data, .. } => {
                if name == MAP_ATTACHMENT {
                    let text = String::from_utf8_lossy(data);
                    if self.localizer.is_none() {
                        self.start(Map::from_toml(&text)?)?;
                    }
                    self.truth_map.source = Some(text.into_owned());
                    self.check_truth_map();
                }
                Ok(None)
            }
            LogRecord::Metadata(m) => {
                if m.name == SIMULATION_METADATA {
                    let get = |k: &str| m.metadata.get(k);
                    self.truth_map.relations = get("relations").and_then(|r| r.parse().ok());
                    self.truth_map.resolution = get("resolution_m").and_then(|r| r.parse().ok());
                    self.check_truth_map();
                }
                Ok(None)
            }
            LogRecord::Message {
                channel,
                log_time,
                data,
                ..
            } => {
                let role = self.roles.get(&channel.id).copied().unwrap_or(Role::Other);
                let frame = self.message(role, channel, *log_time, data)?;
                self.frames_seeing += u64::from(frame.as_ref().is_some_and(|f| f.objects > 0));
                Ok(frame)
            }
        }
    }

    /// Why a replay read to its end gave nothing to report, if it did: no frame, or frames
    /// whose every detection was skipped. Tables of nothing would pass for a result.
    pub fn nothing_usable(&self) -> Option<String> {
        let problems = self.problems();
        let (skipped_messages, skipped) = (problems.messages(), problems.perception.total());
        if self.frames() == 0 && skipped_messages > 0 {
            Some(format!(
                "no usable detection message ({skipped_messages} skipped, see the warnings above)"
            ))
        } else if self.frames() == 0 {
            Some("no detection message: nothing to replay".to_owned())
        } else if self.frames_seeing == 0 && skipped > 0 {
            Some(format!(
                "none of its {skipped} detections could be used (see the warning above): is the map the log's?"
            ))
        } else {
            None
        }
    }

    /// Whether frames were made and the log has ground truth, yet none could be scored: its
    /// true positions lie in no mapped region of this map.
    pub fn nothing_scored(&self) -> bool {
        self.frames() > 0
            && self.has_ground_truth()
            && self.report().is_none_or(|r| r.frames_evaluated == 0)
    }

    fn undecodable(&mut self, topic: &str, e: CdrError) {
        self.problems.undecodable += 1;
        self.problems.note(format!("{topic}: {e}"));
    }

    fn message(
        &mut self,
        role: Role,
        channel: &ChannelInfo,
        time_ns: u64,
        data: &[u8],
    ) -> Result<Option<Frame>, LogError> {
        match role {
            Role::Other => {}
            Role::BadSchema => self.problems.bad_schema += 1,
            Role::WrongEncoding => self.problems.wrong_encoding += 1,
            // Region ids of another map: the truth comes from the pose instead.
            Role::Input(Slot::GroundTruth) if self.options.localizer.truth_frame.is_some() => {}
            Role::Input(Slot::GroundTruth) => {
                match pqs_ros::lean::decode_string_into(data, &mut self.truth_id) {
                    Ok(()) => match &mut self.localizer {
                        Some(l) => l.on_ground_truth_region(&self.truth_id),
                        None => {
                            let id = self.truth_id.clone();
                            self.early(EarlyInput::GroundTruthRegion(id));
                        }
                    },
                    Err(e) => self.undecodable(&channel.topic, e),
                }
            }
            Role::Input(Slot::GroundTruthPose) => {
                // Decoded once, by the next frame: its true position and, in a negligible
                // region, the mapped region it is scored against.
                self.truth_pose_bytes.clear();
                self.truth_pose_bytes.extend_from_slice(data);
            }
            Role::Input(Slot::Odometry) => match pqs_ros::lean::decode_odometry_pose(data) {
                Ok(pose) => self.odometry(time_ns, &pose),
                Err(e) => self.undecodable(&channel.topic, e),
            },
            Role::Input(Slot::CameraInfo) => match decode::<CameraInfo>(data) {
                Ok(m) => self.camera_info(&m),
                Err(e) => self.undecodable(&channel.topic, e),
            },
            Role::Input(slot @ (Slot::ColorImage | Slot::DepthImage)) => {
                return self.image(slot == Slot::DepthImage, &channel.topic, data);
            }
            Role::Input(Slot::Detections) if self.options.topics.from_images => {}
            Role::Input(Slot::Detections) => {
                self.source = Some(Source::Detections);
                let decoded = match self.detection_layout {
                    DetectionLayout::V4 => {
                        pqs_ros::lean::decode_detections(data, &mut self.detections)
                    }
                    DetectionLayout::V3 => decode::<msgs::v3::Detection2DArray>(data).map(|m| {
                        to_detections_v3(m, &mut self.detections);
                    }),
                };
                match decoded {
                    Ok(()) => return self.frame(time_ns),
                    Err(e) => self.undecodable(&channel.topic, e),
                }
            }
        }
        Ok(None)
    }

    /// Whether the log's true region ids are not this map's: frames are scored against the
    /// true pose located on it (another map, other relations, `--truth-map`).
    pub fn relocates_truth(&self) -> bool {
        self.localizer
            .as_ref()
            .is_some_and(Localizer::scores_from_true_pose)
    }

    /// Whether the true pose is mapped into this map's frame from another (`--truth-map`).
    pub fn truth_in_another_frame(&self) -> bool {
        self.options
            .localizer
            .truth_frame
            .is_some_and(|f| f != [0.0; 3])
    }

    /// Whether the log has a ground-truth topic (region ids or the true pose).
    pub fn has_ground_truth(&self) -> bool {
        self.chosen[Slot::GroundTruth as usize].is_some()
            || self.chosen[Slot::GroundTruthPose as usize].is_some()
    }

    /// Where the frames come from, once the first frame has been made (or decided).
    pub fn source(&self) -> Option<Source> {
        self.source
    }

    /// The colour and depth image topics in use, if any.
    pub fn image_topics(&self) -> (Option<&str>, Option<&str>) {
        (
            self.images.color_topic.as_deref(),
            self.images.depth_topic.as_deref(),
        )
    }

    fn bad_image(&mut self, topic: &str, e: &VisionError) {
        self.problems.bad_images += 1;
        self.problems.note(format!("{topic}: {e}"));
    }

    /// One colour or depth image: kept until its partner of the same stamp arrives, then the
    /// pair is segmented into a frame. Ignored while the detection path runs.
    fn image(
        &mut self,
        is_depth: bool,
        topic: &str,
        data: &[u8],
    ) -> Result<Option<Frame>, LogError> {
        let detections_run = self.source == Some(Source::Detections)
            || (!self.options.topics.from_images
                && self.chosen[Slot::Detections as usize].is_some());
        if detections_run {
            return Ok(None);
        }
        if !self.images.colours_checked
            && let Some(qmap) = self.qmap()
        {
            let problems = Segmenter::colour_problems(qmap.map(), &SegmentOptions::default());
            self.problems.colour_problems = problems;
            self.images.colours_checked = true;
        }
        self.source = Some(Source::Images);
        let m: Image<'_> = match decode_borrowed(data) {
            Ok(m) => m,
            Err(e) => {
                self.undecodable(topic, e);
                return Ok(None);
            }
        };
        let stamp = m.header.stamp.to_nanos();
        if is_depth {
            match DepthImage::from_ros(
                m.data,
                m.width,
                m.height,
                m.step,
                &m.encoding,
                m.is_bigendian,
            ) {
                Ok(_) => {}
                Err(e) => {
                    self.bad_image(topic, &e);
                    return Ok(None);
                }
            }
            let Some(enc) = DepthEncoding::from_ros(&m.encoding) else {
                return Ok(None);
            };
            let unpaired = &mut self.problems.unpaired_images;
            wait_for_partner(&mut self.images.depth, stamp, &m, enc, unpaired);
        } else {
            if let Err(e) = ColorImage::from_ros(m.data, m.width, m.height, m.step, &m.encoding) {
                self.bad_image(topic, &e);
                return Ok(None);
            }
            let Some(enc) = ColorEncoding::from_ros(&m.encoding) else {
                return Ok(None);
            };
            let unpaired = &mut self.problems.unpaired_images;
            wait_for_partner(&mut self.images.color, stamp, &m, enc, unpaired);
        }
        // A colour image in a log without a depth topic is a frame of its own.
        if !is_depth && self.chosen[Slot::DepthImage as usize].is_none() {
            let color = self.images.color.pop_back().unwrap_or_default();
            return self.segment(topic, &color, None);
        }
        // Else the pair of stamps nearest within the tolerance: the image just queued and its
        // partner. Older images of either kind never pair after a newer one (frames stay in
        // time order): they are dropped, counted.
        let images = &mut self.images;
        let (color_at, depth_at) = if is_depth {
            match partner(&images.color, stamp) {
                Some(k) => (k, images.depth.len() - 1),
                None => return Ok(None),
            }
        } else {
            match partner(&images.depth, stamp) {
                Some(k) => (images.color.len() - 1, k),
                None => return Ok(None),
            }
        };
        self.problems.unpaired_images += (color_at + depth_at) as u64;
        let color = images
            .color
            .drain(..=color_at)
            .next_back()
            .unwrap_or_default();
        let depth = images
            .depth
            .drain(..=depth_at)
            .next_back()
            .unwrap_or_default();
        self.segment(topic, &color, Some(&depth))
    }

    /// Segments `color` (with `depth`, registered to it) into detections and makes the frame,
    /// at the colour image's stamp.
    fn segment(
        &mut self,
        topic: &str,
        c: &Pending<ColorEncoding>,
        d: Option<&Pending<DepthEncoding>>,
    ) -> Result<Option<Frame>, LogError> {
        let Some(time_ns) = c.stamp_ns else {
            return Ok(None);
        };
        if self.localizer.is_none() {
            return Err(LogError::NoMap);
        }
        let images = c
            .encoding
            .ok_or_else(|| VisionError::UnknownEncoding(String::new()))
            .and_then(|enc| ColorImage::new(&c.data, c.width, c.height, c.step as usize, enc))
            .and_then(|color| {
                let depth = match d.and_then(|d| Some((d, d.encoding?))) {
                    Some((d, enc)) => Some(DepthImage::new(
                        &d.data,
                        d.width,
                        d.height,
                        d.step as usize,
                        enc,
                        d.big_endian,
                    )?),
                    None => None,
                };
                Ok((color, depth))
            });
        let result = match images {
            Ok((color, depth)) => {
                let localizer = self.localizer.as_mut().ok_or(LogError::NoMap)?;
                if let Some(xy) = take_truth_pose(&mut self.truth_pose_bytes, &mut self.problems) {
                    localizer.on_ground_truth_pose(xy);
                }
                localizer.on_images(time_ns, &color, depth.as_ref())
            }
            Err(e) => Err(e),
        };
        match result {
            Ok(frame) => Ok(Some(frame)),
            Err(e) => {
                self.bad_image(topic, &e);
                Ok(None)
            }
        }
    }

    fn odometry(&mut self, time_ns: u64, pose: &msgs::Pose) {
        let p = pose.position;
        let yaw = pose.orientation.yaw();
        match &mut self.localizer {
            Some(l) => {
                if !l.on_odometry(time_ns, p.x, p.y, yaw) {
                    self.problems.undecodable += 1;
                }
            }
            None => self.early(EarlyInput::Odometry {
                time_ns,
                x: p.x,
                y: p.y,
                yaw,
            }),
        }
    }

    fn camera_info(&mut self, m: &CameraInfo) {
        let Some(k) = m.intrinsics() else {
            self.problems.undecodable += 1;
            self.problems
                .note("camera info with unusable intrinsics".into());
            return;
        };
        match &mut self.localizer {
            Some(l) => l.on_camera_info(k),
            None => self.early(EarlyInput::CameraInfo(k)),
        }
    }

    /// The frame of the detections just decoded.
    fn frame(&mut self, time_ns: u64) -> Result<Option<Frame>, LogError> {
        let Some(localizer) = self.localizer.as_mut() else {
            return Err(LogError::NoMap);
        };
        if let Some(xy) = take_truth_pose(&mut self.truth_pose_bytes, &mut self.problems) {
            localizer.on_ground_truth_pose(xy);
        }
        Ok(Some(localizer.on_detections(time_ns, &self.detections)))
    }

    /// Ends the replay: an error when the log had neither detections nor images (or no images
    /// with [`TopicChoice::from_images`]), listing what it has.
    pub fn finish(&self) -> Result<(), LogError> {
        if let Some((topic, found, wanted)) = &self.named_wrong_type {
            return Err(LogError::NamedTopicType {
                topic: topic.clone(),
                found: if found.is_empty() {
                    "without a schema".to_owned()
                } else {
                    found.clone()
                },
                wanted,
            });
        }
        // A named topic that never appeared: the replay ran without it, so its numbers would
        // not be the ones asked for (odometry and ground truth change every result). Named
        // detections are checked below, with the images that can stand in for them.
        if let Some((topic, _)) = self
            .options
            .topics
            .named()
            .find(|&(_, slot)| slot != Slot::Detections && self.chosen[slot as usize].is_none())
        {
            return Err(self.missing(WantedTopic::Named(topic.to_owned())));
        }
        let images = self.chosen[Slot::ColorImage as usize].is_some();
        if self.frames() > 0
            || (self.chosen[Slot::Detections as usize].is_some()
                && !self.options.topics.from_images)
            || images
        {
            return Ok(());
        }
        let wanted = match (
            &self.options.topics.detections,
            self.options.topics.from_images,
        ) {
            (_, true) => WantedTopic::ImagesToSegment,
            (Some(topic), false) => WantedTopic::Named(topic.clone()),
            (None, false) => WantedTopic::Detections,
        };
        Err(self.missing(wanted))
    }

    /// [`LogError::MissingTopic`] with the topics the log has.
    fn missing(&self, wanted: WantedTopic) -> LogError {
        let mut present: Vec<(String, String)> = self.seen_topics.clone();
        present.sort();
        present.dedup();
        LogError::MissingTopic { wanted, present }
    }
}

/// The true position of the ground-truth pose message kept for the next frame, if any; a
/// message that does not decode is counted.
fn take_truth_pose(bytes: &mut Vec<u8>, problems: &mut Problems) -> Option<[f64; 2]> {
    if bytes.is_empty() {
        return None;
    }
    let decoded = pqs_ros::lean::decode_pose_stamped(bytes);
    bytes.clear();
    match decoded {
        Ok(pose) => Some([pose.position.x, pose.position.y]),
        Err(e) => {
            problems.undecodable += 1;
            problems.note(format!("{GROUND_TRUTH_POSE}: {e}"));
            None
        }
    }
}

/// Streams `source` through `replay`, calling `sink` with every record and the frame it gave
/// and `progress` with the bytes read every 1024 frames and at the end.
/// A fault in the log ends the stream and is returned as `Ok(Some(error))`; a fault of the sink
/// is an `Err`.
pub fn drive<R: Read, E>(
    source: R,
    replay: &mut Replay,
    mut progress: impl FnMut(u64),
    mut sink: impl FnMut(&Replay, &LogRecord<'_>, Option<&Frame>) -> Result<(), E>,
) -> Result<Option<LogError>, E> {
    let mut reader = LogReader::new(source);
    let mut last_tick = 0u64;
    // The first fault of the log (ends the walk, reported) or of the sink (an error).
    let mut log_fault: Option<LogError> = None;
    let mut sink_fault: Option<E> = None;
    let walked = reader.visit(|record, bytes_read| {
        let frame = match replay.feed(&record) {
            Ok(f) => f,
            Err(e) => {
                log_fault = Some(e);
                return false;
            }
        };
        if let Err(e) = sink(replay, &record, frame.as_ref()) {
            sink_fault = Some(e);
            return false;
        }
        if replay.frames() >= last_tick + 1024 {
            last_tick = replay.frames();
            progress(bytes_read);
        }
        true
    });
    progress(reader.bytes_read());
    if let Some(e) = sink_fault {
        return Err(e);
    }
    if let Some(e) = log_fault.or(walked.err()) {
        return Ok(Some(e));
    }
    Ok(replay.finish().err())
}

/// The report JSON of `pqs replay --report`: the tables, the log's name and the problems.
pub fn report_json(replay: &Replay, report: &Report, log: &str) -> serde_json::Value {
    let mut json = report.to_json();
    json["log"] = serde_json::json!(log);
    json["problems"] = problems_json(replay);
    json["source"] = serde_json::json!(replay.source().map(Source::name));
    json
}

/// The problems as JSON for the report.
pub fn problems_json(replay: &Replay) -> serde_json::Value {
    let p = replay.problems();
    serde_json::json!({
        "wrong_encoding": p.wrong_encoding,
        "bad_schema": p.bad_schema,
        "undecodable": p.undecodable,
        "bad_images": p.bad_images,
        "unpaired_images": p.unpaired_images,
        "colour_problems": p.colour_problems,
        "perception": {
            "unknown_landmark": p.perception.unknown_landmark,
            "invalid_box": p.perception.invalid_box,
            "outside_image": p.perception.outside_image,
            "duplicate": p.perception.duplicate,
        },
        "examples": p.examples,
    })
}
