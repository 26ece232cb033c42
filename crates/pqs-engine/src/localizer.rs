//! The localisation engine: typed inputs in, one [`Frame`] per detection frame out, scored
//! against the ground truth when there is one.
//!
//! Front ends turn what they read into calls of [`Localizer`]: the MCAP replay decodes
//! records, the live node takes DDS messages, the simulator hands its sensors' output over
//! directly. Inputs share one timeline (ns); between frames a localiser takes odometry, camera
//! info and ground truth, each used by the next frame.

use std::collections::BTreeMap;
use std::sync::Arc;

use pqs_filter::evaluation::{Evaluation, RegionSet, Report};
use pqs_filter::perception::PerceptionWarnings;
use pqs_filter::{Detection, FitOptions, LearnedModels, Mode, ModelFitter, Observation};
use pqs_vision::{ColorImage, DepthImage, SegmentOptions, Segmenter, VisionError};
use roc_core::camera::Intrinsics;
use roc_core::{Location, Map, QualitativeMap};

use crate::{EngineError, Estimators, Odometer, Tracker};

/// A gap in the detections longer than this starts a new run: the filters restart from the
/// uniform prior (logs of several runs, or a recording paused and resumed), s.
pub const RUN_GAP_S: f64 = 5.0;

/// The report's name for PP over view rules: each region's rule restricted to the pairs its
/// camera saw in the training log ([`pqs_filter::pp::view_rules`]).
pub const PP_VIEW: &str = "pp-view";

/// Ground-truth ids of negligible regions: `N17`, or `negligible` for a sliver thinner than a
/// cell.
pub fn is_negligible_id(id: &str) -> bool {
    id == "negligible" || (id.starts_with('N') && id[1..].bytes().all(|b| b.is_ascii_digit()))
}

/// The modes to run for a chosen one: paper mode first, then `chosen`; `None` chooses every
/// mode (the learned one only when there are models).
pub fn modes_of(chosen: Option<Mode>, have_models: bool) -> Vec<Mode> {
    match chosen {
        None => Mode::ALL
            .into_iter()
            .filter(|m| have_models || *m != Mode::Learned)
            .collect(),
        Some(Mode::Paper) => vec![Mode::Paper],
        Some(mode) => vec![Mode::Paper, mode],
    }
}

/// What a localiser runs and records.
#[derive(Debug, Clone)]
pub struct LocalizerOptions {
    /// Filter modes run side by side (PP always runs); the last is the one a node publishes.
    /// Empty means paper mode alone.
    pub modes: Vec<Mode>,
    /// Models learned from a labelled log, for the modes that use them.
    pub models: Option<LearnedModels>,
    /// Count frames for fitting models ([`Localizer::fitted_models`]).
    pub fit: bool,
    /// Score against the true pose mapped into the map's frame by `map_from_truth` = (yaw rad,
    /// x m, y m), not against the true region ids, which name regions of the map the log was
    /// recorded on: for localising on another map of the same place (a learned one). Frames
    /// without a true pose are not scored.
    pub truth_frame: Option<[f64; 3]>,
}

impl Default for LocalizerOptions {
    fn default() -> Self {
        LocalizerOptions {
            modes: vec![Mode::Paper, Mode::Best],
            models: None,
            fit: false,
            truth_frame: None,
        }
    }
}

/// What one detection frame gave.
#[derive(Debug, Clone)]
pub struct Frame {
    /// 0-based frame index.
    pub index: u64,
    /// Time, ns.
    pub time_ns: u64,
    /// Run number (0-based; a new run after a gap of [`RUN_GAP_S`] or a reset).
    pub run: u32,
    /// The ground truth as published (`R3`, `N17`, …), empty when unknown.
    pub truth_id: String,
    /// The true mapped region scored against: the published one, or in a negligible region the
    /// mapped region nearest the true position (the last mapped region of the run without one).
    pub truth: Option<usize>,
    /// True when the robot is in `truth` itself, not in a negligible region beside it.
    pub truth_exact: bool,
    /// The true position `(x, y)` in the map frame, m, when the true pose is known.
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
    /// Each filter's most probable region, in [`Localizer::modes`] order.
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

/// The engine: perception, PP and the filters of several modes over one map, with runs,
/// odometry, the ground truth and the evaluation tables.
pub struct Localizer {
    modes: Vec<Mode>,
    truth_frame: Option<[f64; 3]>,
    estimators: Estimators,
    evaluation: Evaluation,
    region_ids: BTreeMap<String, usize>,
    fitter: Option<ModelFitter>,
    odometer: Odometer,
    intrinsics: Intrinsics,
    /// The segmenter of [`Localizer::on_images`], made at the first image pair.
    segmenter: Option<Segmenter>,
    /// Detections segmented from the last image pair.
    segmented: Vec<Detection>,
    frames: u64,
    run: u32,
    last_frame_ns: Option<u64>,
    truth_id: String,
    /// The mapped region `truth_id` names (looked up when another id arrives, not per frame).
    truth_id_region: Option<usize>,
    truth: Option<usize>,
    /// The true position (in the truth's frame) given since the last frame.
    truth_pose: Option<[f64; 2]>,
    /// Set by [`Localizer::reset`]: the next frame starts a new run.
    reset_pending: bool,
}

impl Localizer {
    /// A localiser on `qmap` running `options.modes` from the uniform prior, with the map's
    /// camera until [`Localizer::on_camera_info`].
    pub fn new(qmap: Arc<QualitativeMap>, options: LocalizerOptions) -> Result<Self, EngineError> {
        let LocalizerOptions {
            mut modes,
            models,
            fit,
            truth_frame,
        } = options;
        if modes.is_empty() {
            modes.push(Mode::Paper);
        }
        check_mapped(&qmap)?;
        let estimators = Estimators::for_modes(Arc::clone(&qmap), &modes, models.as_ref())?;
        let mapped = qmap.mapped_regions();
        let region_ids = mapped
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id.clone(), i))
            .collect();
        let regions = RegionSet::from_map(&qmap);
        let mut names = vec!["pp"];
        if estimators.has_view_rules() {
            names.push(PP_VIEW);
        }
        names.extend(modes.iter().map(|m| m.name()));
        let evaluation = Evaluation::new(regions, &names).with_centroids(
            mapped
                .iter()
                .map(|r| [r.centroid.x, r.centroid.y])
                .collect(),
        );
        Ok(Localizer {
            modes,
            truth_frame,
            fitter: fit.then(|| ModelFitter::new(&qmap)),
            intrinsics: Intrinsics::from_camera(&qmap.map().camera),
            estimators,
            evaluation,
            region_ids,
            odometer: Odometer::default(),
            segmenter: None,
            segmented: Vec::new(),
            frames: 0,
            run: 0,
            last_frame_ns: None,
            truth_id: String::new(),
            truth_id_region: None,
            truth: None,
            truth_pose: None,
            reset_pending: false,
        })
    }

    /// The map.
    pub fn qmap(&self) -> &Arc<QualitativeMap> {
        self.estimators.qmap()
    }

    /// The filter modes, in output order.
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }

    /// The belief of filter `k` (mode order) over the mapped regions.
    pub fn belief(&self, k: usize) -> Option<&[f64]> {
        self.estimators.trackers().get(k).map(Tracker::belief)
    }

    /// Frames made so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Detections skipped by perception so far.
    pub fn perception_warnings(&self) -> PerceptionWarnings {
        self.estimators.warnings()
    }

    /// The tables over the frames so far.
    pub fn report(&self) -> Report {
        self.evaluation.report()
    }

    /// Models fitted from the frames so far (with [`LocalizerOptions::fit`]).
    pub fn fitted_models(&self, options: FitOptions) -> Option<LearnedModels> {
        Some(self.fitter.as_ref()?.fit(options))
    }

    /// Back to the uniform belief now (a live node's reset): every filter restarts from its
    /// prior, perception and odometry forget, and the next frame starts a new run (no
    /// prediction), as the first frame of a log does.
    pub fn reset(&mut self) {
        self.estimators.reset();
        self.odometer = Odometer::default();
        self.reset_pending = true;
    }

    /// The camera's intrinsics from now on.
    pub fn on_camera_info(&mut self, k: Intrinsics) {
        if self.intrinsics != k {
            self.intrinsics = k;
            self.estimators.set_intrinsics(k);
            if let Some(s) = &mut self.segmenter {
                s.set_intrinsics(k);
            }
        }
    }

    /// An odometry pose `(x, y)` m, `yaw` rad at `time_ns`, in the odometry's own frame; false
    /// (and ignored) when the position is not finite.
    #[must_use]
    pub fn on_odometry(&mut self, time_ns: u64, x: f64, y: f64, yaw: f64) -> bool {
        self.odometer.on_pose(time_ns, x, y, yaw)
    }

    /// Scores against the true pose located on this map from now on, not the true region ids
    /// the log carries (they name the regions of the map it was simulated on, when that map or
    /// its relations differ from this one's).
    pub fn score_from_true_pose(&mut self) {
        if self.truth_frame.is_none() {
            self.truth_frame = Some([0.0; 3]);
            self.truth = None;
        }
    }

    /// Whether frames are scored against the true pose located on this map (see
    /// [`Localizer::score_from_true_pose`] and [`LocalizerOptions::truth_frame`]), not against
    /// the log's true region ids.
    pub fn scores_from_true_pose(&self) -> bool {
        self.truth_frame.is_some()
    }

    /// The true region's id as the simulator published it (`R3`, `N17`, `negligible`, or the
    /// id of a footprint). Ignored when scoring against true poses in another map's frame.
    pub fn on_ground_truth_region(&mut self, id: &str) {
        if self.truth_frame.is_some() {
            return;
        }
        // The id repeats while the robot stays in a region: no string search then.
        if id != self.truth_id {
            self.truth_id_region = self.region_ids.get(id).copied();
            id.clone_into(&mut self.truth_id);
        }
        if let Some(r) = self.truth_id_region {
            self.truth = Some(r);
        } else if !is_negligible_id(id) {
            // Inside a footprint, outside the bounds: nothing to score.
            self.truth = None;
        }
    }

    /// The true position `(x, y)`, m, for the next frame (in the frame of
    /// [`LocalizerOptions::truth_frame`] when set, else the map's).
    pub fn on_ground_truth_pose(&mut self, xy: [f64; 2]) {
        self.truth_pose = Some(xy);
    }

    /// One frame of detections at `time_ns`.
    pub fn on_detections(&mut self, time_ns: u64, detections: &[Detection]) -> Frame {
        let new_run = self.start_frame(time_ns);
        let observation = self.estimators.perceive(detections);
        self.frame(time_ns, new_run, observation)
    }

    /// One frame from a colour image and, when there is one, the depth image registered to
    /// it, segmented into detections of the map's landmarks.
    pub fn on_images(
        &mut self,
        time_ns: u64,
        color: &ColorImage<'_>,
        depth: Option<&DepthImage<'_>>,
    ) -> Result<Frame, VisionError> {
        let (qmap, k) = (self.estimators.qmap(), self.intrinsics);
        let segmenter = self
            .segmenter
            .get_or_insert_with(|| Segmenter::for_map(qmap.map(), k, SegmentOptions::default()));
        segmenter.detections(color, depth, &mut self.segmented)?;
        // The map's model and the detector see a landmark only within `camera.max_range` of
        // its centre; segmentation sees every box in view (on `warehouse_24`, 63 % of the
        // boxes it found lay beyond 8 m, and best fell from 86.5 to 51.5 %). With depth, a
        // box whose centre is beyond range, or whose depth the camera cannot measure, is left
        // out; without depth no box can be told far.
        if depth.is_some() {
            let range = qmap.map().camera.max_range;
            self.segmented.retain(|d| {
                d.center_optical
                    .is_some_and(|[x, _, z]| x.hypot(z) <= range)
            });
        }
        let detections = std::mem::take(&mut self.segmented);
        let frame = self.on_detections(time_ns, &detections);
        self.segmented = detections;
        Ok(frame)
    }

    /// Whether the frame at `time_ns` starts a new run; restarts the filters when it does.
    fn start_frame(&mut self, time_ns: u64) -> bool {
        let new_run = std::mem::take(&mut self.reset_pending)
            || self
                .last_frame_ns
                .is_some_and(|t| time_ns.saturating_sub(t) as f64 * 1e-9 > RUN_GAP_S);
        if new_run {
            self.run += 1;
            self.estimators.reset();
        }
        new_run
    }

    fn frame(&mut self, time_ns: u64, new_run: bool, observation: Observation) -> Frame {
        let motion = self
            .odometer
            .frame_motion(time_ns, self.last_frame_ns.is_some() && !new_run);
        self.last_frame_ns = Some(time_ns);
        let predict = self.frames > 0 && !new_run;
        let step = self.estimators.step(predict, motion, &observation);
        let pp = step.evidence.as_ref().and_then(|e| e.answer());
        let pp_view = step
            .view_evidence
            .as_ref()
            .and_then(|e| e.as_ref()?.answer());
        let position = self.truth_pose.take().map(|xy| self.true_position(xy));
        let objects = u8::try_from(observation.landmarks_seen).unwrap_or(u8::MAX);
        self.record(&step, pp, pp_view, position, objects, new_run);
        let truth_exact = self.truth.is_some() && self.truth_id_region.is_some();
        if let Some(fitter) = self.fitter.as_mut() {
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
            outputs: step.outputs,
            observation,
        };
        self.frames += 1;
        frame
    }

    /// The true position in the map's frame; updates the true region when it comes from the
    /// pose. In a negligible sliver the robot's body lies mostly in the mapped regions beside
    /// it: it is scored against the nearest one.
    fn true_position(&mut self, [x, y]: [f64; 2]) -> [f64; 2] {
        let qmap = self.estimators.qmap();
        let mut p = nalgebra::Point2::new(x, y);
        if let Some([yaw, x, y]) = self.truth_frame {
            p = nalgebra::Isometry2::new(nalgebra::Vector2::new(x, y), yaw) * p;
            self.truth = match qmap.locate(p) {
                Location::Mapped(r) => Some(r),
                Location::Negligible(_) => qmap.nearest_mapped(p),
                Location::Inside(_) | Location::Outside => None,
            };
        }
        if is_negligible_id(&self.truth_id)
            && let Some(r) = qmap.nearest_mapped(p)
        {
            self.truth = Some(r);
        }
        [p.x, p.y]
    }

    /// Books the frame's answers (PP, `pp-view`, the modes) in the evaluation.
    fn record(
        &mut self,
        step: &crate::Step,
        pp: Option<usize>,
        pp_view: Option<usize>,
        position: Option<[f64; 2]>,
        objects: u8,
        new_run: bool,
    ) {
        let mut answers = Vec::with_capacity(step.outputs.len() + 2);
        answers.push(pp);
        if step.view_evidence.is_some() {
            answers.push(pp_view);
        }
        answers.extend(step.outputs.iter().map(|&o| Some(o)));
        if new_run {
            self.evaluation.start_run();
        }
        self.evaluation
            .record_at(self.truth, position, &answers, objects);
        let tie_sets = std::iter::once(step.evidence.as_ref())
            .chain(step.view_evidence.iter().map(Option::as_ref));
        for (k, e) in tie_sets.enumerate() {
            self.evaluation
                .record_tie_set(k, self.truth, e.map(|e| e.regions.len()), objects);
        }
    }
}

/// A map can be localised on only if it has a mapped region: [`EngineError::NoMappedRegion`]
/// otherwise.
pub fn check_mapped(qmap: &QualitativeMap) -> Result<(), EngineError> {
    // Regression: `--relations full` on `warehouse_24` shatters it into slivers only, and a
    // replay on it evaluated no frame and said nothing.
    if qmap.mapped_regions().is_empty() {
        return Err(EngineError::NoMappedRegion {
            regions: qmap.regions().len(),
            hint: match qmap.relations() {
                roc_core::RelationModel::Full => {
                    "; full relations shatter maps of many landmarks: try --relations observable"
                }
                roc_core::RelationModel::Observable => "",
            },
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use roc_core::THREE_BOXES_TOML;

    fn localizer(modes: Vec<Mode>) -> Localizer {
        let map = Map::from_toml(THREE_BOXES_TOML).expect("map");
        let qmap = Arc::new(QualitativeMap::derive(map).expect("regions"));
        Localizer::new(
            qmap,
            LocalizerOptions {
                modes,
                ..LocalizerOptions::default()
            },
        )
        .expect("localizer")
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn a_gap_longer_than_run_gap_starts_a_new_run_without_motion() {
        let mut l = localizer(vec![Mode::Paper, Mode::Odometry]);
        assert!(l.on_odometry(0, 0.0, 0.0, 0.0));
        let first = l.on_detections(0, &[]);
        assert!(!first.new_run && first.run == 0 && first.motion.is_none());
        assert!(l.on_odometry(100 * MS, 0.1, 0.0, 0.0));
        let second = l.on_detections(100 * MS, &[]);
        assert!(!second.new_run);
        let (d, _) = second.motion.expect("odometry between frames");
        assert!((d - 0.1).abs() < 1e-12, "{d}");
        let gap = 100 * MS + ((RUN_GAP_S + 1.0) * 1e9) as u64;
        let third = l.on_detections(gap, &[]);
        assert!(third.new_run && third.run == 1 && third.motion.is_none());
        assert_eq!(l.frames(), 3);
        for k in 0..2 {
            let sum: f64 = l.belief(k).expect("belief").iter().sum();
            assert!((sum - 1.0).abs() < 1e-9, "mode {k}: {sum}");
        }
    }

    #[test]
    fn reset_makes_the_next_frame_a_new_run() {
        let mut l = localizer(vec![Mode::Paper]);
        l.on_detections(0, &[]);
        l.reset();
        let f = l.on_detections(33 * MS, &[]);
        assert!(f.new_run);
        assert_eq!(f.run, 1);
    }

    #[test]
    fn negligible_truth_is_scored_against_the_nearest_mapped_region() {
        let mut l = localizer(vec![Mode::Paper]);
        let (id, centroid) = {
            let r = &l.qmap().mapped_regions()[3];
            (r.id.clone(), [r.centroid.x, r.centroid.y])
        };
        l.on_ground_truth_region(&id);
        let exact = l.on_detections(0, &[]);
        assert_eq!(exact.truth, Some(3));
        assert!(exact.truth_exact);
        l.on_ground_truth_region("N7");
        l.on_ground_truth_pose(centroid);
        let near = l.on_detections(33 * MS, &[]);
        assert_eq!(
            near.truth,
            Some(3),
            "nearest mapped region to its own centroid"
        );
        assert!(!near.truth_exact);
        assert_eq!(near.truth_position, Some(centroid));
        // A footprint's id: nothing to score.
        l.on_ground_truth_region("inside:A");
        assert_eq!(l.on_detections(66 * MS, &[]).truth, None);
    }

    #[test]
    fn the_learned_mode_needs_models() {
        let map = Map::from_toml(THREE_BOXES_TOML).expect("map");
        let qmap = Arc::new(QualitativeMap::derive(map).expect("regions"));
        let options = LocalizerOptions {
            modes: vec![Mode::Learned],
            ..LocalizerOptions::default()
        };
        assert!(matches!(
            Localizer::new(qmap, options),
            Err(EngineError::NoModels { mode: "learned" })
        ));
    }
}
