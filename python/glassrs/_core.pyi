# Type stubs of the compiled core, checked against the built module by mypy stubtest.
import os
from collections.abc import Iterable, Iterator
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "IntensityStructure",
    "intensity_structure_calibrate",
    "intensity_structure_defaults",
    "Detector",
    "ConfidenceMap",
    "ConfmapModel",
    "Frame",
    "OccupancyGrid",
    "PacketDecoder",
    "PcapFrames",
    "Pipeline",
    "RayCaster",
    "SimScene",
    "UdpReceiver",
    "__version__",
    "cell_normals",
    "costmap_values",
    "coverage_evaluate",
    "coverage_reachable",
    "coverage_plan",
    "decode_scan",
    "default_calibration",
    "depth_repair",
    "depth_to_scan",
    "detect_methods",
    "elevation_table",
    "encode_packets",
    "frame_incidence",
    "label_names",
    "map_supplement",
    "occupancy_to_pgm",
    "organize_cloud",
    "pgm_to_occupancy",
    "read_pgm",
    "ring_variance_calibrate",
    "ring_variance_defaults",
    "ring_variance_detect",
    "ring_variance_detect_many",
    "rolling_stats",
    "sim_builtin_scenes",
    "sim_default_depth_camera",
    "sim_default_physics",
    "sim_default_sensor",
    "sim_family",
    "sim_family_names",
    "sim_family_trajectory",
    "sim_read_tum",
    "scene_true_map",
    "sim_write_tum",
    "stream_defaults",
    "write_pcap",
    "write_pgm",
]

__version__: str

_Bytes = bytes | bytearray | memoryview | npt.NDArray[np.uint8]

@final
class Frame:
    """One organised LiDAR frame (rings × columns, ring 0 lowest)."""

    def __new__(
        cls,
        range: npt.ArrayLike,
        azimuth_deg: npt.ArrayLike,
        elevation_deg: npt.ArrayLike,
        *,
        intensity: npt.ArrayLike | None = None,
        x: npt.ArrayLike | None = None,
        y: npt.ArrayLike | None = None,
        z: npt.ArrayLike | None = None,
        time_offset: npt.ArrayLike | None = None,
        return_type: npt.ArrayLike | None = None,
        timestamp: float = 0.0,
        pose: npt.ArrayLike | None = None,
        partial: bool = False,
    ) -> Frame: ...
    @property
    def rings(self) -> int: ...
    @property
    def columns(self) -> int: ...
    @property
    def returns(self) -> int: ...
    @property
    def shape(self) -> tuple[int, int]: ...
    @property
    def timestamp(self) -> float: ...
    @property
    def partial(self) -> bool: ...
    @property
    def valid_points(self) -> int: ...
    @property
    def range(self) -> npt.NDArray[np.float32]: ...
    @property
    def intensity(self) -> npt.NDArray[np.float32]: ...
    @property
    def x(self) -> npt.NDArray[np.float32]: ...
    @property
    def y(self) -> npt.NDArray[np.float32]: ...
    @property
    def z(self) -> npt.NDArray[np.float32]: ...
    @property
    def time_offset(self) -> npt.NDArray[np.float32]: ...
    @property
    def return_type(self) -> npt.NDArray[np.uint8]: ...
    @property
    def azimuth_deg(self) -> npt.NDArray[np.float32]: ...
    @property
    def elevation_deg(self) -> npt.NDArray[np.float32]: ...
    @property
    def pose(self) -> npt.NDArray[np.float64] | None: ...
    def layer(self, index: int) -> dict[str, npt.NDArray[Any]]: ...

# stats
def rolling_stats(
    a: npt.ArrayLike,
    before: int = 5,
    after: int = 5,
    *,
    min_count: int = 1,
    ddof: int = 0,
    edge: str = "truncate",
    mean: bool = True,
    std: bool = True,
    float32: bool = False,
) -> tuple[npt.NDArray[np.floating[Any]] | None, npt.NDArray[np.floating[Any]] | None]: ...

# detect
def detect_methods() -> list[dict[str, Any]]: ...
def label_names() -> list[tuple[int, str]]: ...

@final
class Detector:
    """Any detector of the registry, by name."""

    def __new__(cls, method: str, params: dict[str, Any] | None = None) -> Detector: ...
    @property
    def name(self) -> str: ...
    def detect(self, frame: Frame, pose: npt.ArrayLike | None = None) -> dict[str, Any]: ...
    def reset(self) -> None: ...

# ring variance
def ring_variance_defaults() -> dict[str, Any]: ...
def ring_variance_detect(frame: Frame, config: dict[str, Any] | None = None) -> dict[str, Any]: ...
def ring_variance_detect_many(
    frames: Iterable[Frame], config: dict[str, Any] | None = None
) -> list[dict[str, Any]]: ...
def ring_variance_calibrate(
    frames: Iterable[Frame], labels: Iterable[npt.ArrayLike], config: dict[str, Any] | None = None
) -> dict[str, Any]: ...

# grid
@final
class OccupancyGrid:
    """A 2-D log-odds occupancy grid (row 0 = lowest y)."""

    def __new__(
        cls,
        resolution: float,
        origin: tuple[float, float],
        width: int,
        height: int,
        *,
        l_occ: float = 0.85,
        l_free: float = ...,
        l_min: float = ...,
        l_max: float = 5.0,
    ) -> OccupancyGrid: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def shape(self) -> tuple[int, int]: ...
    @property
    def log_odds(self) -> npt.NDArray[np.float32]: ...
    def probability(self) -> npt.NDArray[np.float32]: ...
    def cell(self, x: float, y: float) -> tuple[int, int] | None: ...
    def integrate_scan(
        self,
        ranges: npt.ArrayLike,
        angle_min: float,
        angle_increment: float,
        pose: tuple[float, float, float],
        *,
        range_min: float = 0.0,
        max_range: float = ...,
    ) -> int: ...
    def integrate_planar(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        z: npt.ArrayLike,
        pose: npt.ArrayLike,
        *,
        z_min: float = ...,
        z_max: float = 1e9,
        max_range: float = ...,
    ) -> int: ...
    def occupancy(self) -> npt.NDArray[np.int8]: ...
    def traverse(self, x0: float, y0: float, x1: float, y1: float) -> npt.NDArray[np.int64]: ...
    def integrate(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        z: npt.ArrayLike,
        pose: npt.ArrayLike,
        *,
        z_min: float = ...,
        z_max: float = 1e9,
        max_range: float = ...,
    ) -> int: ...
    def trinary_image(
        self, occupied_thresh: float = 0.65, free_thresh: float = 0.25
    ) -> npt.NDArray[np.uint8]: ...
    def save(
        self, stem: str | PathLike[str], occupied_thresh: float = 0.65, free_thresh: float = 0.25
    ) -> None: ...

# --- io: organising clouds, elevation tables, live UDP ---
def organize_cloud(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    z: npt.ArrayLike,
    *,
    rings: int,
    intensity: npt.ArrayLike | None = None,
    ring: npt.ArrayLike | None = None,
    time: npt.ArrayLike | None = None,
    column: npt.ArrayLike | None = None,
    columns: int | None = None,
    resolution_deg: float = 0.2,
    elevation_table_deg: npt.ArrayLike | None = None,
    returns: int = 1,
    timestamp: float = 0.0,
) -> tuple[Frame, dict[str, Any]]: ...
def elevation_table(sensor: str) -> npt.NDArray[np.float32]: ...

@final
class UdpReceiver:
    """Live UDP receiver: a Rust thread fills a bounded queue (oldest dropped and counted)."""

    def __new__(
        cls, address: str, *, capacity: int = 1024, max_datagram: int = 2048, poll: float = 0.05
    ) -> UdpReceiver: ...
    def recv(self, timeout: float | None = None) -> tuple[bytes, float] | None: ...
    @property
    def stats(self) -> dict[str, int]: ...
    @property
    def local_addr(self) -> tuple[str, int]: ...
    @property
    def capacity(self) -> int: ...
    @property
    def running(self) -> bool: ...
    def close(self) -> None: ...
    def __enter__(self) -> UdpReceiver: ...
    def __exit__(self, *_args: object) -> bool: ...

@final
class SimScene:
    """A simulator scene (compiled objects)."""

    @staticmethod
    def builtin(name: str) -> SimScene: ...
    @staticmethod
    def from_toml(text: str) -> SimScene: ...
    @staticmethod
    def from_json(text: str) -> SimScene: ...
    @staticmethod
    def load(path: os.PathLike[str] | str) -> SimScene: ...
    @staticmethod
    def random(
        seed: int,
        objects: int = 20,
        glass_fraction: float = 0.3,
        room_min_m: float = 8.0,
        room_max_m: float = 25.0,
    ) -> SimScene: ...
    @property
    def name(self) -> str: ...
    @property
    def pane_count(self) -> int: ...
    @property
    def object_count(self) -> int: ...
    def to_toml(self) -> str: ...
    def to_json(self) -> str: ...
    def default_trajectory(
        self, frames: int, rate_hz: float = 10.0, t0: float = 0.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def simulate_lidar(
        self,
        poses: npt.ArrayLike,
        *,
        sensor: str = "VLP-16",
        timestamps: npt.ArrayLike | None = None,
        seed: int = 0,
        return_mode: str = "strongest",
        physics: dict[str, Any] | None = None,
        sensor_params: dict[str, Any] | None = None,
    ) -> tuple[list[Frame], dict[str, Any]]: ...
    def simulate_depth(
        self,
        pose: npt.ArrayLike,
        *,
        camera: str = "640x480",
        camera_params: dict[str, Any] | None = None,
        seed: int = 0,
        frame: int = 0,
    ) -> dict[str, npt.NDArray[Any]]: ...

def sim_builtin_scenes() -> list[str]: ...
def sim_default_depth_camera(camera: str = "640x480") -> dict[str, Any]: ...
def sim_default_physics() -> dict[str, Any]: ...
def sim_default_sensor(sensor: str = "VLP-16") -> dict[str, Any]: ...
def sim_read_tum(
    path: os.PathLike[str] | str,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def sim_write_tum(path: os.PathLike[str] | str, timestamps: npt.ArrayLike, poses: npt.ArrayLike) -> None: ...

@final
class PacketDecoder:
    """Streaming decoder: UDP payloads in, frames out."""

    def __new__(cls, sensor: str = "VLP-16", calibration: Any = None) -> PacketDecoder: ...
    def push(
        self, payload: bytes | bytearray | memoryview | npt.NDArray[np.uint8], timestamp: float = ...
    ) -> list[Frame]: ...
    def finish(self) -> list[Frame]: ...
    @property
    def sensor(self) -> str: ...
    @property
    def stats(self) -> dict[str, int]: ...

@final
class PcapFrames:
    """Frames of a pcap / pcapng capture, decoded lazily."""

    def __new__(
        cls,
        path: str | PathLike[str],
        sensor: str = "auto",
        port: int | None = None,
        calibration: Any = None,
    ) -> PcapFrames: ...
    def __iter__(self) -> Iterator[Frame]: ...
    def __next__(self) -> Frame: ...
    @property
    def sensor(self) -> str | None: ...
    @property
    def stats(self) -> dict[str, int]: ...

def decode_scan(
    packets: Iterable[_Bytes],
    stamps: npt.ArrayLike | None = None,
    sensor: str = "VLP-16",
    calibration: Any = None,
) -> Frame: ...
def encode_packets(frame: Frame, sensor: str = "VLP-16", calibration: Any = None) -> list[bytes]: ...
def write_pcap(
    path: str | PathLike[str], frames: Iterable[Frame], sensor: str = "VLP-16", calibration: Any = None
) -> int: ...
def default_calibration(sensor: str = "VLP-16") -> dict[str, list[float]]: ...

# ---- scene families (sim.rs) ----
def sim_family_names() -> tuple[list[str], list[str]]: ...
def sim_family(name: str, seed: int) -> dict[str, Any]: ...
def sim_family_trajectory(
    name: str, seed: int, frames: int, rate_hz: float = 10.0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

# ---- intensity + local-structure detector (intensity_structure.rs) ----
@final
class IntensityStructure:
    def __new__(cls, config: dict[str, Any] | None = None) -> IntensityStructure: ...
    def config(self) -> dict[str, Any]: ...
    def detect(self, frame: Frame, pose: npt.ArrayLike | None = None) -> dict[str, Any]: ...
    def reset(self) -> None: ...
    def store(self) -> dict[str, npt.NDArray[Any]]: ...

def intensity_structure_defaults() -> dict[str, Any]: ...
def intensity_structure_calibrate(
    frames: Iterable[Frame], labels: Iterable[npt.ArrayLike], config: dict[str, Any] | None = None
) -> dict[str, Any]: ...

# stream
def stream_defaults() -> dict[str, Any]: ...

@final
class Pipeline:
    """The per-frame pipeline: every cue, their fusion, the glass map and the occupancy grid."""

    def __new__(cls, config: dict[str, Any] | None = None) -> Pipeline: ...
    def config(self) -> dict[str, Any]: ...
    @property
    def cue_names(self) -> list[str]: ...
    @property
    def frames(self) -> int: ...
    def process(self, frame: Frame, pose: npt.ArrayLike | None = None) -> dict[str, Any]: ...
    def glass_map(self) -> dict[str, Any] | None: ...
    def grid(self) -> dict[str, Any] | None: ...
    def reset(self) -> None: ...

# ---- depth repair, planar scan, map supplementation (depth.rs) ----
def depth_repair(
    depth: npt.NDArray[Any],
    mask: npt.NDArray[np.uint8] | None = None,
    *,
    median_max_hole_px: int = 64,
    replace_glass_depth: bool = True,
    mask_margin_px: int = 0,
    max_search_px: int = 0,
    idw_power: float = 0.0,
) -> tuple[npt.NDArray[Any], dict[str, int]]: ...
def depth_to_scan(
    depth: npt.NDArray[Any],
    intrinsics: tuple[float, float, float, float],
    pose: npt.ArrayLike,
    *,
    z_min: float,
    z_max: float,
    range_max: float,
    depth_scale: float,
    range_min: float = 0.0,
    angle_min: float | None = None,
    angle_max: float | None = None,
    angle_increment: float | None = None,
) -> dict[str, Any]: ...
def map_supplement(
    cells: npt.NDArray[np.int8],
    resolution: float,
    origin: tuple[float, float],
    scan_origin: tuple[float, float],
    angle_min: float,
    angle_increment: float,
    ranges: npt.ArrayLike,
    *,
    epsilon_m: float = 0.1,
    rho: float = 0.5,
    max_range_m: float = 4.0,
    occupied_value: int = 100,
) -> dict[str, int]: ...

# ---- coverage paths and map metrics (coverage.rs) ----
def coverage_plan(
    cells: npt.NDArray[np.int8],
    resolution: float,
    origin: tuple[float, float],
    *,
    robot_radius: float = 0.2,
    lane_spacing: float = 0.0,
    start: tuple[float, float] | None = None,
    unknown_is_obstacle: bool = True,
) -> dict[str, Any]: ...
def coverage_evaluate(
    path: npt.ArrayLike,
    cells: npt.NDArray[np.int8],
    truth: npt.NDArray[np.int8],
    resolution: float,
    origin: tuple[float, float],
    *,
    robot_radius: float = 0.2,
    unknown_is_obstacle: bool = True,
) -> dict[str, Any]: ...
def coverage_reachable(
    cells: npt.NDArray[np.int8],
    resolution: float,
    origin: tuple[float, float],
    start: tuple[float, float],
    *,
    robot_radius: float = 0.2,
    unknown_is_obstacle: bool = True,
) -> npt.NDArray[np.bool_]: ...

# --- maps: ray casting, map_server pixels, normals ---

@final
class RayCaster:
    """Exact expected-range ray casting on an occupancy grid."""

    def __new__(
        cls, occupied: npt.ArrayLike, resolution: float, origin: tuple[float, float, float]
    ) -> RayCaster: ...
    def cast(
        self, poses: npt.ArrayLike, angles: npt.ArrayLike, max_range: float
    ) -> npt.NDArray[np.float32]: ...
    def clearance(self) -> npt.NDArray[np.uint16]: ...

def read_pgm(path: str | PathLike[str]) -> tuple[npt.NDArray[np.uint16], int]: ...
def write_pgm(path: str | PathLike[str], pixels: npt.ArrayLike) -> None: ...
def pgm_to_occupancy(
    pixels: npt.ArrayLike,
    maxval: int = 255,
    *,
    mode: str = "trinary",
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> npt.NDArray[np.int8]: ...
def occupancy_to_pgm(
    data: npt.ArrayLike,
    *,
    mode: str = "trinary",
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> npt.NDArray[np.uint8]: ...
def costmap_values(
    data: npt.ArrayLike, *, lethal_threshold: int = 100, trinary: bool = False
) -> npt.NDArray[np.uint8]: ...
def cell_normals(
    occupied: npt.ArrayLike, free: npt.ArrayLike, radius: int = 3
) -> npt.NDArray[np.float32]: ...

# --- confmap: the glass confidence map ---

@final
class ConfmapModel:
    """The (intensity, incidence, range) → glass probability classifier."""

    @staticmethod
    def from_bytes(data: bytes) -> ConfmapModel: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> ConfmapModel: ...
    def probs(
        self, intensity: npt.ArrayLike, incidence_deg: npt.ArrayLike, range_m: npt.ArrayLike
    ) -> npt.NDArray[np.float32]: ...
    @property
    def hidden(self) -> tuple[int, int]: ...

@final
class ConfidenceMap:
    """The glass confidence map over an occupancy grid."""

    def __new__(
        cls,
        occupied: npt.ArrayLike,
        free: npt.ArrayLike,
        resolution: float,
        origin: tuple[float, float, float],
        *,
        tolerance_m: float = 0.05,
        max_range_m: float = 30.0,
        normal_radius: int = 3,
        fusion: str = "mean",
        bayes_clamp: float = 10.0,
    ) -> ConfidenceMap: ...
    def integrate(
        self,
        model: ConfmapModel,
        ranges: npt.ArrayLike,
        intensities: npt.ArrayLike,
        angle_min: float,
        angle_increment: float,
        poses: npt.ArrayLike,
    ) -> int: ...
    def beam_hits(
        self,
        ranges: npt.ArrayLike,
        intensities: npt.ArrayLike,
        angle_min: float,
        angle_increment: float,
        poses: npt.ArrayLike,
    ) -> dict[str, npt.NDArray[Any]]: ...
    def glass_prob(self) -> npt.NDArray[np.float32]: ...
    def counts(self) -> npt.NDArray[np.uint32]: ...
    def reset(self) -> None: ...

def scene_true_map(
    scene_json: str,
    z: float,
    resolution: float,
    origin: tuple[float, float],
    width: int,
    height: int,
    *,
    z_max: float | None = None,
) -> npt.NDArray[np.uint8]: ...
def frame_incidence(frame: Frame, max_neighbour_m: float = 0.5) -> npt.NDArray[np.float32]: ...
