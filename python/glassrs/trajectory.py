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

__all__ = ["pose_at", "quat_to_matrix", "read_tum", "write_tum"]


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
