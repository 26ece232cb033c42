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

# replay_log: the same log rewritten with uncompressed chunks (a fuzzer mutating zstd bytes
# only ever reaches the decompressor), short (0.5 s), map attached first as pqs writes it.
if len(sys.argv) > 3:
    from mcap.writer import CompressionType, Writer

    plain = pathlib.Path(sys.argv[3])
    with open(log, "rb") as f, open(plain, "wb") as out:
        reader = make_reader(f)
        writer = Writer(out, compression=CompressionType.NONE, chunk_size=4096)
        writer.start(profile="ros2", library="pqs-fuzz-seeds")
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        start = None
        for schema, channel, message in reader.iter_messages():
            start = message.log_time if start is None else start
            if message.log_time - start > 500_000_000:
                break
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time, message.sequence
            )
        writer.finish()
    print(f"uncompressed seed log {plain}: {plain.stat().st_size} bytes")
