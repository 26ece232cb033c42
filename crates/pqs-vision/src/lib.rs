//! # pqs-vision: RGB-D frames → landmark detections
//!
//! The paper's robot found its coloured boxes in raw Kinect frames (Santos et al. 2016, §6.1,
//! Figure 6): pixels of each landmark's colour by hue and saturation, a morphological operator
//! to clean the mask, and the depth of the box from the registered depth image. This crate does
//! that and answers the same [`pqs_filter::Detection`]s a detector would, so the rest of the
//! pipeline does not know which path ran. No I/O: it borrows pixel slices.
//!
//! - [`ColorImage`] / [`DepthImage`]: checked views of borrowed pixels (ROS `sensor_msgs/Image`
//!   fields: width, height, step, encoding, byte order).
//! - [`Segmenter`]: per landmark colour a hue/saturation mask, opening and closing
//!   ([`morphology`]), connected components ([`components`]), the bounding box of the visible
//!   part and a robust depth (median over the mask).
//! - [`synthetic`]: a painted frame of flat-shaded boxes for tests and benchmarks.

pub mod components;
mod error;
mod frame;
pub mod morphology;
mod segment;
pub mod synthetic;

pub use error::VisionError;
pub use frame::{ColorEncoding, ColorImage, DepthEncoding, DepthImage};
pub use segment::{CONFUSABLE_HUE_DEG, Segment, SegmentOptions, Segmenter, Target};
