# Type stubs of the compiled core, checked against the built module by mypy stubtest.
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = ["Frame", "UdpReceiver", "__version__", "elevation_table", "organize_cloud"]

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
