"""Type stubs of the extension module ``pqs._pqs``."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "__version__",
    "Map",
    "Region",
    "Filter",
    "Replay",
    "replay",
    "simulate",
    "learn_map",
    "MapError",
    "LogError",
    "ModelError",
]

_Path = Union[str, "os.PathLike[str]"]
_Detections = Union[Sequence[Dict[str, Any]], npt.NDArray[np.float64]]

class MapError(ValueError):
    """A map that does not parse, breaks a rule of maps, or whose regions cannot be derived."""

class LogError(OSError):
    """A log that cannot be read or replayed; a damaged one (truncated, corrupt) from
    `replay` carries the results of the frames before the fault as `.replay`."""

    replay: "Replay"

class ModelError(ValueError):
    """Learned models that are missing, malformed or fitted on another map."""

@final
class Region:
    """One region of a map."""

    @property
    def id(self) -> str: ...
    @property
    def mapped(self) -> bool: ...
    @property
    def area(self) -> float: ...
    @property
    def centroid(self) -> Tuple[float, float]: ...
    @property
    def outline(self) -> npt.NDArray[np.float64]: ...
    @property
    def holes(self) -> List[npt.NDArray[np.float64]]: ...
    @property
    def rule(self) -> List[str]: ...
    @property
    def neighbours(self) -> List[str]: ...

@final
class Map:
    """A map of landmarks with its derived regions."""

    @staticmethod
    def load(
        path: _Path, resolution: float = 0.05, relations: Optional[str] = None
    ) -> "Map": ...
    @staticmethod
    def from_toml(
        text: str, resolution: float = 0.05, relations: Optional[str] = None
    ) -> "Map": ...
    def __reduce__(self) -> Tuple[Any, Tuple[str, float, str]]: ...
    @property
    def relations(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def resolution(self) -> float: ...
    @property
    def landmarks(self) -> List[Dict[str, Any]]: ...
    @property
    def footprints(self) -> List[npt.NDArray[np.float64]]: ...
    @property
    def tolerances(self) -> Tuple[float, float]: ...
    @property
    def pairs(self) -> List[Tuple[int, int]]: ...
    @property
    def intrinsics(self) -> Dict[str, Any]: ...
    @property
    def regions(self) -> List[Region]: ...
    @property
    def region_ids(self) -> List[str]: ...
    def info(self) -> Dict[str, Any]: ...
    def observe(self, x: float, y: float) -> Dict[str, Any]: ...
    def locate(self, x: float, y: float) -> Dict[str, Any]: ...
    def locate_many(self, points: npt.NDArray[np.float64]) -> List[Optional[str]]: ...
    def render_svg(self, scale: float = 60.0) -> str: ...
    def view(self, x: float, y: float, yaw: float) -> List[Dict[str, Any]]: ...

@final
class Filter:
    """A localiser over a map's regions."""

    def __new__(
        cls,
        map: Map,
        mode: str = "paper",
        models: Optional[_Path] = None,
        **params: Union[float, str],
    ) -> "Filter": ...
    @property
    def mode(self) -> str: ...
    @property
    def region_ids(self) -> List[str]: ...
    def update(
        self, detections: _Detections, camera: Optional[Dict[str, float]] = None
    ) -> str: ...
    def predict(
        self, odometry: Union[None, float, Tuple[float, float]] = None
    ) -> None: ...
    @property
    def belief(self) -> npt.NDArray[np.float64]: ...
    def best(self) -> str: ...
    @property
    def pp(self) -> Optional[str]: ...
    @property
    def evidence(self) -> List[str]: ...
    def reset(self) -> None: ...
    def transition_matrix(self) -> npt.NDArray[np.float64]: ...
    def image_model(self) -> npt.NDArray[np.float64]: ...
    def rule_codes(self) -> npt.NDArray[np.int16]: ...
    def perceive(
        self, detections: _Detections, camera: Optional[Dict[str, float]] = None
    ) -> npt.NDArray[np.int16]: ...

@final
class Replay:
    """The per-frame results of a replay, and its report."""

    @property
    def time(self) -> npt.NDArray[np.float64]: ...
    @property
    def run(self) -> npt.NDArray[np.int64]: ...
    @property
    def truth(self) -> npt.NDArray[np.int64]: ...
    @property
    def truth_id(self) -> List[str]: ...
    @property
    def pp(self) -> npt.NDArray[np.int64]: ...
    @property
    def outputs(self) -> Dict[str, npt.NDArray[np.int64]]: ...
    @property
    def objects(self) -> npt.NDArray[np.uint8]: ...
    @property
    def modes(self) -> List[str]: ...
    @property
    def regions(self) -> List[str]: ...
    @property
    def report(self) -> Optional[Dict[str, Any]]: ...
    def __len__(self) -> int: ...

def replay(
    path: _Path,
    map: Union[None, Map, _Path] = None,
    mode: str = "best",
    models: Optional[_Path] = None,
    resolution: float = 0.05,
    progress: bool = False,
    relations: Optional[str] = None,
) -> Replay: ...
def learn_map(
    log: _Path,
    camera_yaw_deg: Optional[float] = None,
    mount_height: Optional[float] = None,
    robot_radius: float = 0.25,
    max_range: float = 8.0,
    min_keyframes: int = 5,
    relations: str = "observable",
    resolution: float = 0.05,
    name: str = "learned",
    polygons: bool = True,
) -> Map: ...
def simulate(
    map: Union[Map, _Path],
    path: _Path,
    seed: int = 1,
    runs: Optional[int] = None,
    duration: Optional[float] = None,
    people_per_minute: float = 2.0,
    loop_radius: Optional[Tuple[float, float]] = None,
    veer_deg: Optional[float] = None,
    miss_rate: Optional[float] = None,
    min_visible: Optional[float] = None,
    trajectory: Optional[_Path] = None,
    progress: bool = False,
    route: str = "tour",
) -> Dict[str, Any]: ...
