"""Decode every message of a log with `rosbags` (a second, independent ROS 2 decoder), from the
schema texts the log stores alone: each `ros2msg` schema is split at rosbag2's separators and
registered, then every message is deserialised from CDR.

Usage: decode_rosbags.py LOG
Checks that each message decodes, that markers are in frame `map` with finite points, and
prints a one-line JSON summary. Exits non-zero on any failure.
"""

import collections
import json
import math
import re
import sys

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SEPARATOR = re.compile(r"^={80}\n", re.M)


def register(store, name: str, text: str) -> None:
    """Registers a type and every dependency its rosbag2 schema text carries."""
    types = {}
    head = name.replace("/msg/", "/")
    for k, part in enumerate(SEPARATOR.split(text)):
        if k > 0:
            first, _, part = part.partition("\n")
            head = first.removeprefix("MSG: ").strip()
        package, type_name = head.split("/")
        types.update(get_types_from_msg(part, f"{package}/msg/{type_name}"))
    store.register(types)


def main() -> int:
    store = get_typestore(Stores.EMPTY)
    registered = set()
    counts: collections.Counter[str] = collections.Counter()
    with open(sys.argv[1], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema.name not in registered:
                register(store, schema.name, schema.data.decode())
                registered.add(schema.name)
            decoded = store.deserialize_cdr(message.data, schema.name)
            counts[schema.name] += 1
            if schema.name == "visualization_msgs/msg/MarkerArray":
                for m in decoded.markers:
                    assert m.header.frame_id == "map", m.header.frame_id
                    assert all(
                        math.isfinite(v) for p in m.points for v in (p.x, p.y, p.z)
                    ), (channel.topic, m.ns, m.id)
    assert counts["visualization_msgs/msg/MarkerArray"] > 0, "no markers"
    print(json.dumps({"types": dict(counts)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
