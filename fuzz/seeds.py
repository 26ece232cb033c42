"""Writes the seed corpora of the fuzz targets from a simulated log (run by scripts/fuzz.sh).

cdr_messages: one file per message of the first few of each channel, prefixed with the byte
that picks its type in fuzz_targets/cdr_messages.rs.
"""
import pathlib
import sys

from mcap.reader import make_reader

TYPE_BYTE = {
    "vision_msgs/msg/Detection2DArray": 0,
    "nav_msgs/msg/Odometry": 2,
    "sensor_msgs/msg/CameraInfo": 3,
    "std_msgs/msg/String": 4,
    "geometry_msgs/msg/PoseWithCovarianceStamped": 5,
    "geometry_msgs/msg/PoseStamped": 6,
    "std_msgs/msg/Float64MultiArray": 7,
}

log, out = sys.argv[1], pathlib.Path(sys.argv[2])
out.mkdir(parents=True, exist_ok=True)
taken: dict[str, int] = {}
with open(log, "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        kind = TYPE_BYTE.get(schema.name)
        if kind is None or taken.get(channel.topic, 0) >= 4:
            continue
        n = taken[channel.topic] = taken.get(channel.topic, 0) + 1
        name = f"{channel.topic.strip('/').replace('/', '_')}-{n}"
        (out / name).write_bytes(bytes([kind]) + message.data)
print(f"{sum(taken.values())} CDR seeds in {out}")
