"""2-D laser scans as arrays (the ``confmap`` scan file), from npz files, ROS bags and the
simulator, and the matching of poses to scans."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .._npz import finite_scalar, read_npz, real_array
from ..errors import FormatError, InputError

__all__ = ["Scans", "load_scans", "nearest_scans", "poses_2d"]


@dataclass
class Scans:
    """N scans of B beams (ROS LaserScan layout): ``ranges`` float32 (N, B), NaN = no return;
    ``intensities`` float32 (N, B) (NaN when the sensor gives none); beam k at ``angle_min +
    k·angle_increment`` (rad, counter-clockwise from the sensor's x); ``timestamp_s`` float64 (N,)."""

    ranges: npt.NDArray[np.float32]
    intensities: npt.NDArray[np.float32]
    angle_min: float
    angle_increment: float
    timestamp_s: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        self.ranges = np.asarray(self.ranges, np.float32)
        self.intensities = np.asarray(self.intensities, np.float32)
        self.timestamp_s = np.asarray(self.timestamp_s, np.float64)
        if self.ranges.ndim != 2:
            raise InputError(f"ranges: expected (N, B), got shape {self.ranges.shape}")
        if self.intensities.shape != self.ranges.shape:
            raise InputError(
                f"intensities: expected shape {self.ranges.shape} (as ranges), got {self.intensities.shape}"
            )
        if self.timestamp_s.shape != (self.ranges.shape[0],):
            raise InputError(f"timestamp_s: expected ({self.ranges.shape[0]},), got {self.timestamp_s.shape}")
        if not (np.isfinite(self.angle_min) and np.isfinite(self.angle_increment)):
            raise InputError(
                "angle_min, angle_increment: expected finite values, "
                f"got {self.angle_min}, {self.angle_increment}"
            )
        self.angle_min = float(self.angle_min)
        self.angle_increment = float(self.angle_increment)

    def __len__(self) -> int:
        return int(self.ranges.shape[0])

    @property
    def angles(self) -> npt.NDArray[np.float64]:
        return self.angle_min + np.arange(self.ranges.shape[1]) * self.angle_increment

    def save(self, path: str | os.PathLike[str]) -> None:
        np.savez_compressed(
            path,
            ranges=self.ranges,
            intensities=self.intensities,
            angle_min=np.float64(self.angle_min),
            angle_increment=np.float64(self.angle_increment),
            timestamp_s=self.timestamp_s,
        )

    def subset(self, index: npt.ArrayLike) -> Scans:
        i = np.asarray(index)
        return Scans(
            self.ranges[i], self.intensities[i], self.angle_min, self.angle_increment, self.timestamp_s[i]
        )

    @classmethod
    def from_frames(cls, frames: list) -> Scans:
        """One-ring frames of a 2-D scanner (the simulator's UTM-30LX, or LaserScan frames) in
        counter-clockwise column order."""
        if not frames:
            raise InputError("frames: expected at least one frame, got none")
        az = np.deg2rad(np.asarray(frames[0].azimuth_deg, np.float64))
        a = np.unwrap(az)
        step = float(np.median(np.diff(a))) if len(a) > 1 else 0.0
        amin = float((a[0] + np.pi) % (2 * np.pi) - np.pi)
        r = np.stack([np.asarray(f.range, np.float32).reshape(-1) for f in frames])
        i = np.stack([np.asarray(f.intensity, np.float32).reshape(-1) for f in frames])
        t = np.array([f.timestamp for f in frames], np.float64)
        return cls(r, i, amin, step, t)


def load_scans(path: str | os.PathLike[str], *, topic: str | None = None) -> Scans:
    """Scans from an ``.npz`` (keys ``ranges``, ``intensities``, ``angle_min``, ``angle_increment``,
    ``timestamp_s``) or a ROS 1 / ROS 2 bag of ``sensor_msgs/LaserScan`` (ranges outside
    [range_min, range_max] become NaN; intensities NaN when the messages carry none)."""
    p = Path(path)
    if p.suffix == ".npz":
        z = read_npz(p, "scan file")
        need = ("ranges", "angle_min", "angle_increment", "timestamp_s")
        missing = [k for k in need if k not in z]
        if missing:
            raise FormatError(f"{p}: not a scan file (missing {', '.join(missing)})")
        r = real_array(z, "ranges", p)
        inten = (
            real_array(z, "intensities", p) if "intensities" in z else np.full(r.shape, np.nan, np.float32)
        )
        amin, inc = finite_scalar(z, "angle_min", p), finite_scalar(z, "angle_increment", p)
        try:
            return Scans(r, inten, amin, inc, real_array(z, "timestamp_s", p))
        except InputError as e:
            raise FormatError(f"{p}: {e}") from None
    from ..io.bag import read_bag

    frames = list(read_bag(p, topic=topic))
    if not frames or frames[0].range.shape[0] != 1:
        raise FormatError(f"{p}: expected sensor_msgs/LaserScan messages (one-ring frames)")
    scans = Scans.from_frames(frames)
    if not np.any(scans.intensities):  # messages without intensities
        scans.intensities = np.full(scans.ranges.shape, np.nan, np.float32)
    return scans


def poses_2d(poses: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 3) x, y, yaw of (N, 4, 4) sensor → world matrices."""
    m = np.asarray(poses, np.float64)
    if m.ndim != 3 or m.shape[1:] != (4, 4):
        raise InputError(f"poses: expected (N, 4, 4), got {m.shape}")
    return np.column_stack([m[:, 0, 3], m[:, 1, 3], np.arctan2(m[:, 1, 0], m[:, 0, 0])])


def nearest_scans(scan_times: npt.ArrayLike, pose_times: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """For each pose, the index of the scan nearest in time (the paper's pairing)."""
    st = np.asarray(scan_times, np.float64)
    pt = np.asarray(pose_times, np.float64)
    if st.size == 0:
        raise InputError("scans: expected at least one scan, got none")
    order = np.argsort(st, kind="stable")
    s = st[order]
    k = np.clip(np.searchsorted(s, pt), 1, len(s) - 1) if len(s) > 1 else np.zeros(len(pt), int)
    if len(s) > 1:
        left = s[k - 1]
        k = np.where(np.abs(pt - left) <= np.abs(s[k] - pt), k - 1, k)
    return order[k].astype(np.int64)
