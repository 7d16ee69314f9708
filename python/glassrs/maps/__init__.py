"""A minimal 2-D occupancy grid built from LiDAR frames, raw or glass-corrected.

:class:`OccupancyGrid` (the core's) holds log-odds per cell; each point of a frame whose world z lies
in the z band casts a ray from the sensor: cells crossed are cleared (``l_free``), the end cell is
marked (``l_occ``). Built from corrected ranges, beams that passed through glass end on the pane, so
the glass shows as occupied; built from raw ranges, the pane's cells are cleared.

Maps are saved in the ROS map_server format: ``<stem>.pgm`` (trinary: 254 free, 0 occupied, 205
unknown; first image row = top of the map) and ``<stem>.yaml`` (image, resolution, origin [x, y, yaw]
of the lower-left pixel, negate 0, occupied_thresh 0.65, free_thresh 0.25 (nav2; ROS 1 uses 0.196)).
Poses come from TUM trajectory files (``t tx ty tz qx qy qz qw``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._core import OccupancyGrid
from ..errors import InputError
from ..trajectory import pose_at, quat_to_matrix, read_tum
from .map_server import OccupancyMap, load_map, save_keepout

__all__ = [
    "OccupancyGrid",
    "OccupancyMap",
    "grid_from_frames",
    "load_map",
    "pose_at",
    "quat_to_matrix",
    "read_tum",
    "save_keepout",
]


def grid_from_frames(
    frames: Sequence[Any],
    poses: Sequence[np.ndarray],
    *,
    points: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
    resolution: float = 0.05,
    z_band: tuple[float, float] = (-1e9, 1e9),
    max_range: float = float("inf"),
    bounds: tuple[float, float, float, float] | None = None,
    margin: float = 1.0,
) -> OccupancyGrid:
    """Build a grid from frames seen from ``poses`` (4×4 sensor → world each). ``points`` gives
    per frame the (x, y, z) sensor-frame arrays to use instead of the frame's own (e.g. the
    corrected coordinates of a detection). ``bounds`` = (x_min, y_min, x_max, y_max) in the world;
    by default the extent of the points and poses plus ``margin``."""
    if len(poses) != len(frames):
        raise InputError(f"poses: expected {len(frames)} (one per frame), got {len(poses)}")
    pts = points if points is not None else [(f.x, f.y, f.z) for f in frames]
    if len(pts) != len(frames):
        raise InputError(f"points: expected {len(frames)} (one per frame), got {len(pts)}")
    if bounds is None:
        lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
        for (x, y, z), pose in zip(pts, poses, strict=True):
            xyz = np.stack([np.ravel(x), np.ravel(y), np.ravel(z)], 1).astype(np.float64)
            xyz = xyz[np.isfinite(xyz).all(1)]
            w = xyz @ np.asarray(pose)[:3, :3].T + np.asarray(pose)[:3, 3]
            both = np.vstack([w[:, :2], np.asarray(pose)[None, :2, 3]])
            lo, hi = np.minimum(lo, both.min(0)), np.maximum(hi, both.max(0))
        bounds = (lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin)
    x0, y0, x1, y1 = bounds
    width = max(1, int(np.ceil((x1 - x0) / resolution)))
    height = max(1, int(np.ceil((y1 - y0) / resolution)))
    grid = OccupancyGrid(resolution, (x0, y0), width, height)
    for (x, y, z), pose in zip(pts, poses, strict=True):
        grid.integrate(x, y, z, pose, z_min=z_band[0], z_max=z_band[1], max_range=max_range)
    return grid
