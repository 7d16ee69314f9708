"""ROS map_server maps: ``map.yaml`` + image in, ``OccupancyMap`` (nav_msgs/OccupancyGrid values)
out, ray casting on it, and saving (maps, nav2 costmap values, nav2 keepout masks)."""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from .. import _core
from ..errors import FormatError, InputError, SourceError

__all__ = ["OccupancyMap", "load_map", "save_keepout"]

_MODES = ("trinary", "scale", "raw")


def _number(spec: dict[str, Any], key: str, default: float | None, path: Path) -> float:
    if key not in spec:
        if default is None:
            raise FormatError(f"{path}: map yaml without the required key {key!r}")
        return default
    v = spec[key]
    try:
        ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
    except OverflowError:  # an integer beyond float range
        ok = False
    if not ok:
        r = repr(v)
        raise FormatError(
            f"{path}: {key}: expected a finite number, got {r if len(r) <= 60 else r[:57] + '...'}"
        )
    return float(v)


def _resolve_image(yaml_path: Path, image: str) -> Path:
    p = Path(image)
    cand = p if p.is_absolute() else yaml_path.parent / p
    if cand.is_file():
        return cand
    beside = yaml_path.parent / p.name
    if beside.is_file():
        warnings.warn(
            f"{yaml_path}: image {image!r} does not exist; using {beside.name!r} beside the yaml",
            stacklevel=3,
        )
        return beside
    raise SourceError(f"{yaml_path}: image {image!r} not found (nor {beside.name!r} beside the yaml)")


@dataclass
class OccupancyMap:
    """A map as ``nav_msgs/OccupancyGrid``: ``data`` int8 (H, W), −1 unknown, 0 … 100, row 0 at the
    origin (the bottom of the image); ``resolution`` m per cell; ``origin`` (x, y, yaw) of the
    lower-left corner of cell (0, 0). ``mode``, ``negate`` and the thresholds are those of the yaml
    (used again by :meth:`save`)."""

    data: npt.NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mode: str = "trinary"
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    _caster: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = np.asarray(self.data)
        if d.ndim != 2 or d.size == 0:
            raise InputError(f"data: expected a non-empty 2-D array, got shape {d.shape}")
        if d.dtype != np.int8:
            if np.issubdtype(d.dtype, np.integer) and ((d >= -1) & (d <= 100)).all():
                d = d.astype(np.int8)
            else:
                raise InputError(f"data: expected int8 values in −1 … 100, got dtype {d.dtype}")
        self.data = d
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise InputError(f"resolution: expected a finite value > 0 m, got {self.resolution}")
        if len(self.origin) != 3 or not all(math.isfinite(v) for v in self.origin):
            raise InputError(f"origin: expected finite (x, y, yaw), got {self.origin}")
        self.origin = (float(self.origin[0]), float(self.origin[1]), float(self.origin[2]))
        if self.mode not in _MODES:
            raise InputError(f"mode: expected one of {', '.join(_MODES)}, got {self.mode!r}")
        if not (0.0 <= self.free_thresh <= self.occupied_thresh <= 1.0):
            raise InputError(
                "free_thresh, occupied_thresh: expected 0 ≤ free ≤ occupied ≤ 1, "
                f"got {self.free_thresh}, {self.occupied_thresh}"
            )

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    @property
    def occupied(self) -> npt.NDArray[np.bool_]:
        """Occupied cells: value 100 (trinary / scale), ≥ 100·occupied_thresh (raw)."""
        if self.mode == "raw":
            return self.data >= round(100 * self.occupied_thresh)
        return self.data == 100

    @property
    def free(self) -> npt.NDArray[np.bool_]:
        """Free cells: value 0 (trinary / scale), 0 … 100·free_thresh (raw)."""
        if self.mode == "raw":
            return (self.data >= 0) & (self.data <= round(100 * self.free_thresh))
        return self.data == 0

    @property
    def unknown(self) -> npt.NDArray[np.bool_]:
        return self.data < 0

    def world_to_cell(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(row, column) int64 arrays of world points (may lie outside the grid)."""
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        dx, dy = np.asarray(x, float) - self.origin[0], np.asarray(y, float) - self.origin[1]
        gx, gy = (c * dx + s * dy) / self.resolution, (-s * dx + c * dy) / self.resolution
        return np.floor(gy).astype(np.int64), np.floor(gx).astype(np.int64)

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) float64 (H, W) of every cell centre."""
        j, i = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        gx, gy = j * self.resolution, i * self.resolution
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        return self.origin[0] + c * gx - s * gy, self.origin[1] + s * gx + c * gy

    def caster(self) -> _core.RayCaster:
        """The core's ray caster of the occupied cells (built once)."""
        if self._caster is None:
            self._caster = _core.RayCaster(self.occupied, self.resolution, self.origin)
        return self._caster

    def raycast(
        self, poses: npt.ArrayLike, angles: npt.ArrayLike, max_range: float
    ) -> npt.NDArray[np.float32]:
        """Expected ranges float32 (P, B): beams at ``angles`` (B,) rad relative to each pose's yaw
        from ``poses`` (P, 3) = x, y, yaw in the map frame; the exact distance to where the beam
        enters the first occupied cell, ``max_range`` where it meets none (or leaves the map)."""
        return self.caster().cast(
            np.asarray(poses, np.float64), np.asarray(angles, np.float64), float(max_range)
        )

    def normals(self, radius: int = 3) -> npt.NDArray[np.float32]:
        """Unit surface normals float32 (H, W, 2) of the occupied cells (NaN elsewhere)."""
        return _core.cell_normals(self.occupied, self.free, int(radius))

    def costmap(self, *, lethal_threshold: int = 100, trinary: bool = False) -> npt.NDArray[np.uint8]:
        """nav2 costmap values uint8 (H, W): 255 unknown, 254 lethal, 0 free, scaled between."""
        return _core.costmap_values(self.data, lethal_threshold=lethal_threshold, trinary=trinary)

    def image(self, mode: str | None = None) -> npt.NDArray[np.uint8]:
        """The map_saver image uint8 (H, W), first row = top."""
        return _core.occupancy_to_pgm(
            self.data,
            mode=mode or self.mode,
            negate=self.negate,
            occupied_thresh=self.occupied_thresh,
            free_thresh=self.free_thresh,
        )

    def save(self, yaml_path: str | os.PathLike[str], *, mode: str | None = None) -> Path:
        """Write ``<stem>.yaml`` and ``<stem>.pgm`` beside it (``image:`` relative); returns the
        yaml path."""
        y = Path(yaml_path)
        if y.suffix not in (".yaml", ".yml"):
            y = y.with_suffix(".yaml")
        pgm = y.with_suffix(".pgm")
        m = mode or self.mode
        if m not in _MODES:
            raise InputError(f"mode: expected one of {', '.join(_MODES)}, got {m!r}")
        _core.write_pgm(pgm, self.image(m))
        text = yaml.safe_dump(
            {
                "image": pgm.name,
                "mode": m,
                "resolution": float(self.resolution),
                "origin": [float(v) for v in self.origin],
                "negate": int(self.negate),
                "occupied_thresh": float(self.occupied_thresh),
                "free_thresh": float(self.free_thresh),
            },
            sort_keys=False,
            default_flow_style=None,
        )
        try:
            y.write_text(text)
        except OSError as e:
            raise SourceError(f"writing {y}: {e}") from e
        return y

    def with_data(self, data: npt.ArrayLike) -> OccupancyMap:
        """A map with the same geometry and yaml settings and other cell values."""
        return OccupancyMap(
            np.asarray(data),
            self.resolution,
            self.origin,
            self.mode,
            self.negate,
            self.occupied_thresh,
            self.free_thresh,
        )


def load_map(yaml_path: str | os.PathLike[str]) -> OccupancyMap:
    """Read a map_server map (``map.yaml`` and its PGM image). An ``image:`` path that does not
    resolve (an absolute path of another machine) falls back to the file of that name beside the
    yaml, with a warning. Missing thresholds default to 0.65 / 0.196, mode to trinary."""
    p = Path(yaml_path)
    try:
        text = p.read_bytes()
    except OSError as e:
        raise SourceError(f"reading {p}: {e}") from e
    try:
        spec = yaml.safe_load(text)  # (bytes: the YAML reader checks the encoding)
    except yaml.YAMLError as e:
        raise FormatError(f"{p}: not YAML ({e})") from e
    if not isinstance(spec, dict) or "image" not in spec:
        raise FormatError(f"{p}: not a map_server yaml (no 'image' key)")
    if not isinstance(spec["image"], str):
        raise FormatError(f"{p}: image: expected a path, got {spec['image']!r}")
    origin = spec.get("origin", [0.0, 0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 3):
        raise FormatError(f"{p}: origin: expected [x, y, yaw], got {origin!r}")
    try:
        origin_f = tuple(float(v) for v in origin)
    except (TypeError, ValueError, OverflowError) as e:
        raise FormatError(f"{p}: origin: expected numbers, got {origin!r:.80}") from e
    if not all(math.isfinite(v) for v in origin_f):
        raise FormatError(f"{p}: origin: expected finite numbers, got {origin!r:.80}")
    mode = spec.get("mode", "trinary")
    if mode not in _MODES:
        raise FormatError(f"{p}: mode: expected one of {', '.join(_MODES)}, got {mode!r}")
    negate = spec.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise FormatError(f"{p}: negate: expected 0 or 1, got {negate!r}")
    res = _number(spec, "resolution", None, p)
    occ = _number(spec, "occupied_thresh", 0.65, p)
    free = _number(spec, "free_thresh", 0.196, p)
    img_path = _resolve_image(p, spec["image"])
    if img_path.suffix.lower() not in (".pgm", ".pnm"):
        raise FormatError(f"{img_path}: only PGM images are read (got {img_path.suffix!r})")
    pixels, maxval = _core.read_pgm(img_path)
    try:
        data = _core.pgm_to_occupancy(
            pixels, maxval, mode=mode, negate=bool(negate), occupied_thresh=occ, free_thresh=free
        )
    except InputError as e:
        raise FormatError(f"{p}: {e}") from e
    return OccupancyMap(data, res, origin_f, mode, bool(negate), occ, free)  # type: ignore[arg-type]


def save_keepout(yaml_path: str | os.PathLike[str], like: OccupancyMap, keepout: npt.ArrayLike) -> Path:
    """Write a nav2 keepout filter mask (``filter_mask.yaml`` + pgm, trinary): cells of
    ``keepout`` (bool (H, W), row 0 at the origin, e.g. the glass cells) become occupied (100 →
    lethal for the keepout filter), the rest free; same geometry as ``like``."""
    k = np.asarray(keepout, bool)
    if k.shape != like.data.shape:
        raise InputError(f"keepout: expected shape {like.data.shape}, got {k.shape}")
    mask = OccupancyMap(
        np.where(k, 100, 0).astype(np.int8), like.resolution, like.origin, "trinary", False, 0.65, 0.196
    )
    return mask.save(yaml_path)
