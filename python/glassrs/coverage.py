"""Full-coverage paths over a map and the map metrics of Zhang et al. 2024 (§4.4, Table 3).

:func:`plan` inflates the obstacles of an :class:`glassrs.maps.OccupancyMap` by the robot radius,
splits the free space reachable from the start by a boustrophedon cellular decomposition (Choset
2000) and covers each cell by a bow-type path (lanes along y, alternately up and down), cells visited
greedily by grid distance (slivers already swept by a neighbour's lanes skipped). :func:`evaluate`
scores a path against a ground-truth map of the same grid: GOR (known cells / all cells, %), OPN
(occupied cells), CPL (path length, m), WCR (share of the path length outside the truly reachable
area, %), CP (the path crosses a truly occupied cell, or enters true free space cut off from the
start — behind a glass wall), and the share of the truly reachable area the robot sweeps.
:func:`render` draws a map and a path as a PNG.
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InputError, SourceError

__all__ = ["CoveragePath", "plan", "evaluate", "reachable", "render", "METRICS"]

METRICS = ("GOR", "OPN", "CPL", "WCR", "CP")


def _cells(grid: Any, what: str = "map") -> tuple[np.ndarray, float, tuple[float, float]]:
    for attr in ("occupied", "free", "resolution", "origin"):
        if not hasattr(grid, attr):
            raise InputError(f"{what}: expected a glassrs.maps.OccupancyMap, got {type(grid).__name__}")
    if abs(float(grid.origin[2])) > 1e-12:
        raise InputError(f"{what} origin yaw: expected 0 (an axis-aligned map), got {grid.origin[2]}")
    cells = np.where(grid.occupied, 100, np.where(grid.free, 0, -1)).astype(np.int8)
    return cells, float(grid.resolution), (float(grid.origin[0]), float(grid.origin[1]))


@dataclass
class CoveragePath:
    """A coverage path: ``xy`` (N, 2) world waypoints joined by straight segments, start first."""

    xy: npt.NDArray[np.float64]
    cells: int
    reachable_cells: int

    @property
    def length(self) -> float:
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum()) if len(self.xy) > 1 else 0.0

    @property
    def start(self) -> tuple[float, float]:
        return float(self.xy[0, 0]), float(self.xy[0, 1])

    @property
    def end(self) -> tuple[float, float]:
        return float(self.xy[-1, 0]), float(self.xy[-1, 1])

    def tum(self, speed: float = 0.3) -> npt.NDArray[np.float64]:
        """TUM rows ``t x y z qx qy qz qw``: times at ``speed`` m/s along the path, heading along each
        segment (the last keeps the previous one)."""
        if not (math.isfinite(speed) and speed > 0):
            raise InputError(f"speed: expected a finite value > 0 m/s, got {speed}")
        xy = self.xy
        seg = np.diff(xy, axis=0)
        t = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))]) / speed
        yaw = np.arctan2(seg[:, 1], seg[:, 0]) if len(seg) else np.zeros(0)
        yaw = np.concatenate([yaw, yaw[-1:] if len(yaw) else [0.0]])
        rows = np.zeros((len(xy), 8))
        rows[:, 0], rows[:, 1], rows[:, 2] = t, xy[:, 0], xy[:, 1]
        rows[:, 6], rows[:, 7] = np.sin(yaw / 2), np.cos(yaw / 2)
        return rows

    def save(self, path: str | os.PathLike[str], *, speed: float = 0.3) -> Path:
        """Write the path: ``.csv`` (``x,y`` per line, with a header) or TUM otherwise (``.txt``,
        ``.tum``)."""
        p = Path(path)
        try:
            if p.suffix.lower() == ".csv":
                np.savetxt(p, self.xy, fmt="%.4f", delimiter=",", header="x,y", comments="")
            else:
                np.savetxt(p, self.tum(speed), fmt="%.6f")
        except OSError as e:
            raise SourceError(f"writing {p}: {e}") from e
        return p


def plan(
    grid: Any,
    *,
    robot_radius: float = 0.2,
    lane_spacing: float | None = None,
    start: tuple[float, float] | None = None,
    unknown_is_obstacle: bool = True,
) -> CoveragePath:
    """A bow-type coverage path over the free space of ``grid`` reachable from ``start`` (world x,
    y; the nearest free cell is used; default: the free region with most cells, from its lowest x).
    The robot's centre keeps ``robot_radius`` (+ half a cell) from obstacles; lanes are at most
    ``lane_spacing`` apart (default twice the radius)."""
    cells, res, origin = _cells(grid)
    d = _core.coverage_plan(
        cells,
        res,
        origin,
        robot_radius=float(robot_radius),
        lane_spacing=0.0 if lane_spacing is None else float(lane_spacing),
        start=None if start is None else (float(start[0]), float(start[1])),
        unknown_is_obstacle=bool(unknown_is_obstacle),
    )
    return CoveragePath(np.asarray(d["path"]), int(d["cells"]), int(d["reachable_cells"]))


def reachable(
    grid: Any,
    start: tuple[float, float],
    *,
    robot_radius: float = 0.2,
    unknown_is_obstacle: bool = True,
) -> npt.NDArray[np.bool_]:
    """(H, W) mask, in ``grid.data``'s order, of the cells the robot's centre can reach from
    ``start`` (world x, y): free cells at least ``robot_radius`` (+ half a cell) from every
    obstacle, 4-connected to the nearest such cell of the start — the area the metrics call truly
    reachable when ``grid`` is the truth."""
    cells, res, origin = _cells(grid)
    return _core.coverage_reachable(
        cells,
        res,
        origin,
        (float(start[0]), float(start[1])),
        robot_radius=float(robot_radius),
        unknown_is_obstacle=bool(unknown_is_obstacle),
    )


def evaluate(
    path: CoveragePath | npt.ArrayLike,
    grid: Any,
    truth: Any,
    *,
    robot_radius: float = 0.2,
    unknown_is_obstacle: bool = True,
) -> dict[str, Any]:
    """The metrics of ``path`` planned on ``grid`` against ``truth`` (same size, resolution and
    origin): GOR %, OPN, CPL m, WCR %, CP (bool), ``collision_m`` (path length over truly occupied
    cells), ``coverage`` % of the truly reachable area swept, ``true_reachable_cells``."""
    xy = path.xy if isinstance(path, CoveragePath) else np.asarray(path, dtype=np.float64)
    cells, res, origin = _cells(grid)
    tcells, tres, torigin = _cells(truth, "truth")
    if (
        tcells.shape != cells.shape
        or abs(tres - res) > 1e-9
        or np.hypot(*np.subtract(torigin, origin)) > 1e-6
    ):
        raise InputError(
            f"truth: expected the map's grid {cells.shape} at {res} m, origin {origin}; "
            f"got {tcells.shape} at {tres} m, origin {torigin}"
        )
    return dict(
        _core.coverage_evaluate(
            xy,
            cells,
            tcells,
            res,
            origin,
            robot_radius=float(robot_radius),
            unknown_is_obstacle=bool(unknown_is_obstacle),
        )
    )


def _png(path: Path, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image as PNG (zlib; no image library needed)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
    try:
        path.write_bytes(png)
    except OSError as e:
        raise SourceError(f"writing {path}: {e}") from e


def render(
    grid: Any,
    path: CoveragePath | npt.ArrayLike | None,
    out: str | os.PathLike[str],
    *,
    scale: int = 2,
    truth: Any = None,
) -> Path:
    """Draw ``grid`` (free white, unknown grey, occupied black; with ``truth``, its occupied cells
    that the map has free in red) and ``path`` (yellow; start green, end red) into a PNG, north up,
    each cell ``scale`` pixels."""
    cells, res, origin = _cells(grid)
    h, w = cells.shape
    img = np.full((h, w, 3), 205, np.uint8)
    img[cells == 0] = 255
    img[cells >= 50] = 0
    if truth is not None:
        tc, _, _ = _cells(truth, "truth")
        if tc.shape == cells.shape:
            img[(tc >= 50) & (cells == 0)] = (220, 30, 30)
    if path is not None:
        xy = path.xy if isinstance(path, CoveragePath) else np.asarray(path, dtype=np.float64)
        pts = []
        for a, b in zip(xy[:-1], xy[1:], strict=False):
            n = max(2, int(np.ceil(np.hypot(*(b - a)) / (res / 3))))
            t = np.linspace(0.0, 1.0, n)[:, None]
            pts.append(a + (b - a) * t)
        if pts:
            p = np.vstack(pts)
            j = np.floor((p[:, 0] - origin[0]) / res).astype(int)
            i = np.floor((p[:, 1] - origin[1]) / res).astype(int)
            ok = (i >= 0) & (j >= 0) & (i < h) & (j < w)
            img[i[ok], j[ok]] = (230, 180, 0)

        def dot(x: float, y: float, colour: tuple[int, int, int]) -> None:
            jj, ii = int((x - origin[0]) / res), int((y - origin[1]) / res)
            img[max(ii - 2, 0) : ii + 3, max(jj - 2, 0) : jj + 3] = colour

        if len(xy):
            dot(xy[0, 0], xy[0, 1], (0, 170, 0))
            dot(xy[-1, 0], xy[-1, 1], (200, 0, 0))
    img = img[::-1]  # row 0 of the map is the bottom
    if scale > 1:
        img = np.repeat(np.repeat(img, scale, axis=0), scale, axis=1)
    dst = Path(out)
    _png(dst, np.ascontiguousarray(img))
    return dst
