//! CDR decoding of every message type pqs reads or writes: the first byte picks the type, the
//! rest is the message. A message that decodes must re-encode to bytes that decode to the same
//! bytes again (compared as bytes, so NaN payloads count as equal).
#![cfg_attr(not(test), no_main)]

use libfuzzer_sys::fuzz_target;
use pqs_ros::msgs::{self, v3};
use pqs_ros::{decode, encode};
use serde::Serialize;
use serde::de::DeserializeOwned;

fn round_trip<T: Serialize + DeserializeOwned>(data: &[u8]) {
    if let Ok(value) = decode::<T>(data) {
        let once = encode(&value);
        let again: T = match decode(&once) {
            Ok(v) => v,
            Err(e) => panic!("re-encoded message does not decode: {e}"),
        };
        assert_eq!(once, encode(&again), "encoding is not stable");
    }
}

fuzz_target!(|input: &[u8]| check(input));

fn check(input: &[u8]) {
    let Some((&which, data)) = input.split_first() else {
        return;
    };
    match which % 10 {
        0 => round_trip::<msgs::Detection2DArray>(data),
        1 => round_trip::<v3::Detection2DArray>(data),
        2 => round_trip::<msgs::Odometry>(data),
        3 => round_trip::<msgs::CameraInfo>(data),
        4 => round_trip::<msgs::StringMsg>(data),
        5 => round_trip::<msgs::PoseWithCovarianceStamped>(data),
        6 => round_trip::<msgs::PoseStamped>(data),
        7 => round_trip::<msgs::Float64MultiArray>(data),
        8 => round_trip::<msgs::Header>(data),
        _ => round_trip::<msgs::Pose>(data),
    }
}

#[cfg(test)]
mod tests {
    /// Every message type on short inputs of zeros and of ones (most fail to decode; those
    /// that decode must round-trip).
    #[test]
    fn every_type_on_zeros_and_ones() {
        super::check(&[]);
        for which in 0..10u8 {
            for fill in [0x00, 0xff, 0x01] {
                for len in [0, 3, 4, 8, 16, 64, 256] {
                    let mut input = vec![fill; len + 1];
                    input[0] = which;
                    super::check(&input);
                }
            }
        }
    }
}
