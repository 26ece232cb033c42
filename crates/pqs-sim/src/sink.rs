//! Where the simulator's messages go: a ROS 2 log ([`LogSink`]), a localiser as they are made
//! ([`LocalizerSink`]), or both ([`Tee`]).

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use pqs_engine::Localizer;
use pqs_filter::Detection;
use roc_core::QualitativeMap;

use pqs_log::LogError;
use pqs_log::{LogWriter, MAP_ATTACHMENT, MAP_MEDIA_TYPE, SIMULATION_METADATA};
use pqs_ros::convert::to_detections_of;
use pqs_ros::msgs::{
    CameraInfo, Detection2DArray, IMAGE_TYPE, Image, MarkerArray, Odometry, PoseStamped, StringMsg,
    TfMessage,
};
use pqs_ros::topics::*;

use super::{START_NS, SimOptions, render};

/// The receiver of a simulation's messages, in log order.
pub trait SimSink {
    /// The true region's id and the true pose, once per frame before the frame's sensors.
    fn ground_truth(
        &mut self,
        time_ns: u64,
        region: &StringMsg,
        pose: &PoseStamped,
    ) -> Result<(), LogError>;
    /// A piece of the true path, for viewers.
    fn path(&mut self, time_ns: u64, segment: &MarkerArray) -> Result<(), LogError>;
    /// The camera's intrinsics.
    fn camera_info(&mut self, time_ns: u64, m: &CameraInfo) -> Result<(), LogError>;
    /// The odometry.
    fn odometry(&mut self, time_ns: u64, m: &Odometry) -> Result<(), LogError>;
    /// Transforms between the log's frames: on `/tf_static` when `fixed` (once, first), else
    /// on `/tf`.
    fn transforms(&mut self, time_ns: u64, m: &TfMessage, fixed: bool) -> Result<(), LogError>;
    /// One frame's detections.
    fn detections(&mut self, time_ns: u64, m: &Detection2DArray) -> Result<(), LogError>;
    /// A rendered RGB-D pair and the true boxes of what it shows.
    fn images(
        &mut self,
        time_ns: u64,
        color: &Image<'_>,
        depth: &Image<'_>,
        true_boxes: &Detection2DArray,
    ) -> Result<(), LogError>;
}

/// The channels of a simulated log.
#[derive(Debug, Clone, Copy)]
struct Channels {
    detections: u16,
    camera_info: u16,
    odometry: u16,
    region: u16,
    pose: u16,
    path: u16,
    tf: u16,
    tf_static: u16,
    /// Colour, depth (an RGB-D camera) and true boxes, when the log has images.
    images: Option<(u16, Option<u16>, u16)>,
}

/// Writes the simulation as a ROS 2 MCAP log: the map as an attachment, the settings as
/// metadata, a channel per topic.
pub struct LogSink<W: Write + Seek> {
    writer: LogWriter<W>,
    channels: Channels,
}

impl<W: Write + Seek> LogSink<W> {
    /// A log of the simulation on `qmap` with `options` on `writer`: its map, settings (the
    /// regions' relations and resolution among them: the ground-truth region ids name its
    /// regions) and channels are written now.
    pub fn new(
        mut writer: LogWriter<W>,
        qmap: &QualitativeMap,
        options: &SimOptions,
    ) -> Result<Self, LogError> {
        let map = qmap.map();
        let w = &mut writer;
        w.attach(
            MAP_ATTACHMENT,
            MAP_MEDIA_TYPE,
            START_NS,
            map.source().as_bytes(),
        )?;
        let mut meta = BTreeMap::new();
        meta.insert("seed".to_owned(), options.seed.to_string());
        meta.insert("runs".to_owned(), options.runs.to_string());
        meta.insert("duration_s".to_owned(), options.duration.to_string());
        meta.insert("map".to_owned(), map.name.clone());
        meta.insert("relations".to_owned(), qmap.relations().to_string());
        meta.insert(
            "resolution_m".to_owned(),
            qmap.options().resolution.to_string(),
        );
        meta.insert(
            "generator".to_owned(),
            format!("pqs {}", env!("CARGO_PKG_VERSION")),
        );
        w.metadata(SIMULATION_METADATA, meta)?;
        let mut channels = Channels {
            detections: w.channel(DETECTIONS, DETECTIONS_TYPE)?,
            camera_info: w.channel(CAMERA_INFO, CAMERA_INFO_TYPE)?,
            odometry: w.channel(ODOMETRY, ODOMETRY_TYPE)?,
            region: w.channel(GROUND_TRUTH_REGION, STRING_TYPE)?,
            pose: w.channel(GROUND_TRUTH_POSE, POSE_STAMPED_TYPE)?,
            path: w.channel(GROUND_TRUTH_PATH, MARKER_ARRAY_TYPE)?,
            tf: w.channel(TF, TF_TYPE)?,
            tf_static: w.latched_channel(TF_STATIC, TF_TYPE)?,
            images: None,
        };
        if let Some(images) = &options.images {
            let depth = if images.depth {
                Some(w.channel(render::DEPTH_TOPIC, IMAGE_TYPE)?)
            } else {
                None
            };
            channels.images = Some((
                w.channel(render::COLOR_TOPIC, IMAGE_TYPE)?,
                depth,
                w.channel(render::TRUE_BOXES_TOPIC, DETECTIONS_TYPE)?,
            ));
        }
        Ok(LogSink { writer, channels })
    }

    /// Ends the log; the output it was written to.
    pub fn finish(self) -> Result<W, LogError> {
        self.writer.finish()
    }
}

impl<W: Write + Seek> SimSink for LogSink<W> {
    fn ground_truth(
        &mut self,
        time_ns: u64,
        region: &StringMsg,
        pose: &PoseStamped,
    ) -> Result<(), LogError> {
        self.writer.write(self.channels.region, time_ns, region)?;
        self.writer.write(self.channels.pose, time_ns, pose)
    }

    fn path(&mut self, time_ns: u64, segment: &MarkerArray) -> Result<(), LogError> {
        self.writer.write(self.channels.path, time_ns, segment)
    }

    fn camera_info(&mut self, time_ns: u64, m: &CameraInfo) -> Result<(), LogError> {
        self.writer.write(self.channels.camera_info, time_ns, m)
    }

    fn odometry(&mut self, time_ns: u64, m: &Odometry) -> Result<(), LogError> {
        self.writer.write(self.channels.odometry, time_ns, m)
    }

    fn transforms(&mut self, time_ns: u64, m: &TfMessage, fixed: bool) -> Result<(), LogError> {
        let channel = if fixed {
            self.channels.tf_static
        } else {
            self.channels.tf
        };
        self.writer.write(channel, time_ns, m)
    }

    fn detections(&mut self, time_ns: u64, m: &Detection2DArray) -> Result<(), LogError> {
        self.writer.write(self.channels.detections, time_ns, m)
    }

    fn images(
        &mut self,
        time_ns: u64,
        color: &Image<'_>,
        depth: &Image<'_>,
        true_boxes: &Detection2DArray,
    ) -> Result<(), LogError> {
        let Some((color_channel, depth_channel, boxes_channel)) = self.channels.images else {
            return Err(LogError::NoImageChannels);
        };
        self.writer.write(color_channel, time_ns, color)?;
        if let Some(depth_channel) = depth_channel {
            self.writer.write(depth_channel, time_ns, depth)?;
        }
        self.writer.write(boxes_channel, time_ns, true_boxes)
    }
}

/// Hands the simulation to a localiser as it is made, message by message as a replay of its
/// log would (the same frames, without writing and reading the log); images are not used,
/// since the detections are there.
pub struct LocalizerSink {
    localizer: Localizer,
    detections: Vec<Detection>,
}

impl LocalizerSink {
    /// A sink feeding `localizer`.
    pub fn new(localizer: Localizer) -> Self {
        LocalizerSink {
            localizer,
            detections: Vec::new(),
        }
    }

    /// The localiser, with every frame of the simulation seen.
    pub fn into_localizer(self) -> Localizer {
        self.localizer
    }
}

impl SimSink for LocalizerSink {
    fn ground_truth(
        &mut self,
        _: u64,
        region: &StringMsg,
        pose: &PoseStamped,
    ) -> Result<(), LogError> {
        self.localizer.on_ground_truth_region(&region.data);
        let p = pose.pose.position;
        self.localizer.on_ground_truth_pose([p.x, p.y]);
        Ok(())
    }

    fn path(&mut self, _: u64, _: &MarkerArray) -> Result<(), LogError> {
        Ok(())
    }

    fn camera_info(&mut self, _: u64, m: &CameraInfo) -> Result<(), LogError> {
        if let Some(k) = m.intrinsics() {
            self.localizer.on_camera_info(k);
        }
        Ok(())
    }

    fn odometry(&mut self, time_ns: u64, m: &Odometry) -> Result<(), LogError> {
        let p = m.pose.pose.position;
        // The simulator's poses are finite: nothing to count when one is refused.
        let _ = self
            .localizer
            .on_odometry(time_ns, p.x, p.y, m.pose.pose.orientation.yaw());
        Ok(())
    }

    fn transforms(&mut self, _: u64, _: &TfMessage, _: bool) -> Result<(), LogError> {
        Ok(())
    }

    fn detections(&mut self, time_ns: u64, m: &Detection2DArray) -> Result<(), LogError> {
        to_detections_of(m, &mut self.detections);
        self.localizer.on_detections(time_ns, &self.detections);
        Ok(())
    }

    fn images(
        &mut self,
        _: u64,
        _: &Image<'_>,
        _: &Image<'_>,
        _: &Detection2DArray,
    ) -> Result<(), LogError> {
        Ok(())
    }
}

/// Both sinks, `0` first.
pub struct Tee<A, B>(pub A, pub B);

impl<A: SimSink, B: SimSink> SimSink for Tee<A, B> {
    fn ground_truth(
        &mut self,
        time_ns: u64,
        region: &StringMsg,
        pose: &PoseStamped,
    ) -> Result<(), LogError> {
        self.0.ground_truth(time_ns, region, pose)?;
        self.1.ground_truth(time_ns, region, pose)
    }

    fn path(&mut self, time_ns: u64, segment: &MarkerArray) -> Result<(), LogError> {
        self.0.path(time_ns, segment)?;
        self.1.path(time_ns, segment)
    }

    fn camera_info(&mut self, time_ns: u64, m: &CameraInfo) -> Result<(), LogError> {
        self.0.camera_info(time_ns, m)?;
        self.1.camera_info(time_ns, m)
    }

    fn odometry(&mut self, time_ns: u64, m: &Odometry) -> Result<(), LogError> {
        self.0.odometry(time_ns, m)?;
        self.1.odometry(time_ns, m)
    }

    fn transforms(&mut self, time_ns: u64, m: &TfMessage, fixed: bool) -> Result<(), LogError> {
        self.0.transforms(time_ns, m, fixed)?;
        self.1.transforms(time_ns, m, fixed)
    }

    fn detections(&mut self, time_ns: u64, m: &Detection2DArray) -> Result<(), LogError> {
        self.0.detections(time_ns, m)?;
        self.1.detections(time_ns, m)
    }

    fn images(
        &mut self,
        time_ns: u64,
        color: &Image<'_>,
        depth: &Image<'_>,
        true_boxes: &Detection2DArray,
    ) -> Result<(), LogError> {
        self.0.images(time_ns, color, depth, true_boxes)?;
        self.1.images(time_ns, color, depth, true_boxes)
    }
}
