//! # pqs-ros: ROS 2 messages and conventions
//!
//! The messages PQS reads and writes as serde mirrors ([`msgs`]), CDR with the encapsulation
//! header ([`encode`], [`decode`]), their `ros2msg` schema texts ([`schema`]), the topic and
//! frame names PQS uses ([`topics`]), what a localiser publishes ([`published`]) and its
//! Foxglove/RViz markers ([`markers`]), messages to PQS's own types ([`convert`]), and lean
//! decoders of the busiest inputs ([`lean`]).

pub mod convert;
pub mod lean;
pub mod markers;
pub mod msgs;
pub mod published;
pub mod schema;
pub mod topics;

use byteorder::{BigEndian, LittleEndian};
use cdr_encoding::CdrDeserializer;
use serde::Deserialize;
use serde::Serialize;
use serde::de::{DeserializeOwned, DeserializeSeed};
use thiserror::Error;

/// The 4-byte encapsulation header of little-endian plain CDR (`CDR_LE`).
const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A message that does not decode.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    /// Fewer than 4 bytes: no encapsulation header.
    #[error("message of {0} bytes has no CDR header")]
    Short(usize),
    /// An encapsulation other than plain CDR (e.g. XCDR2).
    #[error("unsupported CDR encapsulation {0:#06x}")]
    Encapsulation(u16),
    /// The body does not match the type.
    #[error("CDR body does not decode: {0}")]
    Body(String),
}

/// Encodes `value` as little-endian CDR with its encapsulation header.
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(256);
    encode_into(&mut out, value);
    out
}

/// Appends `value` to `out` as [`encode`] writes it (alignment counts from the message's own
/// header, not from the start of `out`); returns the message's length in bytes.
pub fn encode_into<T: Serialize>(out: &mut Vec<u8>, value: &T) -> usize {
    let start = out.len();
    out.extend_from_slice(&CDR_LE);
    // Writing to a Vec cannot fail, and every mirror type is serialisable.
    if cdr_encoding::to_writer::<T, LittleEndian, _>(&mut *out, value).is_err() {
        out.truncate(start + CDR_LE.len());
    }
    out.len() - start
}

/// Decodes a CDR message (either byte order); alignment counts from after the header.
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, CdrError> {
    decode_borrowed(data)
}

/// Decodes a CDR message that may borrow from `data` (an [`msgs::Image`]'s pixels).
pub fn decode_borrowed<'de, T: Deserialize<'de>>(data: &'de [u8]) -> Result<T, CdrError> {
    decode_seed(data, std::marker::PhantomData::<T>)
}

/// Decodes a CDR message through `seed` (a decoder that writes into buffers it holds).
pub fn decode_seed<'de, S: DeserializeSeed<'de>>(
    data: &'de [u8],
    seed: S,
) -> Result<S::Value, CdrError> {
    if data.len() < 4 {
        return Err(CdrError::Short(data.len()));
    }
    let kind = u16::from_be_bytes([data[0], data[1]]);
    let body = &data[4..];
    let result = match kind {
        0x0001 => seed.deserialize(&mut CdrDeserializer::<LittleEndian>::new(body)),
        0x0000 => seed.deserialize(&mut CdrDeserializer::<BigEndian>::new(body)),
        other => return Err(CdrError::Encapsulation(other)),
    };
    result.map_err(|e| CdrError::Body(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::msgs::*;
    use super::*;

    #[test]
    fn string_matches_rosbag2_bytes() {
        // A std_msgs/String "Hello World: 1" as the talker fixture stores it.
        let bytes = encode(&StringMsg {
            data: "Hello World: 1".into(),
        });
        let mut expected = vec![0, 1, 0, 0, 15, 0, 0, 0];
        expected.extend_from_slice(b"Hello World: 1\0");
        assert_eq!(bytes, expected);
        assert_eq!(
            decode::<StringMsg>(&bytes).map(|s| s.data).as_deref(),
            Ok("Hello World: 1")
        );
    }

    #[test]
    fn odometry_round_trips_with_alignment() {
        let mut odom = Odometry {
            header: Header {
                stamp: Time::from_nanos(1_500_000_001),
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            ..Odometry::default()
        };
        odom.pose.pose.position.x = 1.5;
        odom.pose.covariance.0[35] = 0.25;
        let bytes = encode(&odom);
        // Header: sec, nanosec, "odom\0" (4 + 5) → 17 bytes, then child frame length aligned to 4.
        assert_eq!(&bytes[4..8], &1i32.to_le_bytes());
        assert_eq!(decode::<Odometry>(&bytes), Ok(odom));
    }

    #[test]
    fn image_round_trips_in_place() {
        let pixels: Vec<u8> = (0..24).collect();
        let img = Image {
            header: Header {
                stamp: Time::from_nanos(7),
                frame_id: "camera_optical_frame".into(),
            },
            height: 2,
            width: 4,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 12,
            data: &pixels,
        };
        let bytes = encode(&img);
        // ... encoding "rgb8" (length 5), is_bigendian, step aligned to 4, data length, data.
        assert_eq!(
            &bytes[bytes.len() - 28..bytes.len() - 24],
            &24u32.to_le_bytes()
        );
        assert_eq!(&bytes[bytes.len() - 24..], &pixels[..]);
        let back: Image<'_> = decode_borrowed(&bytes).expect("decodes");
        assert_eq!(back, img);
        for cut in [0, 10, bytes.len() - 1] {
            assert!(decode_borrowed::<Image<'_>>(&bytes[..cut]).is_err());
        }
    }

    #[test]
    fn truncated_message_is_an_error_not_a_panic() {
        let det = Detection2DArray {
            detections: vec![Detection2D::default(); 2],
            ..Detection2DArray::default()
        };
        let bytes = encode(&det);
        for cut in 0..bytes.len() {
            assert!(
                decode::<Detection2DArray>(&bytes[..cut]).is_err(),
                "cut {cut}"
            );
        }
        assert!(decode::<Detection2DArray>(&[0, 7, 0, 0, 1]).is_err());
    }
}
