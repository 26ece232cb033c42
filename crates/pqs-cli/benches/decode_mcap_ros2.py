"""Time Python's mcap-ros2-support decoding every message of a log (no localisation at all).

Usage: decode_mcap_ros2.py LOG [REPEATS]. Prints the median seconds and the frame count as JSON.
"""

import json
import statistics
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def decode_all(path: str) -> int:
    frames = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, _ in reader.iter_decoded_messages():
            if channel.topic == "/camera/detections":
                frames += 1
    return frames


def main() -> None:
    path = sys.argv[1]
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    times = []
    frames = 0
    for _ in range(repeats):
        start = time.perf_counter()
        frames = decode_all(path)
        times.append(time.perf_counter() - start)
    print(json.dumps({"median_s": statistics.median(times), "frames": frames, "runs": times}))


if __name__ == "__main__":
    main()
