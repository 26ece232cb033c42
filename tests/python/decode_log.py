"""Decode a pqs-simulated log with Python's mcap-ros2-support, as Foxglove-side tools would.

Usage: decode_log.py LOG [--expect-frames N]
Checks that every message decodes through the ros2msg schemas the log stores, that the
detections carry landmark ids, boxes and depths, and prints a one-line JSON summary.
Exits non-zero on any failure.
"""

import argparse
import collections
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("log")
    parser.add_argument("--expect-frames", type=int)
    args = parser.parse_args()

    counts: collections.Counter[str] = collections.Counter()
    landmarks: collections.Counter[str] = collections.Counter()
    with open(args.log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2", header.profile
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "no index"
        compressions = {c.compression for c in summary.chunk_indexes}
        assert compressions == {"zstd"}, compressions
        attachments = [a.name for a in reader.iter_attachments()]
        assert "pqs_map.toml" in attachments, attachments
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if schema.name == "vision_msgs/msg/Detection2DArray":
                for d in decoded.detections:
                    hyp = d.results[0].hypothesis
                    landmarks[hyp.class_id] += 1
                    assert 0.0 <= hyp.score <= 1.0
                    assert d.bbox.size_x > 0 and d.bbox.size_y > 0
                    z = d.results[0].pose.pose.position.z
                    assert z >= 0.0
            elif schema.name == "nav_msgs/msg/Odometry":
                assert decoded.child_frame_id == "base_link"
            elif schema.name == "sensor_msgs/msg/CameraInfo":
                assert decoded.width == 640 and len(decoded.k) == 9
    frames = counts["/camera/detections"]
    if args.expect_frames is not None and frames != args.expect_frames:
        print(f"expected {args.expect_frames} frames, decoded {frames}", file=sys.stderr)
        return 1
    assert counts["/pqs/ground_truth/region"] == frames
    assert set(landmarks) <= {"r", "g", "b"} and landmarks, landmarks
    print(json.dumps({"topics": dict(counts), "landmarks": dict(landmarks)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
