"""Decode a pqs-simulated log with Python's mcap-ros2-support, as Foxglove-side tools would.

Usage: decode_log.py LOG [--expect-frames N] [--annotated]
Checks that every message decodes through the ros2msg schemas the log stores, that the
detections carry landmark ids, boxes and depths, that every marker is in frame `map` with
finite coordinates (and whole triangles), that the true path is there and, with
--annotated, that `/pqs/map` comes once and the belief markers follow; prints a one-line
JSON summary.
Exits non-zero on any failure.
"""

import argparse
import collections
import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("log")
    parser.add_argument("--expect-frames", type=int)
    parser.add_argument("--annotated", action="store_true")
    parser.add_argument("--layout", help="a Foxglove layout whose topics the log must hold")
    args = parser.parse_args()
    markers: collections.Counter[str] = collections.Counter()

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
            elif schema.name == "visualization_msgs/msg/MarkerArray":
                for m in decoded.markers:
                    markers[m.ns] += 1
                    assert m.header.frame_id == "map", m.header.frame_id
                    p = m.pose.position
                    values = [p.x, p.y, p.z] + [c for q in m.points for c in (q.x, q.y, q.z)]
                    assert all(math.isfinite(v) for v in values), (channel.topic, m.ns, m.id)
                    if m.type == 11 and m.action == 0:  # TRIANGLE_LIST, ADD
                        assert m.points and len(m.points) % 3 == 0, (m.ns, m.id)
                    if m.type == 9:  # TEXT_VIEW_FACING
                        assert m.text, (m.ns, m.id)
    frames = counts["/camera/detections"]
    if args.expect_frames is not None and frames != args.expect_frames:
        print(f"expected {args.expect_frames} frames, decoded {frames}", file=sys.stderr)
        return 1
    assert counts["/pqs/ground_truth/region"] == frames
    assert counts["/pqs/ground_truth/path"] > 0, "no true path"
    if args.annotated:
        assert counts["/pqs/map"] == 1, counts["/pqs/map"]
        assert 0 < counts["/pqs/belief/markers"] <= frames, counts["/pqs/belief/markers"]
        for ns in ("landmarks", "region_outlines", "region_labels", "belief", "answer"):
            assert markers[ns] > 0, (ns, dict(markers))
        assert counts["/pqs/accuracy"] == frames, counts["/pqs/accuracy"]
    if args.layout:
        with open(args.layout) as f:
            layout = json.load(f)
        named = set()
        for config in layout["configById"].values():
            named |= set(config.get("topics", {}))
            named |= {p["value"].split(".")[0] for p in config.get("paths", [])}
            image = config.get("imageMode", {}).get("imageTopic")
            # The camera image is there only in logs simulated with --images.
            if image and any(t.endswith("image_raw") for t in counts):
                named.add(image)
        missing = sorted(named - set(counts))
        assert not missing, f"the layout names topics the log lacks: {missing}"
    assert set(landmarks) <= {"r", "g", "b"} and landmarks, landmarks
    print(
        json.dumps(
            {"topics": dict(counts), "landmarks": dict(landmarks), "markers": dict(markers)}
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
