//! Replay: a log's records → detections → perception → PP and the filters → per-frame results.
//!
//! [`Replay`] is fed records in file order ([`Replay::feed`]) and answers a [`Frame`] for each
//! detection message; the caller decides what to write (tables, CSV, an annotated log). It
//! never panics on bad data: messages it cannot use are counted in [`Problems`].
//!
//! Frames come from one [`Source`]: the detection topic, or (when the log has none, or when
//! asked with [`TopicChoice::from_images`]) colour and registered depth images, segmented by
//! [`pqs_vision::Segmenter`] into the same detections.

use std::collections::BTreeMap;
use std::sync::Arc;

use pqs_filter::evaluation::{Evaluation, RegionSet, Report};
use pqs_filter::models::ConfusionModel;
use pqs_filter::perception::{Perceiver, PerceptionWarnings};
use pqs_filter::pp::Evidence;
use pqs_filter::{
    Detection, Filter, FilterOptions, FitOptions, LearnedModels, Mode, ModelFitter, Observation,
    ParticleFilter, ParticleOptions, PixelBox,
};
use roc_core::camera::Intrinsics;
use roc_core::{DeriveOptions, Map, QualitativeMap};

use crate::error::LogError;
use crate::log::topics::*;
use crate::log::{ChannelInfo, LogRecord, MAP_ATTACHMENT};
use crate::ros::msgs::{
    self, CameraInfo, Detection2DArray, IMAGE_TYPE, Image, Odometry, StringMsg,
};
use crate::ros::schema::{self, DetectionLayout};
use crate::ros::{CdrError, decode, decode_borrowed};
use pqs_vision::{
    ColorEncoding, ColorImage, DepthEncoding, DepthImage, SegmentOptions, Segmenter, VisionError,
};

/// A gap in the detections longer than this starts a new run: the filters restart from the
/// uniform prior (logs of several runs, or a recording paused and resumed), s.
pub const RUN_GAP_S: f64 = 5.0;

/// The report's name for PP over view rules: each region's rule restricted to the pairs its
/// camera saw in the training log ([`pqs_filter::pp::view_rules`]).
pub const PP_VIEW: &str = "pp-view";

/// Ground-truth ids of negligible regions: `N17`, or `negligible` for a sliver thinner than a
/// cell.
fn is_negligible_id(id: &str) -> bool {
    id == "negligible" || (id.starts_with('N') && id[1..].bytes().all(|b| b.is_ascii_digit()))
}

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
    /// Detections skipped by perception (unknown id, bad box, …).
    pub perception: PerceptionWarnings,
    /// Channels of a wanted type ignored because another was chosen first.
    pub ignored_channels: Vec<String>,
    /// The first few problems in words.
    pub examples: Vec<String>,
}

impl Problems {
    /// Messages skipped for any reason (perception warnings not included).
    pub fn messages(&self) -> u64 {
        self.wrong_encoding + self.bad_schema + self.undecodable + self.bad_images
    }

    fn note(&mut self, text: String) {
        if self.examples.len() < 5 {
            self.examples.push(text);
        }
    }
}

/// What one detection frame gave.
#[derive(Debug, Clone)]
pub struct Frame {
    /// 0-based frame index.
    pub index: u64,
    /// Log time, ns.
    pub time_ns: u64,
    /// Run number (0-based; a new run after a gap of [`RUN_GAP_S`]).
    pub run: u32,
    /// The ground truth as published (`R3`, `N17`, …), empty when unknown.
    pub truth_id: String,
    /// The true mapped region scored against: the published one, or in a negligible region the
    /// last mapped region of the run.
    pub truth: Option<usize>,
    /// True when the robot is in `truth` itself, not in a negligible region beside it.
    pub truth_exact: bool,
    /// The true position `(x, y)` in the map frame, m, when the log has the true pose.
    pub truth_position: Option<[f64; 2]>,
    /// True when this frame starts a new run.
    pub new_run: bool,
    /// Odometry since the previous frame: distance (m) and heading change (rad).
    pub motion: Option<(f64, f64)>,
    /// Distinct landmarks detected.
    pub objects: u8,

    /// PP's answer.
    pub pp: Option<usize>,
    /// PP's answer over the view rules of the models (`pp-view`), when they have them.
    pub pp_view: Option<usize>,
    /// Each filter's most probable region, in [`Replay::modes`] order.
    pub outputs: Vec<usize>,
    /// The observation perception made.
    pub observation: Observation,
}

impl Frame {
    /// Ids of the landmarks detected, in map order.
    pub fn landmarks<'m>(&self, map: &'m Map) -> impl Iterator<Item = &'m str> + 'm {
        let mask = self.observation.seen_mask;
        map.landmarks()
            .iter()
            .enumerate()
            .filter(move |(i, _)| *i < 64 && mask & (1 << i) != 0)
            .map(|(_, l)| l.id.as_str())
    }
}

/// Options of a replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The map to use instead of the one stored in the log.
    pub map: Option<Map>,
    /// The map already derived (used before `map` and the log's own): saves deriving it again
    /// when the caller has it.
    pub qmap: Option<Arc<QualitativeMap>>,
    /// Topic choices.
    pub topics: TopicChoice,
    /// Filter modes run side by side (PP always runs); the last is the one published.
    pub modes: Vec<Mode>,
    /// Region derivation.
    pub derive: DeriveOptions,
    /// Models learned from a labelled log, for the modes that use them.
    pub models: Option<LearnedModels>,
    /// Count frames for fitting models ([`Replay::fitted_models`]).
    pub fit: bool,
    /// Score against the true pose (`/pqs/ground_truth/pose`) mapped into the map's frame by
    /// `map_from_truth` = (yaw rad, x m, y m), not against the logged region ids, which name
    /// regions of the map the log was recorded on: for replaying on another map of the same
    /// place (a learned one). Frames without a true pose are not scored.
    pub truth_frame: Option<[f64; 3]>,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            map: None,
            qmap: None,
            topics: TopicChoice::default(),
            modes: vec![Mode::Paper, Mode::Best],
            derive: DeriveOptions::default(),
            models: None,
            fit: false,
            truth_frame: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Detections(DetectionLayout),
    Odometry,
    CameraInfo,
    GroundTruth,
    GroundTruthPose,
    ColorImage,
    DepthImage,
    /// A wanted topic whose messages cannot be used: each is counted.
    BadSchema,
    /// A wanted topic not in CDR: each message is counted.
    WrongEncoding,
    Other,
}

/// One mode's estimator: a Bayes filter over regions, or particles on the map.
#[derive(Debug, Clone)]
pub enum Tracker {
    /// A Bayes filter over the mapped regions.
    Regions(Box<Filter>),
    /// The metric particle tracker.
    Particles(Box<ParticleFilter>),
}

impl Tracker {
    /// The estimator of mode `mode` on `qmap` with filter options `options` (the mode's own
    /// in a replay); `models` are used by the modes that use them, and the learned mode needs
    /// them.
    pub fn for_mode(
        qmap: &QualitativeMap,
        mode: Mode,
        options: FilterOptions,
        models: Option<&LearnedModels>,
    ) -> Result<Tracker, LogError> {
        if mode.is_metric() {
            let confusion =
                ConfusionModel::from_neighbourhood(options.p_correct, options.confusion_decay);
            let models = models.filter(|_| mode.uses_models());
            if let Some(models) = models {
                models.check(qmap)?;
            }
            return Ok(Tracker::Particles(Box::new(ParticleFilter::new(
                qmap,
                ParticleOptions::default(),
                confusion,
                models,
            ))));
        }
        let filter = match (models, mode.uses_models()) {
            (Some(models), true) => Filter::with_models(qmap, options, models)?,
            (None, true) if mode == Mode::Learned => {
                return Err(LogError::NoModels { mode: mode.name() });
            }
            _ => Filter::new(qmap, options),
        };
        Ok(Tracker::Regions(Box::new(filter)))
    }

    /// Back to the prior.
    pub fn reset(&mut self) {
        match self {
            Tracker::Regions(f) => f.reset(),
            Tracker::Particles(p) => p.reset(),
        }
    }

    /// The belief over the mapped regions.
    pub fn belief(&self) -> &[f64] {
        match self {
            Tracker::Regions(f) => f.belief(),
            Tracker::Particles(p) => p.belief(),
        }
    }

    /// The most probable region.
    pub fn best(&self) -> usize {
        match self {
            Tracker::Regions(f) => f.best(),
            Tracker::Particles(p) => p.best(),
        }
    }

    /// Prediction with the odometry `(distance, turn)` since the last frame.
    pub fn predict(&mut self, motion: Option<(f64, f64)>) {
        match self {
            Tracker::Regions(f) => f.predict(motion.map(|(d, _)| d)),
            Tracker::Particles(p) => p.predict(motion),
        }
    }

    /// The measurement update with a frame's observation and PP's evidence for it; the most
    /// probable region after it.
    pub fn update(&mut self, observation: &Observation, evidence: &Option<Evidence>) -> usize {
        match self {
            Tracker::Regions(f) => f.update_with_evidence(observation, evidence.as_ref()).best,
            Tracker::Particles(p) => p.update(observation),
        }
    }

    /// Prediction with the odometry `(distance, turn)` since the last frame, then the update.
    pub fn step(
        &mut self,
        predict: bool,
        motion: Option<(f64, f64)>,
        observation: &Observation,
        evidence: &Option<Evidence>,
    ) -> usize {
        match self {
            // One fused pass on small maps (the same result as the two calls, up to rounding).
            Tracker::Regions(f) if predict => {
                f.step(motion.map(|(d, _)| d), observation, evidence.as_ref())
                    .best
            }
            _ => {
                if predict {
                    self.predict(motion);
                }
                self.update(observation, evidence)
            }
        }
    }
}

/// The filters and perception, once the map is known.
struct Engine {
    qmap: Arc<QualitativeMap>,
    perceiver: Perceiver,
    /// The rules PP scores (shared by every mode), compiled.
    rules: pqs_filter::pp::RuleSet,
    /// PP over view rules (`pp-view`), when the models say which pairs each region sees.
    view_rules: Option<pqs_filter::pp::RuleSet>,
    filters: Vec<Tracker>,
    evaluation: Evaluation,
    region_ids: BTreeMap<String, usize>,
    fitter: Option<ModelFitter>,
}

/// Replays one log.
pub struct Replay {
    options: ReplayOptions,
    roles: BTreeMap<u16, Role>,
    /// Chosen channel per slot: detections, odometry, camera info, ground truth, true pose,
    /// colour image, depth image.
    chosen: [Option<u16>; 7],
    engine: Option<Engine>,
    problems: Problems,
    frames: u64,
    run: u32,
    last_frame_ns: Option<u64>,
    truth_id: String,
    truth: Option<usize>,
    /// The last ground-truth pose message, for frames whose true region is negligible.
    truth_pose_bytes: Vec<u8>,
    /// Odometry: distance travelled up to the last message, m.
    odom_total: f64,
    /// The last odometry message: time, x, y.
    odom_last_pose: Option<(u64, f64, f64)>,
    /// Speed between the last two odometry messages, m/s.
    odom_speed: f64,
    /// Heading change up to the last message, rad; the last heading; the turn rate, rad/s.
    odom_turn_total: f64,
    odom_last_yaw: Option<f64>,
    odom_turn_rate: f64,
    odom_at_last_frame: (f64, f64),
    intrinsics: Option<Intrinsics>,
    seen_topics: Vec<(String, String)>,
    detections: Vec<Detection>,
    source: Option<Source>,
    images: ImagePath,
    /// Set by [`Replay::reset`]: the next frame starts a new run.
    reset_pending: bool,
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

/// The image path's state: the segmenter (once the map is known), the image waiting for its
/// partner, the topics used.
#[derive(Default)]
struct ImagePath {
    segmenter: Option<Segmenter>,
    color: Pending<ColorEncoding>,
    depth: Pending<DepthEncoding>,
    color_topic: Option<String>,
    depth_topic: Option<String>,
}

/// Whether a channel's schema names the wanted type (`pkg/msg/T` or `pkg/T`).
pub(crate) fn same_type(schema_name: &str, wanted: &str) -> bool {
    schema::short_name(schema_name) == schema::short_name(wanted)
}

impl Replay {
    /// A replay with `options`; the map comes from the options or the log's attachment.
    pub fn new(options: ReplayOptions) -> Result<Replay, LogError> {
        let mut replay = Replay {
            options,
            roles: BTreeMap::new(),
            chosen: [None; 7],
            engine: None,
            problems: Problems::default(),
            frames: 0,
            run: 0,
            last_frame_ns: None,
            truth_id: String::new(),
            truth: None,
            truth_pose_bytes: Vec::new(),
            odom_total: 0.0,
            odom_last_pose: None,
            odom_speed: 0.0,
            odom_turn_total: 0.0,
            odom_last_yaw: None,
            odom_turn_rate: 0.0,
            odom_at_last_frame: (0.0, 0.0),
            intrinsics: None,
            seen_topics: Vec::new(),
            detections: Vec::new(),
            source: None,
            images: ImagePath::default(),
            reset_pending: false,
        };
        if replay.options.modes.is_empty() {
            replay.options.modes.push(Mode::Paper);
        }
        if let Some(qmap) = replay.options.qmap.take() {
            replay.start_derived(qmap)?;
        } else if let Some(map) = replay.options.map.take() {
            replay.start(map)?;
        }
        Ok(replay)
    }

    /// Back to the uniform belief now (a live node's reset): every filter restarts from its
    /// prior, perception and odometry forget, and the next frame starts a new run (no
    /// prediction), as the first frame of a log does.
    pub fn reset(&mut self) {
        if let Some(e) = &mut self.engine {
            for f in &mut e.filters {
                f.reset();
            }
            e.perceiver.clear_memory();
        }
        self.odom_total = 0.0;
        self.odom_last_pose = None;
        self.odom_speed = 0.0;
        self.odom_turn_total = 0.0;
        self.odom_last_yaw = None;
        self.odom_turn_rate = 0.0;
        self.odom_at_last_frame = (0.0, 0.0);
        self.reset_pending = true;
    }

    /// The filter modes, in output order.
    pub fn modes(&self) -> &[Mode] {
        &self.options.modes
    }

    /// The qualitative map, once known.
    pub fn qmap(&self) -> Option<&Arc<QualitativeMap>> {
        self.engine.as_ref().map(|e| &e.qmap)
    }

    /// The belief of filter `k` (mode order), once the map is known.
    pub fn belief(&self, k: usize) -> Option<&[f64]> {
        self.engine
            .as_ref()
            .and_then(|e| e.filters.get(k))
            .map(Tracker::belief)
    }

    /// The problems met so far.
    pub fn problems(&self) -> Problems {
        let mut p = self.problems.clone();
        if let Some(e) = &self.engine {
            p.perception = e.perceiver.warnings();
        }
        p
    }

    /// Frames replayed so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Models fitted from the frames so far (with [`ReplayOptions::fit`]).
    pub fn fitted_models(&self, options: FitOptions) -> Option<LearnedModels> {
        let fitter = self.engine.as_ref()?.fitter.as_ref()?;
        Some(fitter.fit(options))
    }

    /// The tables over the frames so far (`None` before the map is known).
    pub fn report(&self) -> Option<Report> {
        self.engine.as_ref().map(|e| e.evaluation.report())
    }

    fn start(&mut self, map: Map) -> Result<(), LogError> {
        let qmap =
            QualitativeMap::derive_with(map, self.options.derive).map_err(LogError::Derive)?;
        self.start_derived(Arc::new(qmap))
    }

    fn start_derived(&mut self, qmap: Arc<QualitativeMap>) -> Result<(), LogError> {
        let mapped = qmap.mapped_regions();
        let region_ids: BTreeMap<String, usize> = mapped
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id.clone(), i))
            .collect();
        let regions = RegionSet {
            ids: mapped.iter().map(|r| r.id.clone()).collect(),
            neighbours: mapped
                .iter()
                .map(|r| {
                    r.neighbours
                        .iter()
                        .filter(|n| n.region < mapped.len())
                        .map(|n| n.region)
                        .collect()
                })
                .collect(),
        };
        let predicates: Vec<Vec<roc_core::Predicate>> =
            mapped.iter().map(|r| r.predicates()).collect();
        // View rules from models that list what each region's camera saw (and fit the map);
        // none when they are the map's rules (observable rules often hold only what is seen).
        let view_rules = self
            .options
            .models
            .as_ref()
            .filter(|m| !m.view_pairs.is_empty() && m.check(&qmap).is_ok())
            .and_then(|m| {
                let view = pqs_filter::pp::view_rules(&predicates, &m.view_pairs);
                (view != predicates)
                    .then(|| pqs_filter::pp::RuleSet::new(view.iter().map(Vec::as_slice)))
            });
        let mut names = vec!["pp"];
        if view_rules.is_some() {
            names.push(PP_VIEW);
        }
        names.extend(self.options.modes.iter().map(|m| m.name()));
        let evaluation = Evaluation::new(regions, &names).with_centroids(
            mapped
                .iter()
                .map(|r| [r.centroid.x, r.centroid.y])
                .collect(),
        );
        let intrinsics = self
            .intrinsics
            .unwrap_or_else(|| Intrinsics::from_camera(&qmap.map().camera));
        let perceiver = Perceiver::new(qmap.map(), intrinsics);
        let mut filters = Vec::with_capacity(self.options.modes.len());
        for &m in &self.options.modes {
            filters.push(Tracker::for_mode(
                &qmap,
                m,
                m.options_for(qmap.relations()),
                self.options.models.as_ref(),
            )?);
        }
        let rules = pqs_filter::pp::RuleSet::new(predicates.iter().map(Vec::as_slice));
        let fitter = self.options.fit.then(|| ModelFitter::new(&qmap));
        self.engine = Some(Engine {
            qmap,
            perceiver,
            rules,
            view_rules,
            filters,
            evaluation,
            region_ids,
            fitter,
        });
        Ok(())
    }

    fn classify(&mut self, channel: &ChannelInfo) -> Role {
        self.seen_topics
            .push((channel.topic.clone(), channel.schema_name.clone()));
        let t = &self.options.topics;
        let want = |choice: &Option<String>, wanted_type: &str| match choice {
            Some(topic) => *topic == channel.topic,
            None => same_type(&channel.schema_name, wanted_type),
        };
        // Ground truth is never a detector's output (simulated logs carry the true boxes too).
        let truth_topic = t.detections.is_none() && channel.topic.starts_with("/pqs/ground_truth/");
        let slot_role = if want(&t.detections, DETECTIONS_TYPE) && !truth_topic {
            Some((0, Role::Detections(DetectionLayout::V4)))
        } else if want(&t.odometry, ODOMETRY_TYPE) {
            Some((1, Role::Odometry))
        } else if want(&t.camera_info, CAMERA_INFO_TYPE) {
            Some((2, Role::CameraInfo))
        } else if t.ground_truth.as_deref().unwrap_or(GROUND_TRUTH_REGION) == channel.topic {
            Some((3, Role::GroundTruth))
        } else if channel.topic == GROUND_TRUTH_POSE {
            Some((4, Role::GroundTruthPose))
        } else if t.depth_image.as_deref() == Some(channel.topic.as_str()) {
            Some((6, Role::DepthImage))
        } else if t.color_image.as_deref() == Some(channel.topic.as_str()) {
            Some((5, Role::ColorImage))
        } else if same_type(&channel.schema_name, IMAGE_TYPE) {
            // By name: depth topics say so (`/camera/depth/image_raw`, `…/aligned_depth_to_color/…`).
            let depth = channel.topic.to_ascii_lowercase().contains("depth");
            match (depth, &t.depth_image, &t.color_image) {
                (true, None, _) => Some((6, Role::DepthImage)),
                (false, _, None) => Some((5, Role::ColorImage)),
                _ => None,
            }
        } else {
            None
        };
        let Some((slot, mut role)) = slot_role else {
            return Role::Other;
        };
        if let Some(first) = self.chosen[slot]
            && first != channel.id
        {
            self.problems.ignored_channels.push(channel.topic.clone());
            return Role::Other;
        }
        self.chosen[slot] = Some(channel.id);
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
        if let Role::Detections(_) = role {
            let text = String::from_utf8_lossy(&channel.schema_data);
            match schema::detection_layout(&text) {
                Ok(Some(layout)) => role = Role::Detections(layout),
                Ok(None) => {
                    return self.bad_schema(channel, "a Detection2DArray layout PQS does not know (neither vision_msgs 4.x nor 3.x)".into());
                }
                Err(e) => return self.bad_schema(channel, e.to_string()),
            }
        } else {
            let wanted = match role {
                Role::Odometry => ODOMETRY_TYPE,
                Role::CameraInfo => CAMERA_INFO_TYPE,
                Role::GroundTruthPose => POSE_STAMPED_TYPE,
                Role::ColorImage | Role::DepthImage => IMAGE_TYPE,
                _ => STRING_TYPE,
            };
            let text = String::from_utf8_lossy(&channel.schema_data);
            match schema::matches_known(wanted, &text) {
                Ok(true) => {}
                Ok(false) => {
                    return self.bad_schema(channel, format!("its schema is not {wanted}"));
                }
                Err(e) => return self.bad_schema(channel, e.to_string()),
            }
        }
        match role {
            Role::ColorImage => self.images.color_topic = Some(channel.topic.clone()),
            Role::DepthImage => self.images.depth_topic = Some(channel.topic.clone()),
            _ => {}
        }
        if channel.message_encoding != "cdr" {
            self.problems.note(format!(
                "{}: message encoding {:?}, not cdr",
                channel.topic, channel.message_encoding
            ));
            return Role::WrongEncoding;
        }
        role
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
                if name == MAP_ATTACHMENT && self.engine.is_none() {
                    let text = String::from_utf8_lossy(data);
                    let map = Map::from_toml(&text)?;
                    self.start(map)?;
                }
                Ok(None)
            }
            LogRecord::Metadata(_) => Ok(None),
            LogRecord::Message {
                channel,
                log_time,
                data,
                ..
            } => {
                let role = self.roles.get(&channel.id).copied().unwrap_or(Role::Other);
                self.message(role, channel, *log_time, data)
            }
        }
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
            Role::GroundTruth if self.options.truth_frame.is_some() => {}
            Role::GroundTruth => match decode::<StringMsg>(data) {
                Ok(m) => {
                    if let Some(e) = &self.engine {
                        if let Some(&r) = e.region_ids.get(&m.data) {
                            self.truth = Some(r);
                        } else if !is_negligible_id(&m.data) {
                            // Inside a footprint, outside the bounds: nothing to score.
                            self.truth = None;
                        }
                    }
                    self.truth_id = m.data;
                }
                Err(e) => self.undecodable(&channel.topic, e),
            },
            Role::GroundTruthPose => {
                // Decoded once, by the next frame: its true position and, in a negligible
                // region, the mapped region it is scored against.
                self.truth_pose_bytes.clear();
                self.truth_pose_bytes.extend_from_slice(data);
            }
            Role::Odometry => match decode::<Odometry>(data) {
                Ok(m) => self.odometry(time_ns, &m),
                Err(e) => self.undecodable(&channel.topic, e),
            },
            Role::CameraInfo => match decode::<CameraInfo>(data) {
                Ok(m) => self.camera_info(&m),
                Err(e) => self.undecodable(&channel.topic, e),
            },
            Role::ColorImage | Role::DepthImage => {
                return self.image(role == Role::DepthImage, &channel.topic, data);
            }
            Role::Detections(_) if self.options.topics.from_images => {}
            Role::Detections(layout) => {
                self.source = Some(Source::Detections);
                let decoded = match layout {
                    DetectionLayout::V4 => decode::<Detection2DArray>(data).map(|m| {
                        to_detections(m, &mut self.detections);
                    }),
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
            || (!self.options.topics.from_images && self.chosen[0].is_some());
        if detections_run {
            return Ok(None);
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
            self.images.depth.store(stamp, &m, enc);
        } else {
            if let Err(e) = ColorImage::from_ros(m.data, m.width, m.height, m.step, &m.encoding) {
                self.bad_image(topic, &e);
                return Ok(None);
            }
            let Some(enc) = ColorEncoding::from_ros(&m.encoding) else {
                return Ok(None);
            };
            self.images.color.store(stamp, &m, enc);
        }
        // A pair of one stamp, or a colour image in a log without a depth topic.
        let paired = self.images.color.stamp_ns.is_some()
            && self.images.color.stamp_ns == self.images.depth.stamp_ns;
        let color_only = !is_depth && self.chosen[6].is_none();
        if !(paired || color_only) {
            return Ok(None);
        }
        self.segment_pending(topic, paired)
    }

    /// Segments the waiting colour image (with the depth image when `with_depth`) into
    /// detections and makes the frame.
    fn segment_pending(
        &mut self,
        topic: &str,
        with_depth: bool,
    ) -> Result<Option<Frame>, LogError> {
        let Some(time_ns) = self.images.color.stamp_ns.take() else {
            return Ok(None);
        };
        if with_depth {
            self.images.depth.stamp_ns = None;
        }
        let Some(engine) = self.engine.as_ref() else {
            // No map yet: `frame` says so.
            return self.frame(time_ns);
        };
        let intrinsics = self
            .intrinsics
            .unwrap_or_else(|| Intrinsics::from_camera(&engine.qmap.map().camera));
        let segmenter = self.images.segmenter.get_or_insert_with(|| {
            Segmenter::for_map(engine.qmap.map(), intrinsics, SegmentOptions::default())
        });
        let (c, d) = (&self.images.color, &self.images.depth);
        let result = c
            .encoding
            .ok_or_else(|| VisionError::UnknownEncoding(String::new()))
            .and_then(|enc| ColorImage::new(&c.data, c.width, c.height, c.step as usize, enc))
            .and_then(|color| {
                let depth = match (with_depth, d.encoding) {
                    (true, Some(enc)) => Some(DepthImage::new(
                        &d.data,
                        d.width,
                        d.height,
                        d.step as usize,
                        enc,
                        d.big_endian,
                    )?),
                    _ => None,
                };
                segmenter.detections(&color, depth.as_ref(), &mut self.detections)
            });
        match result {
            Ok(()) => self.frame(time_ns),
            Err(e) => {
                self.bad_image(topic, &e);
                Ok(None)
            }
        }
    }

    fn odometry(&mut self, time_ns: u64, m: &Odometry) {
        let p = m.pose.pose.position;
        if !(p.x.is_finite() && p.y.is_finite()) {
            self.problems.undecodable += 1;
            return;
        }
        let yaw = m.pose.pose.orientation.yaw();
        if let Some((t0, x0, y0)) = self.odom_last_pose {
            let ds = ((p.x - x0).powi(2) + (p.y - y0).powi(2)).sqrt();
            let dt = time_ns.saturating_sub(t0) as f64 * 1e-9;
            let dyaw = self
                .odom_last_yaw
                .map_or(0.0, |y0| roc_core::angle::wrap(yaw - y0));
            // A jump (odometry reset, a new run) is not motion.
            if ds < 2.0 && dyaw.is_finite() {
                self.odom_total += ds;
                self.odom_turn_total += dyaw;
                self.odom_speed = if dt > 0.0 { ds / dt } else { 0.0 };
                self.odom_turn_rate = if dt > 0.0 { dyaw / dt } else { 0.0 };
            }
        }
        self.odom_last_pose = Some((time_ns, p.x, p.y));
        self.odom_last_yaw = yaw.is_finite().then_some(yaw);
    }

    /// Odometry distance and heading change at `time_ns`, extrapolated from the last message
    /// at its speed and turn rate (for at most 0.2 s).
    fn odom_motion_at(&self, time_ns: u64) -> Option<(f64, f64)> {
        let (t0, _, _) = self.odom_last_pose?;
        let ahead = (time_ns.saturating_sub(t0) as f64 * 1e-9).min(0.2);
        Some((
            self.odom_total + self.odom_speed * ahead,
            self.odom_turn_total + self.odom_turn_rate * ahead,
        ))
    }

    fn camera_info(&mut self, m: &CameraInfo) {
        let Some(k) = m.intrinsics() else {
            self.problems.undecodable += 1;
            self.problems
                .note("camera info with unusable intrinsics".into());
            return;
        };
        if self.intrinsics != Some(k) {
            self.intrinsics = Some(k);
            if let Some(e) = &mut self.engine {
                e.perceiver.set_intrinsics(k);
            }
            if let Some(s) = &mut self.images.segmenter {
                s.set_intrinsics(k);
            }
        }
    }

    fn frame(&mut self, time_ns: u64) -> Result<Option<Frame>, LogError> {
        let odom_now = self.odom_motion_at(time_ns);
        let Some(engine) = self.engine.as_mut() else {
            return Err(LogError::NoMap(
                "the log stores no map before its first detection (no pqs_map.toml attachment): pass --map MAP".into(),
            ));
        };
        let new_run = std::mem::take(&mut self.reset_pending)
            || self
                .last_frame_ns
                .is_some_and(|t| time_ns.saturating_sub(t) as f64 * 1e-9 > RUN_GAP_S);
        if new_run {
            self.run += 1;
            for f in &mut engine.filters {
                f.reset();
            }
            engine.perceiver.clear_memory();
        }
        let motion = match (odom_now, self.last_frame_ns) {
            (Some((d, t)), Some(_)) if !new_run => Some((
                (d - self.odom_at_last_frame.0).max(0.0),
                t - self.odom_at_last_frame.1,
            )),
            _ => None,
        };
        if let Some(now) = odom_now {
            self.odom_at_last_frame = now;
        }
        self.last_frame_ns = Some(time_ns);
        let observation = engine.perceiver.perceive(&self.detections);
        // One PP run serves every filter: they share the map's rules.
        let evidence = engine.rules.evidence(&observation);
        let pp = evidence.as_ref().and_then(|e| e.answer());
        let view_evidence = engine.view_rules.as_ref().map(|r| r.evidence(&observation));
        let pp_view = view_evidence.as_ref().and_then(|e| e.as_ref()?.answer());
        let mut outputs = Vec::with_capacity(engine.filters.len());
        let predict = self.frames > 0 && !new_run;
        for f in &mut engine.filters {
            outputs.push(f.step(predict, motion, &observation, &evidence));
        }
        // In a negligible sliver the robot's body lies mostly in the mapped regions beside it:
        // score against the nearest one (the last mapped region when no true pose is logged).
        // The true position also measures how far each answer's centroid is.
        let mut position = None;
        if !self.truth_pose_bytes.is_empty() {
            match decode::<msgs::PoseStamped>(&self.truth_pose_bytes) {
                Ok(m) => {
                    let mut p = nalgebra::Point2::new(m.pose.position.x, m.pose.position.y);
                    if let Some([yaw, x, y]) = self.options.truth_frame {
                        p = nalgebra::Isometry2::new(nalgebra::Vector2::new(x, y), yaw) * p;
                        self.truth = match engine.qmap.locate(p) {
                            roc_core::Location::Mapped(r) => Some(r),
                            roc_core::Location::Negligible(_) => engine.qmap.nearest_mapped(p),
                            roc_core::Location::Inside(_) | roc_core::Location::Outside => None,
                        };
                    }
                    position = Some([p.x, p.y]);
                    if is_negligible_id(&self.truth_id)
                        && let Some(r) = engine.qmap.nearest_mapped(p)
                    {
                        self.truth = Some(r);
                    }
                }
                Err(e) => {
                    self.problems.undecodable += 1;
                    self.problems.note(format!("{GROUND_TRUTH_POSE}: {e}"));
                }
            }
            self.truth_pose_bytes.clear();
        }
        let objects = u8::try_from(observation.landmarks_seen).unwrap_or(u8::MAX);
        let mut record_outputs = Vec::with_capacity(outputs.len() + 2);
        record_outputs.push(pp);
        if view_evidence.is_some() {
            record_outputs.push(pp_view);
        }
        record_outputs.extend(outputs.iter().map(|&o| Some(o)));
        if new_run {
            engine.evaluation.start_run();
        }
        engine
            .evaluation
            .record_at(self.truth, position, &record_outputs, objects);
        let tie_sets =
            std::iter::once(evidence.as_ref()).chain(view_evidence.iter().map(Option::as_ref));
        for (k, e) in tie_sets.enumerate() {
            engine
                .evaluation
                .record_tie_set(k, self.truth, e.map(|e| e.regions.len()), objects);
        }
        let truth_exact = self.truth.is_some() && engine.region_ids.contains_key(&self.truth_id);
        if let Some(fitter) = engine.fitter.as_mut() {
            fitter.record(
                self.truth,
                truth_exact,
                &observation,
                new_run || self.frames == 0,
            );
        }
        let frame = Frame {
            index: self.frames,
            time_ns,
            run: self.run,
            truth_id: self.truth_id.clone(),
            truth: self.truth,
            truth_exact,
            truth_position: position,
            new_run,
            motion,
            objects,
            pp,
            pp_view,
            outputs,
            observation,
        };
        self.frames += 1;
        Ok(Some(frame))
    }

    /// Ends the replay: an error when the log had neither detections nor images (or no images
    /// with [`TopicChoice::from_images`]), listing what it has.
    pub fn finish(&self) -> Result<(), LogError> {
        let images = self.chosen[5].is_some();
        if self.frames > 0
            || (self.chosen[0].is_some() && !self.options.topics.from_images)
            || images
        {
            return Ok(());
        }
        let mut list: Vec<String> = self
            .seen_topics
            .iter()
            .map(|(t, ty)| format!("{t} ({})", if ty.is_empty() { "no schema" } else { ty }))
            .collect();
        list.sort();
        list.dedup();
        let what = match (
            &self.options.topics.detections,
            self.options.topics.from_images,
        ) {
            (_, true) => format!("the log has no colour {IMAGE_TYPE} topic to segment"),
            (Some(topic), false) => format!("the log has no topic {topic}"),
            (None, false) => {
                format!("the log has no {DETECTIONS_TYPE} topic (nor colour {IMAGE_TYPE} topic)")
            }
        };
        Err(LogError::MissingTopic {
            what: format!(
                "{what}; it contains {}",
                if list.is_empty() {
                    "no topics".to_owned()
                } else {
                    list.join(", ")
                }
            ),
        })
    }
}

/// A detection's pose, when usable: zero or non-finite means "no depth".
fn center_of(p: &msgs::Point) -> Option<[f64; 3]> {
    let finite = p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
    (finite && p.z > 0.0).then_some([p.x, p.y, p.z])
}

/// The detections of a vision_msgs 4.x message (its best hypothesis each), into `out`.
pub(crate) fn to_detections(m: Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in m.detections {
        let Some(best) = d.results.into_iter().next() else {
            continue;
        };
        out.push(Detection {
            landmark: best.hypothesis.class_id,
            bbox: PixelBox::from_center_size(
                d.bbox.center.position.x,
                d.bbox.center.position.y,
                d.bbox.size_x,
                d.bbox.size_y,
            ),
            center_optical: center_of(&best.pose.pose.position),
            score: best.hypothesis.score,
        });
    }
}

/// The detections of a vision_msgs 3.x message (its best hypothesis each), into `out`.
pub(crate) fn to_detections_v3(m: msgs::v3::Detection2DArray, out: &mut Vec<Detection>) {
    out.clear();
    for d in m.detections {
        let Some(best) = d.results.into_iter().next() else {
            continue;
        };
        out.push(Detection {
            landmark: best.id,
            bbox: PixelBox::from_center_size(
                d.bbox.center.x,
                d.bbox.center.y,
                d.bbox.size_x,
                d.bbox.size_y,
            ),
            center_optical: center_of(&best.pose.pose.position),
            score: best.score,
        });
    }
}
