# Type stubs of the compiled core, checked against the built module by mypy stubtest.
import os
from collections.abc import Iterable, Iterator, Sequence
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Frame",
    "SimScene",
    "__version__",
    "sim_builtin_scenes",
    "sim_default_depth_camera",
    "sim_default_physics",
    "sim_default_sensor",
    "sim_read_tum",
    "sim_write_tum",
    "PacketDecoder",
    "PcapFrames",
    "decode_scan",
    "default_calibration",
    "encode_packets",
    "write_pcap",
]

__version__: str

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
    def push(self, payload: bytes, timestamp: float = ...) -> list[Frame]: ...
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
    packets: Sequence[bytes],
    stamps: npt.ArrayLike | None = None,
    sensor: str = "VLP-16",
    calibration: Any = None,
) -> Frame: ...
def encode_packets(frame: Frame, sensor: str = "VLP-16", calibration: Any = None) -> list[bytes]: ...
def write_pcap(
    path: str | PathLike[str], frames: Iterable[Frame], sensor: str = "VLP-16", calibration: Any = None
) -> int: ...
def default_calibration(sensor: str = "VLP-16") -> dict[str, list[float]]: ...
