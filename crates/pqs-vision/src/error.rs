//! Why a frame cannot be segmented.

use thiserror::Error;

/// A frame that cannot be segmented (the caller counts and skips it).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum VisionError {
    /// Width or height is zero, or there are no bytes.
    #[error("empty image ({width}×{height}, {bytes} bytes)")]
    Empty {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Bytes of data.
        bytes: usize,
    },
    /// An encoding this crate does not read.
    #[error("unknown image encoding {0:?}")]
    UnknownEncoding(String),
    /// `step` is shorter than a row, or the data is not `step × height` bytes.
    #[error(
        "image size does not match: {width}×{height} at {bytes_per_pixel} B/px, step {step}, {bytes} bytes (want step ≥ {row} and step × height = {want})"
    )]
    SizeMismatch {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Bytes per pixel of the encoding.
        bytes_per_pixel: usize,
        /// Row length given, bytes.
        step: usize,
        /// Bytes of data given.
        bytes: usize,
        /// Smallest valid step, bytes.
        row: usize,
        /// Data length wanted, bytes.
        want: u64,
    },
    /// The depth image is not registered to the colour image: another size.
    #[error("depth image {depth_width}×{depth_height} is not the colour image's {width}×{height}")]
    NotRegistered {
        /// Colour width, pixels.
        width: u32,
        /// Colour height, pixels.
        height: u32,
        /// Depth width, pixels.
        depth_width: u32,
        /// Depth height, pixels.
        depth_height: u32,
    },
}
