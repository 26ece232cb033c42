"""PQS from Python: qualitative self-localisation on an occlusion map.

The computation is the Rust library's (``pqs._pqs``); this package re-exports it.

- :class:`Map` -- a map file and its derived regions (``pqs map``).
- :class:`Filter` -- perception, PP and one filter mode, a frame at a time.
- :func:`replay` -- a ROS 2 MCAP log through every step (``pqs replay``).
- :func:`simulate` -- record a log of the paper's robot (``pqs simulate``).
- :func:`learn_map` -- a map learned from a log's odometry and detections (``pqs map learn``).
"""

from ._pqs import (
    Filter,
    LogError,
    Map,
    MapError,
    ModelError,
    Region,
    Replay,
    __version__,
    learn_map,
    replay,
    simulate,
)

__all__ = [
    "Filter",
    "LogError",
    "Map",
    "MapError",
    "ModelError",
    "Region",
    "Replay",
    "__version__",
    "learn_map",
    "replay",
    "simulate",
]
