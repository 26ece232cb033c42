//! The annotated log of `pqs replay -o`: every input record copied unchanged (but an annotated
//! input's own answers, and on another map the log's ground truth and map, which are
//! replaced), and per frame what
//! a live node publishes (`/pqs/region`, `/pqs/belief`, `/pqs/pose`), the running accuracy
//! (`/pqs/accuracy`), the map's markers once, the belief's markers when they change visibly and
//! the true path (unless the input has it).

use std::io::{Seek, Write};

use pqs_ros::markers::{BeliefMarkers, PathMarkers, map_markers};
use pqs_ros::published::{belief_label, belief_message, belief_pose, region_message};
use pqs_ros::topics::*;

use crate::background::BackgroundWriter;
use crate::error::LogError;
use crate::reader::LogRecord;
use crate::replay::{Frame, Replay};

/// The topics the annotator writes for every frame (and the map's markers): an input's
/// messages on them are dropped.
const OUTPUT_TOPICS: [&str; 6] = [REGION, BELIEF, POSE, ACCURACY, MAP_MARKERS, BELIEF_MARKERS];

/// Writes an annotated log through a [`BackgroundWriter`], remembering what it has written beyond
/// the input: the map's markers (once), the belief's markers (changes only) and the true path
/// (unless the input has it).
#[derive(Default)]
pub struct Annotator {
    map_written: bool,
    belief: Option<BeliefMarkers>,
    /// `/pqs/belief`'s label (the mapped regions' ids), composed once.
    belief_label: Option<String>,
    path: PathMarkers,
    input_has_path: bool,
    last_time_ns: u64,
    /// This run's frames with a known truth, and those answered exactly.
    scored: u64,
    correct: u64,
}

impl Annotator {
    /// Nothing written yet.
    pub fn new() -> Annotator {
        Annotator::default()
    }

    /// Copies `record` to `out` and, when it completed `frame`, writes the frame's annotations.
    pub fn record<W: Write + Seek + Send + 'static>(
        &mut self,
        out: &mut BackgroundWriter<W>,
        replay: &Replay,
        record: &LogRecord<'_>,
        frame: Option<&Frame>,
    ) -> Result<(), LogError> {
        // An annotated input's own answers are replaced, not doubled: two answers per frame
        // on one topic, of two replays, would read as one flickering localiser. On a map
        // other than the log's, its ground truth is replaced too, by the truth scored here
        // (this map's regions, and with `--truth-map` this map's frame), and so is its map.
        // With `--truth-map` the log's `/tf` places `odom` in the other map's frame, which
        // this map's `map` is not: left out with the true pose.
        let relocated = replay.relocates_truth();
        let other_frame = replay.truth_in_another_frame();
        let replaced = |topic: &str| {
            OUTPUT_TOPICS.contains(&topic)
                || (relocated && topic == GROUND_TRUTH_REGION)
                || (other_frame
                    && (topic == GROUND_TRUTH_POSE || topic == GROUND_TRUTH_PATH || topic == TF))
        };
        match record {
            LogRecord::Channel(c) if replaced(&c.topic) => {}
            LogRecord::Message { channel, .. } if replaced(&channel.topic) => {}
            LogRecord::Attachment {
                log_time,
                create_time,
                name,
                media_type,
                ..
            } if relocated && name == crate::MAP_ATTACHMENT => {
                if let Some(qmap) = replay.qmap() {
                    out.copy_record(&LogRecord::Attachment {
                        log_time: *log_time,
                        create_time: *create_time,
                        name: name.clone(),
                        media_type: media_type.clone(),
                        data: qmap.map().source().as_bytes(),
                    })?;
                }
            }
            _ => out.copy_record(record)?,
        }
        if let LogRecord::Channel(c) = record
            && !(other_frame && c.topic == GROUND_TRUTH_PATH)
        {
            self.saw_channel(&c.topic);
        }
        match frame {
            Some(frame) => self.frame(out, replay, frame),
            None => Ok(()),
        }
    }

    /// Notes what the input already carries.
    pub fn saw_channel(&mut self, topic: &str) {
        if topic == GROUND_TRUTH_PATH {
            self.input_has_path = true;
        }
    }

    /// Writes `/pqs/region`, `/pqs/belief`, `/pqs/pose` and the markers for one frame.
    pub fn frame<W: Write + Seek + Send + 'static>(
        &mut self,
        out: &mut BackgroundWriter<W>,
        replay: &Replay,
        frame: &Frame,
    ) -> Result<(), LogError> {
        let (Some(qmap), Some(belief)) = (replay.qmap(), replay.belief(replay.modes().len() - 1))
        else {
            return Ok(());
        };
        let t = frame.time_ns;
        self.last_time_ns = t;
        let best = frame.outputs.last().copied().unwrap_or(0);
        let ch_region = out.channel(REGION, STRING_TYPE);
        let ch_belief = out.channel(BELIEF, FLOAT_ARRAY_TYPE);
        let ch_pose = out.channel(POSE, POSE_COV_TYPE);
        let ch_map = out.channel(MAP_MARKERS, MARKER_ARRAY_TYPE);
        let ch_belief_markers = out.channel(BELIEF_MARKERS, MARKER_ARRAY_TYPE);
        if !self.map_written {
            self.map_written = true;
            out.write(ch_map, t, &map_markers(qmap, t).array)?;
        }
        out.write(ch_region, t, &region_message(qmap, best))?;
        if replay.relocates_truth() {
            let ch = out.channel(GROUND_TRUTH_REGION, STRING_TYPE);
            let data = frame
                .truth
                .and_then(|r| qmap.regions().get(r))
                .map_or_else(|| "none".to_owned(), |r| r.id.clone());
            out.write(ch, t, &pqs_ros::msgs::StringMsg { data })?;
        }
        let label = self.belief_label.get_or_insert_with(|| belief_label(qmap));
        out.write(ch_belief, t, &belief_message(label, belief))?;
        out.write(ch_pose, t, &belief_pose(qmap, belief, t))?;
        let markers = self.belief.get_or_insert_with(|| BeliefMarkers::new(qmap));
        if let Some(m) = markers.update(belief, best, t) {
            out.write(ch_belief_markers, t, &m)?;
        }
        if frame.new_run {
            (self.scored, self.correct) = (0, 0);
        }
        if let Some(truth) = frame.truth {
            self.scored += 1;
            self.correct += u64::from(truth == best);
            let ch = out.channel(ACCURACY, FLOAT64_TYPE);
            let data = self.correct as f64 / self.scored as f64;
            out.write(ch, t, &pqs_ros::msgs::Float64Msg { data })?;
        }
        if !self.input_has_path
            && let Some([x, y]) = frame.truth_position
            && let Some(segment) = self.path.push(t, nalgebra::Point2::new(x, y))
        {
            let ch = out.channel(GROUND_TRUTH_PATH, MARKER_ARRAY_TYPE);
            out.write(ch, t, &segment)?;
        }
        Ok(())
    }

    /// Writes the path's last segment.
    pub fn finish<W: Write + Seek + Send + 'static>(
        &mut self,
        out: &mut BackgroundWriter<W>,
    ) -> Result<(), LogError> {
        if !self.input_has_path
            && let Some(segment) = self.path.flush(self.last_time_ns)
        {
            let ch = out.channel(GROUND_TRUTH_PATH, MARKER_ARRAY_TYPE);
            out.write(ch, self.last_time_ns, &segment)?;
        }
        Ok(())
    }
}
