"""Point clouds ⇄ frames: numpy structured arrays and ``sensor_msgs/PointCloud2`` messages.

Input is read through views: a PointCloud2 ``data`` buffer becomes a structured array by field
offsets and ``point_step`` / ``row_step`` without a copy (any padding), each field is a strided view of
it, and the core copies each field once into the frame. Velodyne's fields are x, y, z, intensity
(FLOAT32), ring (UINT16) and time (FLOAT32, seconds from the scan stamp); other numeric types are
converted once.

* an **organised** cloud (2-D array, or PointCloud2 with ``height > 1``) keeps its layout: each
  column of the cloud is a frame column, the rows are its rings (the ``ring`` field when present);
* an **unordered** cloud (1-D, or ``height == 1``) is binned by azimuth into columns (default 0.2°)
  and by ring; a cloud without a ring field needs the sensor (its elevation table).

See :func:`glassrs._core.organize_cloud` and ``docs/io.md`` for every rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from .._core import Frame, elevation_table, organize_cloud
from ..errors import FormatError, InputError

__all__ = [
    "POINTFIELD_DTYPES",
    "VELODYNE_DTYPE",
    "PointField",
    "cloud_from_pointcloud2",
    "cloud_to_frame",
    "frame_from_pointcloud2",
    "frame_to_cloud",
    "frame_to_pointcloud2",
    "organize",
    "pointcloud2_dtype",
]

#: ``sensor_msgs/PointField`` datatype codes → numpy type (little-endian unless ``is_bigendian``).
POINTFIELD_DTYPES: dict[int, str] = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_CODE_OF_KIND = {v: k for k, v in POINTFIELD_DTYPES.items()}
#: The most beams of a spinning LiDAR (ring ids above it are refused unless ``rings=`` is given).
_MAX_BEAMS = 128

#: The Velodyne driver's point layout (x, y, z, padding, intensity, ring, padding, time; 32 bytes).
VELODYNE_DTYPE = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "ring", "time"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
        "offsets": [0, 4, 8, 16, 20, 24],
        "itemsize": 32,
    }
)


class PointField(NamedTuple):
    """One ``sensor_msgs/PointField``: name, byte offset, datatype code (1–8), count."""

    name: str
    offset: int
    datatype: int
    count: int = 1


def _get(msg: Any, name: str) -> Any:
    if isinstance(msg, Mapping):
        if name not in msg:
            raise InputError(f"PointCloud2 message: missing field {name!r}")
        return msg[name]
    try:
        return getattr(msg, name)
    except AttributeError:
        raise InputError(f"PointCloud2 message: missing field {name!r}") from None


def _as_field(f: Any) -> PointField:
    if isinstance(f, (tuple, list)):
        return PointField(*f)
    return PointField(
        str(_get(f, "name")), int(_get(f, "offset")), int(_get(f, "datatype")), int(_get(f, "count"))
    )


def pointcloud2_dtype(fields: Sequence[Any], point_step: int, is_bigendian: bool = False) -> np.dtype:
    """The numpy structured dtype of a PointCloud2 point (field offsets kept, ``itemsize = point_step``).

    ``fields`` are PointField messages or ``(name, offset, datatype, count)`` tuples.
    """
    names, formats, offsets = [], [], []
    order = ">" if is_bigendian else "<"
    if int(point_step) <= 0:
        raise InputError(f"point_step: expected a positive byte count, got {point_step}")
    for raw in fields:
        f = _as_field(raw)
        if f.datatype not in POINTFIELD_DTYPES:
            raise FormatError(
                f"PointField {f.name!r}: datatype {f.datatype} is not one of 1..8 (INT8..FLOAT64)"
            )
        if f.count < 1:
            if f.count == 0:
                continue  # a zero-count field holds nothing
            raise FormatError(f"PointField {f.name!r}: count {f.count} < 0")
        base = np.dtype(order + POINTFIELD_DTYPES[f.datatype])
        size = base.itemsize * f.count
        if f.offset < 0 or f.offset + size > point_step:
            raise FormatError(
                f"PointField {f.name!r}: bytes {f.offset}..{f.offset + size} "
                f"do not fit in point_step {point_step}"
            )
        if f.name in names:
            raise FormatError(f"PointField {f.name!r} appears twice")
        names.append(f.name)
        formats.append(base if f.count == 1 else (base, (f.count,)))
        offsets.append(f.offset)
    # overlapping fields are allowed (drivers alias "rgb" and "rgba", for example)
    try:
        return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(point_step)})
    except ValueError as e:
        raise FormatError(f"PointCloud2 fields: {e}") from None


def cloud_from_pointcloud2(msg: Any = None, **parts: Any) -> np.ndarray:
    """A zero-copy structured view (shape ``(height, width)``) of a PointCloud2's ``data``.

    ``msg`` is any object or mapping with ``height, width, fields, is_bigendian, point_step, row_step,
    data`` (a ROS or rosbags message, a dict); keyword arguments give or override those parts.
    """

    def part(name: str) -> Any:
        if name in parts:
            return parts[name]
        if msg is None:
            raise InputError(f"PointCloud2: {name}= is missing")
        return _get(msg, name)

    height, width = int(part("height")), int(part("width"))
    point_step, row_step = int(part("point_step")), int(part("row_step"))
    dtype = pointcloud2_dtype(list(part("fields")), point_step, bool(part("is_bigendian")))
    data = part("data")
    if isinstance(data, np.ndarray):
        # (a strided array is copied once: its bytes are not one buffer)
        buf = np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    else:
        try:
            buf = np.frombuffer(data, np.uint8)
        except (TypeError, ValueError) as e:
            raise FormatError(f"PointCloud2: data: expected bytes or a uint8 array ({e})") from None
    if height < 0 or width < 0:
        raise FormatError(f"PointCloud2: height {height} × width {width} must not be negative")
    if height * width == 0:
        return np.zeros((height, width), dtype)
    if row_step < width * point_step:
        raise FormatError(f"PointCloud2: row_step {row_step} < width {width} × point_step {point_step}")
    need = (height - 1) * row_step + width * point_step
    if buf.size < need:
        raise FormatError(
            f"PointCloud2: data holds {buf.size} bytes, {height} rows of row_step {row_step} need {need}"
        )
    return np.ndarray((height, width), dtype=dtype, buffer=buf, offset=0, strides=(row_step, point_step))


def _float_field(points: np.ndarray, name: str) -> np.ndarray:
    v = points[name]
    if v.dtype.kind != "f" or v.ndim != points.ndim:
        raise InputError(f"field {name!r}: expected FLOAT32 or FLOAT64 with count 1, got {v.dtype} {v.shape}")
    return v


def _numeric_field(points: np.ndarray, name: str, kinds: str) -> np.ndarray:
    v = points[name]
    if v.dtype.kind not in kinds or v.ndim != points.ndim:
        want = "an integer type" if kinds == "iu" else "a numeric type"
        raise InputError(f"field {name!r}: expected {want} with count 1, got {v.dtype} {v.shape}")
    return v


def organize(
    points: np.ndarray,
    *,
    sensor: str | None = None,
    rings: int | None = None,
    columns: int | None = None,
    resolution_deg: float = 0.2,
    returns: int = 1,
    timestamp: float = 0.0,
    field_names: Mapping[str, str] | None = None,
    elevation_table_deg: npt.ArrayLike | None = None,
) -> tuple[Frame, dict[str, Any]]:
    """Organise a structured point array into a Frame; returns ``(frame, report)``.

    ``points``: 1-D (unordered) or 2-D (organised: rows × columns) structured array with float fields
    x, y, z and optional intensity, ring (integer), time (seconds). ``field_names`` maps these names
    to the cloud's own (e.g. ``{"ring": "channel"}``). ``sensor`` ("VLP-16", "RS-16") gives the
    elevation table used for clouds without a ring field and for rings without points; ``rings``
    defaults to the table length, else to the row count of an organised cloud without a ring field,
    else to the smallest of 1, 2, 4, 8, 16, 32, 64, 128 above the largest ring id.
    ``report`` holds ring_of_row, reordered, placed, no_return, duplicates, unmatched.
    """
    if not isinstance(points, np.ndarray) or points.dtype.names is None:
        raise InputError(f"points: expected a numpy structured array, got {type(points).__name__}")
    if points.ndim not in (1, 2):
        raise InputError(f"points: expected a 1-D or 2-D structured array, got shape {points.shape}")
    names = {k: k for k in ("x", "y", "z", "intensity", "ring", "time")}
    names.update(field_names or {})
    present = set(points.dtype.names)
    for k in ("x", "y", "z"):
        if names[k] not in present:
            raise InputError(
                f"points: field {names[k]!r} is missing (fields: {', '.join(points.dtype.names)})"
            )
    table = None
    if elevation_table_deg is not None:
        table = np.asarray(elevation_table_deg, np.float32)
    elif sensor is not None and sensor.lower() != "auto":
        table = elevation_table(sensor)
    organised = points.ndim == 2 and points.shape[0] > 1
    flat = points.reshape(-1) if points.ndim == 2 else points
    ring = None
    if names["ring"] in present:
        ring = _numeric_field(flat, names["ring"], "iu")
    elif organised:
        ring = np.repeat(np.arange(points.shape[0], dtype=np.int64), points.shape[1])
    if rings is None:
        if table is not None:
            rings = len(table)
        elif organised and names["ring"] not in present:
            rings = points.shape[0]
        elif ring is not None and ring.size:
            # the next common beam count, so that a cloud missing its top rings keeps its shape
            top = int(ring.max()) + 1
            if top > _MAX_BEAMS:
                raise InputError(
                    f"ring: id {top - 1} at point {int(ring.argmax())}, expected ids below {_MAX_BEAMS} "
                    "(no spinning LiDAR has more beams); pass rings= to organise such a cloud anyway"
                )
            rings = next(c for c in (1, 2, 4, 8, 16, 32, 64, 128) if c >= top)
        elif organised:
            rings = points.shape[0]
        else:
            rings = 1
    column = None
    if organised:
        columns = points.shape[1]
        column = np.tile(np.arange(points.shape[1], dtype=np.int64), points.shape[0])
    intensity = _numeric_field(flat, names["intensity"], "iuf") if names["intensity"] in present else None
    time = _numeric_field(flat, names["time"], "iuf") if names["time"] in present else None
    return organize_cloud(
        _float_field(flat, names["x"]),
        _float_field(flat, names["y"]),
        _float_field(flat, names["z"]),
        rings=rings,
        intensity=intensity,
        ring=ring,
        time=time,
        column=column,
        columns=columns,
        resolution_deg=resolution_deg,
        elevation_table_deg=table,
        returns=returns,
        timestamp=timestamp,
    )


def cloud_to_frame(points: np.ndarray, **kw: Any) -> Frame:
    """:func:`organize` without the report."""
    return organize(points, **kw)[0]


def frame_from_pointcloud2(msg: Any, *, timestamp: float | None = None, **kw: Any) -> Frame:
    """A Frame from a PointCloud2 message (see :func:`cloud_from_pointcloud2`, :func:`organize`).

    The timestamp defaults to the message's ``header.stamp``.
    """
    pts = cloud_from_pointcloud2(msg)
    if timestamp is None:
        timestamp = _stamp(msg)
    if pts.shape[0] == 1:
        pts = pts[0]
    return organize(pts, timestamp=timestamp, **kw)[0]


def _stamp(msg: Any) -> float:
    try:
        st = msg["header"]["stamp"] if isinstance(msg, Mapping) else msg.header.stamp
    except (AttributeError, KeyError, TypeError):
        return 0.0
    sec = getattr(st, "sec", None)
    if sec is None:  # ROS 1 naming
        sec, nsec = getattr(st, "secs", 0), getattr(st, "nsecs", 0)
    else:
        nsec = getattr(st, "nanosec", 0)
    return float(sec) + float(nsec) * 1e-9


def frame_to_cloud(
    frame: Frame,
    *,
    dtype: npt.DTypeLike = VELODYNE_DTYPE,
    organized: bool = False,
    layers: Sequence[int] | None = None,
) -> np.ndarray:
    """Frame → structured array of ``dtype`` (default :data:`VELODYNE_DTYPE`).

    Fields of ``dtype`` that the frame has are filled (x, y, z, intensity, ring = row, i.e. elevation
    order, time = time_offset; also range, azimuth, elevation, return_type); others are zero.
    ``organized=False``: the points with a return, row-major per layer, shape (N,);
    ``organized=True``: shape (rings, columns) of layer 0, NaN where no return.
    """
    dt = np.dtype(dtype)
    if dt.names is None:
        raise InputError(f"dtype: expected a structured dtype, got {dt}")
    layers = list(range(frame.returns)) if layers is None else list(layers)
    rings, cols = frame.shape
    sources: dict[str, list[np.ndarray]] = {}
    for k in layers:
        lay = frame.layer(k)
        lay["ring"] = np.broadcast_to(np.arange(rings)[:, None], (rings, cols))
        lay["time"] = lay["time_offset"]
        lay["azimuth"] = np.broadcast_to(frame.azimuth_deg[None, :], (rings, cols))
        lay["elevation"] = np.broadcast_to(frame.elevation_deg[:, None], (rings, cols))
        for name, v in lay.items():
            sources.setdefault(name, []).append(v)
    if organized:
        out = np.zeros((rings, cols), dt)
        keep = None
    else:
        valid = np.concatenate([np.isfinite(r).reshape(-1) for r in sources["range"]])
        out = np.zeros(int(valid.sum()), dt)
        keep = valid
    for name in dt.names:
        if name not in sources:
            continue
        if organized:
            out[name] = sources[name][0]
        else:
            out[name] = np.concatenate([v.reshape(-1) for v in sources[name]])[keep]
    if organized:
        for name in ("x", "y", "z"):
            if name in dt.names and dt[name].kind == "f":
                out[name][~np.isfinite(sources["range"][0])] = np.nan
    return out


def frame_to_pointcloud2(
    frame: Frame, *, dtype: npt.DTypeLike = VELODYNE_DTYPE, organized: bool = False
) -> dict[str, Any]:
    """Frame → the parts of a PointCloud2 message as a dict: height, width, fields (PointField
    tuples), is_bigendian, point_step, row_step, data (bytes), is_dense."""
    pts = frame_to_cloud(frame, dtype=dtype, organized=organized)
    dt = pts.dtype
    fields = []
    for name in dt.names or ():
        sub, off = dt.fields[name][:2]  # type: ignore[index]
        base, count = (sub.base, int(math.prod(sub.shape))) if sub.shape else (sub, 1)
        code = _CODE_OF_KIND.get(base.kind + str(base.itemsize))
        if code is None:
            raise InputError(f"dtype field {name!r}: {base} has no PointField datatype")
        fields.append(PointField(name, int(off), code, count))
    big = any(dt[n].base.byteorder == ">" for n in dt.names or ())
    h, w = pts.shape if organized else (1, pts.shape[0])
    return {
        "height": int(h),
        "width": int(w),
        "fields": fields,
        "is_bigendian": big,
        "point_step": dt.itemsize,
        "row_step": dt.itemsize * int(w),
        "data": np.ascontiguousarray(pts).tobytes(),
        "is_dense": not organized,
    }
