"""Sensor trajectories: TUM files (``t tx ty tz qx qy qz qw`` per line) and poses as 4×4 sensor → world
matrices. Reading and writing TUM files is done by the core (one parser, bounded, errors with the
line number)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InputError

__all__ = ["TumPoses", "pose_at", "quat_to_matrix", "read_tum", "write_tum"]


def read_tum(path: str | os.PathLike[str]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Read a TUM trajectory: (timestamps (N,) float64, poses (N, 4, 4) sensor → world). Comment
    lines (``#``) and blank lines are skipped; a malformed line is a :class:`glassrs.FormatError`
    naming its number, an unreadable file a :class:`glassrs.SourceError`."""
    return _core.sim_read_tum(Path(path))


def write_tum(path: str | os.PathLike[str], timestamps: npt.ArrayLike, poses: npt.ArrayLike) -> None:
    """Write a TUM trajectory from timestamps (N,) and poses (N, 4, 4) or (N, 7) rows
    ``tx ty tz qx qy qz qw``."""
    _core.sim_write_tum(Path(path), timestamps, poses)


def quat_to_matrix(t: Sequence[float], q: Sequence[float]) -> npt.NDArray[np.float64]:
    """4×4 sensor → world from a translation and a quaternion (x, y, z, w; normalised here)."""
    x, y, z, w = (float(v) for v in q)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n < 1e-12:
        raise InputError(f"quaternion: expected a non-zero quaternion, got {tuple(q)}")
    x, y, z, w = x / n, y / n, z / n, w / n
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = [float(v) for v in t]
    return m


def pose_at(times: npt.ArrayLike, poses: npt.ArrayLike, t: float) -> npt.NDArray[np.float64]:
    """The pose whose timestamp is nearest to ``t``."""
    ts = np.asarray(times, np.float64)
    if ts.size == 0:
        raise InputError("times: expected at least one pose, got none")
    i = int(np.argmin(np.abs(ts - t)))
    return np.asarray(poses, np.float64)[i]


class TumPoses:
    """The poses of a TUM file, looked up by frame time (the nearest pose).

    A frame time (plus ``offset_s``, for a trajectory on another clock) outside the file's span by
    more than ``tolerance_s`` is an :class:`glassrs.InputError` giving both time ranges: a file
    that does not cover the frames would otherwise give them all its first or last pose."""

    def __init__(self, path: str | os.PathLike[str], offset_s: float = 0.0, tolerance_s: float = 0.5) -> None:
        if not (np.isfinite(offset_s) and np.isfinite(tolerance_s) and tolerance_s >= 0):
            raise InputError(
                f"offset_s / tolerance_s: expected finite values (tolerance ≥ 0), got "
                f"{offset_s} / {tolerance_s}"
            )
        self.path = Path(path)
        self.times, self.poses = read_tum(path)
        if self.times.size == 0:
            raise InputError(f"{self.path}: holds no pose")
        order = np.argsort(self.times, kind="stable")
        self.times, self.poses = self.times[order], self.poses[order]
        self.offset_s, self.tolerance_s = float(offset_s), float(tolerance_s)
        self._first_frame: float | None = None

    def __call__(self, t: float) -> npt.NDArray[np.float64]:
        if self._first_frame is None:
            self._first_frame = float(t)
        q = float(t) + self.offset_s
        t0, t1 = float(self.times[0]), float(self.times[-1])
        if not (t0 - self.tolerance_s <= q <= t1 + self.tolerance_s):
            when = f"{t:.3f} s" + (f" + offset {self.offset_s:.3f} s = {q:.3f} s" if self.offset_s else "")
            raise InputError(
                f"poses {self.path}: frame time {when} lies outside the trajectory's {t0:.3f}–{t1:.3f} s "
                f"(frames from {self._first_frame:.3f} s); the clocks differ? give --pose-offset "
                f"{t0 - float(t):.3f} to start the trajectory at this frame"
            )
        i = int(np.searchsorted(self.times, q))
        if i > 0 and (i == self.times.size or q - self.times[i - 1] <= self.times[i] - q):
            i -= 1
        return self.poses[i]
