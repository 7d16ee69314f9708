# Type stubs of the compiled core, checked against the built module by mypy stubtest.
from collections.abc import Iterable, Iterator
from os import PathLike
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "Frame",
    "PacketDecoder",
    "PcapFrames",
    "__version__",
    "decode_scan",
    "default_calibration",
    "encode_packets",
    "write_pcap",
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
