"""Depth cameras on glass: repair of the depth inside a glass mask, the reduction of a depth image to a
planar scan, and the supplementation of a LiDAR map with it (Zhang et al. 2024, §3.3).

:func:`repair` fills the small holes with the median of their valid neighbours, then every pixel of
the glass mask from the nearest valid depths left / right / up / down outside it, weighted by
distance (the paper's Eq. 4). :func:`to_scan` turns a depth image into a planar scan (a height band,
the nearest point per bearing, as ``depthimage_to_laserscan``); :func:`supplement` adds the scan's
obstacles to an occupancy map along each bearing (Eq. 6). A depth of 0 is unknown, never free.

Depth images: uint16 in a unit (millimetres by default), or float in metres (0 / NaN = no depth).
:func:`read_depth` / :func:`write_depth` handle 16-bit PNG (mm), EXR (m, as ClearGrasp writes:
needs the ``OpenEXR`` package, ``pip install 'glassrs[camera]'``) and ``.npy``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import FormatError, InputError, SourceError

__all__ = [
    "CameraModel",
    "PlanarScan",
    "repair",
    "to_scan",
    "supplement",
    "read_depth",
    "write_depth",
    "read_mask",
]


def _mask_u8(mask: npt.ArrayLike | None, shape: tuple[int, ...]) -> np.ndarray | None:
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.ndim == 3 and m.shape[:2] == shape:
        m = (m != 0).any(axis=2)
    if m.shape != shape:
        raise InputError(f"mask: expected the depth's shape {shape}, got {m.shape}")
    if m.dtype == np.bool_:
        return np.ascontiguousarray(m, dtype=np.uint8)
    if not (np.issubdtype(m.dtype, np.integer) or np.issubdtype(m.dtype, np.floating)):
        raise InputError(f"mask: expected a numeric or bool array, got dtype {m.dtype}")
    return np.ascontiguousarray(m != 0, dtype=np.uint8)


def repair(
    depth: npt.ArrayLike,
    mask: npt.ArrayLike | None = None,
    *,
    median_max_hole_px: int = 64,
    replace_glass_depth: bool = True,
    mask_margin_px: int = 0,
    max_search_px: int = 0,
    idw_power: float = 0.0,
    return_stats: bool = False,
) -> Any:
    """Repair ``depth`` (H, W) inside ``mask`` (H, W), non-zero = glass; returns the repaired image
    in the same dtype (uint16 and float32 are processed as they are; float64 through float32; other
    integer types through uint16 when their values fit).

    - Holes (8-connected groups of pixels without depth) of at most ``median_max_hole_px`` pixels
      outside the mask are filled from the outside in with the median of the valid neighbours.
    - Every pixel inside the mask (dilated by ``mask_margin_px``) — or, with
      ``replace_glass_depth=False``, only its holes — gets Eq. 4: the linear interpolations between
      the nearest valid depths up/down and left/right (ignoring any farther than ``max_search_px``;
      0 = no limit), the axis with the shorter span weighted more. ``idw_power`` p > 0 combines the
      four sides by inverse-distance weights d^−p instead (more local: the nearest side dominates).

    Pixels that cannot be filled stay 0. With ``return_stats`` the result is ``(depth, stats)``,
    ``stats`` a dict (median_filled, void_pixels, void_filled).
    """
    for name, v in (
        ("median_max_hole_px", median_max_hole_px),
        ("mask_margin_px", mask_margin_px),
        ("max_search_px", max_search_px),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"{name}: expected an integer ≥ 0, got {v!r}")
    d = np.asarray(depth)
    if d.ndim != 2 or d.size == 0:
        raise InputError(f"depth: expected a non-empty 2-D array (height, width), got shape {d.shape}")
    dtype = d.dtype
    if dtype == np.uint16 or dtype == np.float32:
        work = np.ascontiguousarray(d)
    elif np.issubdtype(dtype, np.floating):
        work = np.ascontiguousarray(d, dtype=np.float32)
    elif np.issubdtype(dtype, np.integer):
        if d.min() < 0 or d.max() > 65535:
            raise InputError(
                f"depth: expected integer depths in 0 … 65535 (a uint16 unit), got {d.min()} … {d.max()}"
            )
        work = np.ascontiguousarray(d, dtype=np.uint16)
    else:
        raise InputError(f"depth: expected a uint16 or float array, got dtype {dtype}")
    m = _mask_u8(mask, d.shape)
    out, stats = _core.depth_repair(
        work,
        m,
        median_max_hole_px=int(median_max_hole_px),
        replace_glass_depth=bool(replace_glass_depth),
        mask_margin_px=int(mask_margin_px),
        max_search_px=int(max_search_px),
        idw_power=float(idw_power),
    )
    if out.dtype != dtype:
        out = out.astype(dtype)
    return (out, dict(stats)) if return_stats else out


@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics of a depth camera (pixels)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise InputError(f"width × height: expected ≥ 1 × 1, got {self.width} × {self.height}")
        for n in ("fx", "fy"):
            v = getattr(self, n)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{n}: expected a finite focal length > 0 px, got {v}")
        for n in ("cx", "cy"):
            if not math.isfinite(getattr(self, n)):
                raise InputError(f"{n}: expected a finite principal point, got {getattr(self, n)}")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike[str]) -> CameraModel:
        """Read intrinsics from a YAML file with ``fx fy cx cy`` and ``width height`` (or
        ``xres yres``, as ClearGrasp's ``camera_intrinsics.yaml``)."""
        import yaml

        p = Path(path)
        try:
            spec = yaml.safe_load(p.read_text())
        except OSError as e:
            raise SourceError(f"reading {p}: {e}") from e
        except yaml.YAMLError as e:
            raise FormatError(f"{p}: not YAML ({e})") from e
        if not isinstance(spec, dict):
            raise FormatError(f"{p}: expected a mapping of intrinsics, got {type(spec).__name__}")

        def num(*keys: str) -> float:
            for k in keys:
                if k in spec:
                    v = spec[k]
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        raise FormatError(f"{p}: {k}: expected a number, got {v!r}")
                    return float(v)
            raise FormatError(f"{p}: missing {' or '.join(keys)}")

        return cls(
            int(num("width", "xres")), int(num("height", "yres")), num("fx"), num("fy"), num("cx"), num("cy")
        )

    @classmethod
    def from_sim(cls, params: dict[str, Any]) -> CameraModel:
        """From the simulator's camera parameters (:func:`glassrs.sim.default_depth_camera`)."""
        return cls(
            int(params["width"]),
            int(params["height"]),
            float(params["fx"]),
            float(params["fy"]),
            float(params["cx"]),
            float(params["cy"]),
        )


@dataclass
class PlanarScan:
    """A planar scan: ``ranges[k]`` (m, NaN = no reading) at bearing ``angle_min + k·angle_increment``
    (rad, counter-clockwise) from ``origin`` (x, y)."""

    origin: tuple[float, float]
    angle_min: float
    angle_increment: float
    ranges: npt.NDArray[np.float32]

    @property
    def angles(self) -> npt.NDArray[np.float64]:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def points(self) -> npt.NDArray[np.float64]:
        """(N, 2) world x, y of the readings."""
        ok = np.isfinite(self.ranges)
        a, r = self.angles[ok], self.ranges[ok].astype(np.float64)
        return np.stack([self.origin[0] + r * np.cos(a), self.origin[1] + r * np.sin(a)], 1)


def to_scan(
    depth: npt.ArrayLike,
    camera: CameraModel,
    pose: npt.ArrayLike,
    *,
    z_min: float = 0.05,
    z_max: float = 2.0,
    range_max: float = 4.0,
    range_min: float = 0.0,
    depth_scale: float | None = None,
    angle_increment: float | None = None,
) -> PlanarScan:
    """Reduce a depth image to a planar scan. ``pose``: (4, 4) camera body → map (or base) frame,
    ROS axes with x along the optical axis (the simulator's convention). Points with a height in
    [``z_min``, ``z_max``] of that frame count; each bearing bin (default one image column's angle,
    1/fx) keeps the nearest horizontal range. ``depth_scale``: metres per unit (default 0.001 for
    integer images, 1 for float)."""
    d = np.asarray(depth)
    if d.ndim != 2 or d.shape != (camera.height, camera.width):
        raise InputError(
            f"depth: expected the camera's shape ({camera.height}, {camera.width}), got {d.shape}"
        )
    if d.dtype == np.uint16 or d.dtype == np.float32:
        work = d
    elif np.issubdtype(d.dtype, np.floating):
        work = d.astype(np.float32)
    elif np.issubdtype(d.dtype, np.integer) and d.size and d.min() >= 0 and d.max() <= 65535:
        work = d.astype(np.uint16)
    else:
        raise InputError(f"depth: expected uint16 or float depths, got dtype {d.dtype}")
    if depth_scale is None:
        depth_scale = 0.001 if work.dtype == np.uint16 else 1.0
    s = _core.depth_to_scan(
        work,
        (camera.fx, camera.fy, camera.cx, camera.cy),
        np.asarray(pose, dtype=np.float64),
        z_min=float(z_min),
        z_max=float(z_max),
        range_max=float(range_max),
        depth_scale=float(depth_scale),
        range_min=float(range_min),
        angle_increment=None if angle_increment is None else float(angle_increment),
    )
    return PlanarScan(tuple(s["origin"]), float(s["angle_min"]), float(s["angle_increment"]), s["ranges"])


def _cells_of(grid: Any) -> tuple[np.ndarray, float, tuple[float, float]]:
    """(int8 cells, resolution, (x, y) origin) of an :class:`glassrs.maps.OccupancyMap`."""
    if abs(float(grid.origin[2])) > 1e-12:
        raise InputError(f"map origin yaw: expected 0 (an axis-aligned map), got {grid.origin[2]}")
    cells = np.where(grid.occupied, 100, np.where(grid.free, 0, -1)).astype(np.int8)
    return cells, float(grid.resolution), (float(grid.origin[0]), float(grid.origin[1]))


def supplement(
    grid: Any,
    scans: PlanarScan | list[PlanarScan],
    *,
    epsilon: float = 0.1,
    rho: float = 0.5,
    max_range: float = 4.0,
) -> tuple[Any, dict[str, int]]:
    """Add the obstacles of ``scans`` (in the map's frame) to ``grid`` (a
    :class:`glassrs.maps.OccupancyMap`); returns (the new map, counts). Along each bearing with a
    reading d_camera, the first occupied cell of the map gives d_lidar: when the two differ by more
    than ``epsilon`` the nearer is kept (the camera's cell is marked when it is nearer, the map is
    left as it is when the LiDAR is), else d = ρ·d_lidar + (1 − ρ)·d_camera is marked (Eq. 6). Only
    obstacles are added: bearings without a reading change nothing."""
    cells, res, origin = _cells_of(grid)
    total: dict[str, int] = {}
    for s in [scans] if isinstance(scans, PlanarScan) else list(scans):
        st = _core.map_supplement(
            cells,
            res,
            origin,
            (float(s.origin[0]), float(s.origin[1])),
            float(s.angle_min),
            float(s.angle_increment),
            np.asarray(s.ranges, dtype=np.float32),
            epsilon_m=float(epsilon),
            rho=float(rho),
            max_range_m=float(max_range),
        )
        for k, v in st.items():
            total[k] = total.get(k, 0) + int(v)
    return grid.with_data(cells), total


# --- files ----------------------------------------------------------------------------------


def _read_exr(p: Path) -> np.ndarray:
    try:
        import OpenEXR
    except ImportError as e:
        raise SourceError(
            f"{p}: reading EXR needs the OpenEXR package (pip install 'glassrs[camera]')"
        ) from e
    try:
        with OpenEXR.File(str(p)) as f:
            ch = f.channels()
            for name in ("Z", "Y", "R", "RGB", "RGBA", "depth", "D"):
                if name in ch:
                    a = np.asarray(ch[name].pixels)
                    break
            else:
                a = np.asarray(next(iter(ch.values())).pixels)
    except OSError as e:
        raise SourceError(f"reading {p}: {e}") from e
    except Exception as e:  # the OpenEXR bindings raise plain exceptions on corrupt files
        raise FormatError(f"{p}: not a readable EXR image ({e})") from e
    if a.ndim == 3:
        a = a[..., 0]
    return np.ascontiguousarray(a, dtype=np.float32)


def _write_exr(p: Path, d: np.ndarray) -> None:
    try:
        import OpenEXR
    except ImportError as e:
        raise SourceError(
            f"{p}: writing EXR needs the OpenEXR package (pip install 'glassrs[camera]')"
        ) from e
    d = np.ascontiguousarray(d, dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    rgb = np.ascontiguousarray(np.repeat(d[..., None], 3, axis=2))
    try:
        with OpenEXR.File(header, {"RGB": rgb}) as f:
            f.write(str(p))
    except Exception as e:
        raise SourceError(f"writing {p}: {e}") from e


def _pil() -> Any:
    try:
        from PIL import Image
    except ImportError as e:
        raise SourceError("reading and writing PNG needs Pillow (pip install 'glassrs[camera]')") from e
    return Image


def _read_png(p: Path) -> np.ndarray:
    image = _pil()
    try:
        with image.open(p) as im:
            a = np.asarray(im)
    except OSError as e:
        raise SourceError(f"reading {p}: {e}") from e
    except Exception as e:
        raise FormatError(f"{p}: not a readable image ({e})") from e
    return a


def read_depth(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a depth image: 16-bit PNG (uint16, e.g. mm), EXR (float32 m; the first of Z / Y / R /
    RGB) or ``.npy`` (as stored)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".exr":
        return _read_exr(p)
    if ext == ".npy":
        try:
            a = np.load(p, allow_pickle=False)
        except OSError as e:
            raise SourceError(f"reading {p}: {e}") from e
        except ValueError as e:
            raise FormatError(f"{p}: not a numpy array file ({e})") from e
        if a.ndim != 2:
            raise FormatError(f"{p}: expected a 2-D depth array, got shape {a.shape}")
        return a
    if ext == ".png":
        a = _read_png(p)
        if a.ndim != 2:
            raise FormatError(f"{p}: expected a single-channel depth PNG, got shape {a.shape}")
        if a.dtype != np.uint16:
            a = a.astype(np.uint16)
        return a
    raise InputError(f"depth: expected a .png (16-bit), .exr or .npy file, got {p.name!r}")


def write_depth(path: str | os.PathLike[str], depth: npt.ArrayLike) -> Path:
    """Write a depth image by extension: ``.png`` 16-bit (integers, e.g. mm; float metres are
    written as millimetres), ``.exr`` float32 metres (integers are taken as millimetres), ``.npy``
    as it is."""
    p = Path(path)
    d = np.asarray(depth)
    ext = p.suffix.lower()
    if ext == ".npy":
        try:
            np.save(p, d)
        except OSError as e:
            raise SourceError(f"writing {p}: {e}") from e
    elif ext == ".exr":
        if not np.issubdtype(d.dtype, np.floating):
            d = d.astype(np.float32) * np.float32(0.001)
        _write_exr(p, d)
    elif ext == ".png":
        if np.issubdtype(d.dtype, np.floating):
            d = np.where(np.isfinite(d), np.round(d * 1000.0), 0).clip(0, 65535).astype(np.uint16)
        image = _pil()
        try:
            image.fromarray(np.ascontiguousarray(d, dtype=np.uint16)).save(p)
        except OSError as e:
            raise SourceError(f"writing {p}: {e}") from e
    else:
        raise InputError(f"out: expected a .png, .exr or .npy path, got {p.name!r}")
    return p


def read_mask(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a mask image (PNG or any image Pillow reads; ``.npy``) as bool, non-zero = glass."""
    p = Path(path)
    if p.suffix.lower() == ".npy":
        try:
            a = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise SourceError(f"reading {p}: {e}") from e
    else:
        a = _read_png(p)
    if a.ndim == 3:
        a = a[..., :3].any(axis=2) if a.shape[2] >= 3 else a[..., 0]
    if a.ndim != 2:
        raise FormatError(f"{p}: expected a 2-D mask, got shape {a.shape}")
    return a != 0
