//! A log read for `pqs map learn`: detections with their depth, the odometry pose at each,
//! and the camera's intrinsics. A map attached to the log is never read.

use std::io::Read;

use pqs_learn::{Frame, Pose2, Recording, Sensor, Sighting};
use roc_core::camera::Intrinsics;

use crate::LogError;
use crate::error::MissingLearnInput;
use crate::{LogReader, LogRecord};
use pqs_ros::convert::{same_type, to_detections, to_detections_v3};
use pqs_ros::msgs::IMAGE_TYPE;
use pqs_ros::msgs::{self, CameraInfo, Detection2DArray, Odometry, TfMessage};
use pqs_ros::schema::{self, DetectionLayout};
use pqs_ros::topics::{CAMERA_INFO_TYPE, DETECTIONS_TYPE, ODOMETRY_TYPE, TF_STATIC, TF_TYPE};
use pqs_ros::{decode, decode_borrowed};

use crate::mounting::{Mounting, StaticFrames, mounting};

/// The camera's yaw on the robot when neither the caller nor the log says it, rad (the
/// paper's Kinect faces left).
pub const DEFAULT_CAMERA_YAW: f64 = std::f64::consts::FRAC_PI_2;
/// The optical centre's height when neither the caller nor the log says it, m.
pub const DEFAULT_MOUNT_HEIGHT: f64 = 0.45;

/// Topic choices and the camera's mounting.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnLogOptions {
    /// Detection topic; default the first `vision_msgs/msg/Detection2DArray` one.
    pub detections_topic: Option<String>,
    /// Odometry topic; default the first `nav_msgs/msg/Odometry` one.
    pub odometry_topic: Option<String>,
    /// Camera info topic; default the first `sensor_msgs/msg/CameraInfo` one.
    pub camera_info_topic: Option<String>,
    /// The camera's yaw on the robot, rad; `None`: the log's `/tf_static` where it ties the
    /// detections' frame to the odometry's child frame, else [`DEFAULT_CAMERA_YAW`].
    pub camera_yaw: Option<f64>,
    /// The optical centre's height above the floor, m; `None`: as `camera_yaw`, else
    /// [`DEFAULT_MOUNT_HEIGHT`].
    pub mount_height: Option<f64>,
    /// Intrinsics when the log has no camera info.
    pub fallback_intrinsics: Intrinsics,
}

/// What a log gave the learner, besides its frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearnLogSummary {
    /// Detection messages read.
    pub detection_messages: u64,
    /// Odometry messages read.
    pub odometry_messages: u64,
    /// Whether the log had camera info (else the fallback intrinsics were used).
    pub camera_info: bool,
    /// Messages that did not decode.
    pub undecodable: u64,
    /// The camera's mounting as the log's `/tf_static` gives it, when it does.
    pub tf_mounting: Option<Mounting>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Detections(DetectionLayout),
    Odometry,
    CameraInfo,
    ColorImage,
    StaticFrames,
}

/// The learner's settings checked as `pqs map learn` and `pqs.learn_map` take them: mount
/// height, robot radius and max range (m) positive, camera yaw (degrees) finite. The first
/// that is not, in words naming it as the caller spells it (`names`, in the same order).
pub fn check_learn_settings(
    [mount_height, robot_radius, max_range, camera_yaw_deg]: [f64; 4],
    names: [&str; 4],
) -> Result<(), String> {
    for (name, v) in names.iter().zip([mount_height, robot_radius, max_range]) {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!(
                "{name} must be a positive number of metres, got {v}"
            ));
        }
    }
    if !camera_yaw_deg.is_finite() {
        return Err(format!("{} must be finite", names[3]));
    }
    Ok(())
}

/// Colour samples kept per landmark: its colour is their median.
const COLOR_SAMPLES: usize = 30;
/// An image pairs with the detection frame at most this far from it, ns (one frame at 30 Hz).
const IMAGE_PAIRING_NS: u64 = 40_000_000;

/// The mean colour of the central half of `bbox` in an `rgb8` or `bgr8` image, sampled every
/// other pixel; `None` for other encodings or a box outside the image.
fn box_color(image: &msgs::Image<'_>, bbox: [f64; 4]) -> Option<[u8; 3]> {
    let bgr = match image.encoding.as_str() {
        "rgb8" => false,
        "bgr8" => true,
        _ => return None,
    };
    let (w, h) = (f64::from(image.width), f64::from(image.height));
    let [u0, v0, u1, v1] = bbox;
    let (cu, cv, hu, hv) = (
        0.5 * (u0 + u1),
        0.5 * (v0 + v1),
        0.25 * (u1 - u0),
        0.25 * (v1 - v0),
    );
    let clamp = |x: f64, hi: f64| x.clamp(0.0, hi - 1.0) as usize;
    let (a0, a1) = (clamp(cu - hu, w), clamp(cu + hu, w));
    let (b0, b1) = (clamp(cv - hv, h), clamp(cv + hv, h));
    let (mut sum, mut n) = ([0u64; 3], 0u64);
    for v in (b0..=b1).step_by(2) {
        for u in (a0..=a1).step_by(2) {
            let at = v * image.step as usize + 3 * u;
            let Some(px) = image.data.get(at..at + 3) else {
                continue;
            };
            for (s, &c) in sum.iter_mut().zip(px) {
                *s += u64::from(c);
            }
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    let mut rgb = sum.map(|s| (s / n) as u8);
    if bgr {
        rgb.swap(0, 2);
    }
    Some(rgb)
}

/// Reads `source` into a [`Recording`]; `progress` gets the bytes read now and then.
/// Errors: the log's own faults, or what it lacks (no detections, no odometry).
pub fn read_recording<R: Read>(
    source: R,
    options: &LearnLogOptions,
    mut progress: impl FnMut(u64),
) -> Result<(Recording, LearnLogSummary), LogError> {
    let mut reader = LogReader::new(source);
    let mut roles: std::collections::BTreeMap<u16, Role> = Default::default();
    let mut chosen: [Option<u16>; 5] = [None; 5];
    let mut color_samples: std::collections::BTreeMap<String, usize> = Default::default();
    let mut summary = LearnLogSummary::default();
    let mut intrinsics: Option<Intrinsics> = None;
    let mut odom: Option<Pose2> = None;
    let mut odom_frame = String::new();
    let mut base_frame = String::new();
    let mut detection_frame = String::new();
    let mut static_frames = StaticFrames::default();
    let mut frames: Vec<Frame> = Vec::new();
    let mut count = 0u64;
    let mut odometry_undecodable = 0u64;
    let mut detections = Vec::new();
    let mut odometry_topic = String::new();
    reader.visit(|record, bytes| {
        count += 1;
        if count.is_multiple_of(4096) {
            progress(bytes);
        }
        match record {
            LogRecord::Channel(c) => {
                let want = |choice: &Option<String>, t: &str| match choice {
                    Some(topic) => *topic == c.topic,
                    None => same_type(&c.schema_name, t),
                };
                let truth =
                    options.detections_topic.is_none() && c.topic.starts_with("/pqs/ground_truth/");
                let role = if want(&options.detections_topic, DETECTIONS_TYPE) && !truth {
                    let text = String::from_utf8_lossy(&c.schema_data);
                    match schema::detection_layout(&text) {
                        Ok(Some(layout)) => Some((0, Role::Detections(layout))),
                        _ => None,
                    }
                } else if want(&options.odometry_topic, ODOMETRY_TYPE) {
                    Some((1, Role::Odometry))
                } else if want(&options.camera_info_topic, CAMERA_INFO_TYPE) {
                    Some((2, Role::CameraInfo))
                } else if same_type(&c.schema_name, IMAGE_TYPE)
                    && !c.topic.to_ascii_lowercase().contains("depth")
                {
                    Some((3, Role::ColorImage))
                } else if c.topic == TF_STATIC && same_type(&c.schema_name, TF_TYPE) {
                    Some((4, Role::StaticFrames))
                } else {
                    None
                };
                if let Some((slot, role)) = role
                    && chosen[slot].is_none_or(|id| id == c.id)
                    && c.message_encoding == "cdr"
                {
                    chosen[slot] = Some(c.id);
                    if role == Role::Odometry {
                        odometry_topic.clone_from(&c.topic);
                    }
                    roles.insert(c.id, role);
                }
            }
            LogRecord::Message {
                channel,
                log_time,
                data,
                ..
            } => match roles.get(&channel.id) {
                Some(Role::Odometry) => match decode::<Odometry>(data) {
                    Ok(m) => {
                        summary.odometry_messages += 1;
                        let p = m.pose.pose.position;
                        let yaw = m.pose.pose.orientation.yaw();
                        if p.x.is_finite() && p.y.is_finite() && yaw.is_finite() {
                            odom = Some(Pose2 {
                                x: p.x,
                                y: p.y,
                                yaw,
                            });
                            if odom_frame.is_empty() {
                                odom_frame = m.header.frame_id;
                                base_frame = m.child_frame_id;
                            }
                        }
                    }
                    Err(_) => {
                        summary.undecodable += 1;
                        odometry_undecodable += 1;
                    }
                },
                Some(Role::CameraInfo) => match decode::<CameraInfo>(data) {
                    Ok(m) => {
                        if let Some(k) = m.intrinsics() {
                            intrinsics.get_or_insert(k);
                        }
                    }
                    Err(_) => summary.undecodable += 1,
                },
                Some(Role::StaticFrames) => match decode::<TfMessage>(data) {
                    Ok(m) => static_frames.add(m),
                    Err(_) => summary.undecodable += 1,
                },
                Some(Role::Detections(layout)) => {
                    let mut frame_of = |frame: &str| {
                        if detection_frame.is_empty() {
                            detection_frame = frame.to_owned();
                        }
                    };
                    let decoded = match layout {
                        DetectionLayout::V4 => decode::<Detection2DArray>(data).map(|m| {
                            frame_of(&m.header.frame_id);
                            to_detections(m, &mut detections)
                        }),
                        DetectionLayout::V3 => {
                            decode::<msgs::v3::Detection2DArray>(data).map(|m| {
                                frame_of(&m.header.frame_id);
                                to_detections_v3(m, &mut detections)
                            })
                        }
                    };
                    let sightings = decoded.map(|()| {
                        detections
                            .drain(..)
                            .map(|d| Sighting {
                                landmark: d.landmark,
                                bbox: [d.bbox.u_min, d.bbox.v_min, d.bbox.u_max, d.bbox.v_max],
                                center_optical: d.center_optical,
                                color: None,
                            })
                            .collect::<Vec<_>>()
                    });
                    match sightings {
                        Ok(s) => {
                            summary.detection_messages += 1;
                            if let Some(o) = odom
                                && !s.is_empty()
                            {
                                frames.push(Frame {
                                    stamp_ns: log_time,
                                    odom: o,
                                    sightings: s,
                                });
                            }
                        }
                        Err(_) => summary.undecodable += 1,
                    }
                }
                Some(Role::ColorImage) => {
                    // Colours for the detections of the frame this image was taken with.
                    let Some(frame) = frames.last_mut() else {
                        return true;
                    };
                    if log_time.abs_diff(frame.stamp_ns) > IMAGE_PAIRING_NS
                        || frame.sightings.iter().all(|s| {
                            s.color.is_some()
                                || color_samples.get(&s.landmark).copied().unwrap_or(0)
                                    >= COLOR_SAMPLES
                        })
                    {
                        return true;
                    }
                    let Ok(image) = decode_borrowed::<msgs::Image<'_>>(data) else {
                        summary.undecodable += 1;
                        return true;
                    };
                    for s in &mut frame.sightings {
                        let n = color_samples.entry(s.landmark.clone()).or_default();
                        if s.color.is_none() && *n < COLOR_SAMPLES {
                            s.color = box_color(&image, s.bbox);
                            *n += usize::from(s.color.is_some());
                        }
                    }
                }
                None => {}
            },
            // A map attached to the log is the answer, not evidence: never read.
            LogRecord::Attachment { .. } | LogRecord::Metadata(_) => {}
        }
        true
    })?;
    progress(reader.bytes_read());
    if chosen[0].is_none() {
        return Err(LogError::LearnInput(MissingLearnInput::DetectionsTopic));
    }
    if chosen[1].is_none() {
        return Err(LogError::LearnInput(MissingLearnInput::OdometryTopic));
    }
    if summary.odometry_messages == 0 {
        return Err(LogError::LearnInput(MissingLearnInput::UsableOdometry {
            topic: odometry_topic,
            messages: odometry_undecodable,
        }));
    }
    summary.camera_info = intrinsics.is_some();
    summary.tf_mounting = static_frames
        .base_from(&base_frame, &detection_frame)
        .filter(|_| !base_frame.is_empty() && !detection_frame.is_empty())
        .map(|t| mounting(&t));
    let recording = Recording {
        frames,
        sensor: Sensor {
            intrinsics: intrinsics.unwrap_or(options.fallback_intrinsics),
            yaw: options
                .camera_yaw
                .or(summary.tf_mounting.map(|m| m.yaw))
                .unwrap_or(DEFAULT_CAMERA_YAW),
            mount_height: options
                .mount_height
                .or(summary.tf_mounting.map(|m| m.height))
                .unwrap_or(DEFAULT_MOUNT_HEIGHT),
        },
        odom_frame: if odom_frame.is_empty() {
            "odom".into()
        } else {
            odom_frame
        },
    };
    Ok((recording, summary))
}

/// Everything `pqs map learn` makes of a log.
#[derive(Debug, Clone)]
pub struct LearnOutcome {
    /// What the log held.
    pub recording: Recording,
    /// What was read.
    pub summary: LearnLogSummary,
    /// The learned landmarks and trajectory.
    pub learned: pqs_learn::LearnedMap,
    /// The map file's text.
    pub toml: String,
}

impl LearnOutcome {
    /// What a user of the learned map should be told, one sentence each: landmarks left out
    /// and why, landmarks whose footprint the views leave open
    /// ([`pqs_learn::LearnedLandmark::extent_uncertain`]) or fit two ways
    /// ([`pqs_learn::LearnedLandmark::fits_two_ways`]), intrinsics assumed. `min_keyframes`
    /// is the learner's threshold, named in the message.
    pub fn warnings(&self, min_keyframes: usize) -> Vec<String> {
        use pqs_learn::LeftOut;
        let mut out: Vec<String> = self
            .learned
            .left_out
            .iter()
            .map(|l| match l {
                LeftOut::TooFewViews { id, keyframes } => format!(
                    "landmark {id:?} left out: seen from {keyframes} keyframe(s), fewer than the {min_keyframes} needed to place it"
                ),
                LeftOut::Moving { id, spread } => format!(
                    "landmark {id:?} left out: its views disagree by {spread:.2} m at the median (it moves, or the detector confuses it)"
                ),
            })
            .collect();
        out.extend(self.learned.landmarks.iter().filter(|l| l.extent_uncertain()).map(|l| {
            // Regression: "seen whole in 0 detection(s), from an arc of -0 deg".
            let seen = if l.whole_views == 0 {
                "was never seen whole".to_owned()
            } else {
                format!(
                    "was seen whole in {} detection(s), from an arc of {:.0} deg",
                    l.whole_views,
                    l.whole_arc.to_degrees().abs()
                )
            };
            format!(
                "landmark {:?} {seen} (whole: both sides of its box clear of the image border and of nearer landmarks): its footprint's extent is little more than a guess (drive past it longer, or from other sides)",
                l.id,
            )
        }));
        out.extend(
            self.learned
                .landmarks
                .iter()
                .filter(|l| l.fits_two_ways && !l.extent_uncertain())
                .map(|l| {
                    format!(
                        "landmark {:?}: its views fit two footprints, and the one written may be turned or sized wrong (drive past it from other sides)",
                        l.id
                    )
                }),
        );
        if !self.summary.camera_info {
            out.push(
                "the log has no camera info: the default Kinect intrinsics were assumed".into(),
            );
        }
        out
    }
}

/// Reads the log at `path` and learns its map: [`read_recording`], [`pqs_learn::learn`],
/// [`pqs_learn::to_toml`] (the file names `source` as its origin).
pub fn learn_from_log<R: Read>(
    source: R,
    source_name: &str,
    log_options: &LearnLogOptions,
    learn_options: &pqs_learn::LearnOptions,
    file_options: &pqs_learn::MapFileOptions,
    progress: impl FnMut(u64),
) -> Result<LearnOutcome, LogError> {
    let (recording, summary) = read_recording(source, log_options, progress)?;
    if summary.detection_messages == 0 {
        return Err(LogError::LearnInput(MissingLearnInput::DetectionMessages));
    }
    if recording.frames.is_empty() {
        return Err(pqs_learn::LearnError::NoOdometry.into());
    }
    let learned = pqs_learn::learn(&recording, learn_options)?;
    let toml = pqs_learn::to_toml(&learned, &recording, source_name, file_options)?;
    Ok(LearnOutcome {
        recording,
        summary,
        learned,
        toml,
    })
}
