"""``sensor_msgs/LaserScan`` ⇄ one-ring Frame.

A scan of ``n`` beams becomes a frame of 1 ring × ``n`` columns, elevation 0°. Column ``i`` has
azimuth ``angle_min + i·angle_increment`` (degrees, wrapped to [0°, 360°)), time offset
``i·time_increment`` and the beam's range when it is a valid return, else NaN.

REP 117 and the scan's limits decide validity: a finite range in ``[range_min, range_max]`` is a
return; ``+Inf`` or a finite range above ``range_max`` is "no return"; ``-Inf`` or a finite range below
``range_min`` is "too close"; ``NaN`` is "invalid". The frame holds NaN for all three (its one
convention for "no return"); :func:`beam_status` keeps the distinction, and :func:`frame_to_laserscan`
writes ``+Inf`` (no return) unless it is given those statuses back.

Without intensities (an empty ``intensities`` array, as many drivers publish) the frame's intensity
is 0 everywhere; :func:`frame_to_laserscan` then writes no intensities unless asked.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .._core import Frame
from ..errors import InputError

__all__ = [
    "VALID",
    "NO_RETURN",
    "TOO_CLOSE",
    "INVALID",
    "LaserScan",
    "beam_status",
    "frame_from_laserscan",
    "frame_to_laserscan",
]

#: Beam status codes of :func:`beam_status`.
VALID, NO_RETURN, TOO_CLOSE, INVALID = 0, 1, 2, 3


@dataclass
class LaserScan:
    """The fields of ``sensor_msgs/LaserScan`` (angles in rad, ranges in m, times in s)."""

    angle_min: float
    angle_max: float
    angle_increment: float
    time_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    intensities: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    stamp: float = 0.0


def _get(msg: Any, name: str, default: Any = None) -> Any:
    if isinstance(msg, Mapping):
        v = msg.get(name, default)
    else:
        v = getattr(msg, name, default)
    if v is None:
        raise InputError(f"LaserScan: field {name!r} is missing")
    return v


def _stamp(msg: Any) -> float:
    if isinstance(msg, LaserScan):
        return msg.stamp
    from .pointcloud import _stamp as stamp

    return stamp(msg)


def beam_status(ranges: npt.ArrayLike, range_min: float, range_max: float) -> np.ndarray:
    """REP 117 status of each beam: :data:`VALID`, :data:`NO_RETURN` (+Inf or > range_max),
    :data:`TOO_CLOSE` (−Inf or < range_min) or :data:`INVALID` (NaN), as uint8."""
    r = np.asarray(ranges, np.float32)
    st = np.full(r.shape, VALID, np.uint8)
    with np.errstate(invalid="ignore"):
        st[(r > range_max) | (r == np.inf)] = NO_RETURN
        st[(r < range_min) | (r == -np.inf)] = TOO_CLOSE
    st[np.isnan(r)] = INVALID
    return st


def frame_from_laserscan(msg: Any, *, timestamp: float | None = None) -> Frame:
    """A 1-ring Frame from a LaserScan (a ROS / rosbags message, a :class:`LaserScan`, or a mapping
    with the same fields). The timestamp defaults to ``header.stamp`` (or ``stamp``)."""
    ranges = np.asarray(_get(msg, "ranges"))
    if ranges.ndim != 1 or ranges.dtype.kind not in "fiu":
        raise InputError(f"LaserScan ranges: expected a 1-D numeric array, got {ranges.dtype} {ranges.shape}")
    ranges = ranges.astype(np.float32, copy=False)
    n = ranges.size
    a0, inc = float(_get(msg, "angle_min")), float(_get(msg, "angle_increment"))
    rmin, rmax = float(_get(msg, "range_min")), float(_get(msg, "range_max"))
    dt = float(_get(msg, "time_increment", 0.0))
    for name, v in (("angle_min", a0), ("angle_increment", inc), ("time_increment", dt)):
        if not math.isfinite(v):
            raise InputError(f"LaserScan {name}: expected a finite number, got {v}")
    if math.isnan(rmin) or math.isnan(rmax) or rmin > rmax:
        raise InputError(
            f"LaserScan range_min, range_max: expected range_min ≤ range_max, got {rmin}, {rmax}"
        )
    inten = np.asarray(_get(msg, "intensities", np.zeros(0, np.float32)), np.float32)
    if inten.size not in (0, n):
        raise InputError(f"LaserScan intensities: expected 0 or {n} values (one per range), got {inten.size}")
    valid = beam_status(ranges, rmin, rmax) == VALID
    r = np.where(valid, ranges, np.float32(np.nan)).reshape(1, n)
    az = np.mod(np.degrees(a0 + inc * np.arange(n, dtype=np.float64)), 360.0)
    az[az >= 360.0] = 0.0
    if timestamp is None:
        timestamp = _stamp(msg)
    return Frame(
        r,
        az,
        [0.0],
        intensity=(inten if inten.size else np.zeros(n, np.float32)).reshape(1, n),
        time_offset=(dt * np.arange(n, dtype=np.float64)).reshape(1, n),
        timestamp=timestamp,
    )


def frame_to_laserscan(
    frame: Frame,
    *,
    range_min: float = 0.0,
    range_max: float | None = None,
    scan_time: float = 0.0,
    status: npt.ArrayLike | None = None,
    intensities: bool | None = None,
    ring: int = 0,
) -> LaserScan:
    """A :class:`LaserScan` from one ring of a frame (the only ring of a scan frame).

    The columns must be evenly spaced in azimuth. Beams without a return get ``+Inf`` (REP 117 "no
    return"), or ``-Inf`` / ``NaN`` where ``status`` (from :func:`beam_status`) says too close /
    invalid. ``range_max`` defaults to the largest range; ``intensities=None`` writes them when any
    is non-zero. The angles are rebuilt from the float32 azimuths (about 1e-7 rad from the source).
    """
    if not 0 <= ring < frame.rings:
        raise InputError(f"ring: expected 0..{frame.rings - 1}, got {ring}")
    n = frame.columns
    r = np.array(frame.range[ring], np.float32)
    az = np.unwrap(np.radians(frame.azimuth_deg.astype(np.float64)))
    if n >= 2:
        d = np.diff(az)
        inc = float((az[-1] - az[0]) / (n - 1))
        if np.max(np.abs(d - inc)) > 1e-5:
            raise InputError(
                "frame: expected evenly spaced column azimuths (LaserScan has one angle_increment)"
            )
    else:
        inc = 0.0
    a0 = float(az[0]) if n else 0.0
    if a0 > math.pi:
        a0 -= 2 * math.pi
    missing = ~np.isfinite(r)
    out = r.copy()
    out[missing] = np.inf
    if status is not None:
        st = np.asarray(status)
        if st.shape != (n,):
            raise InputError(f"status: expected {n} codes, got shape {st.shape}")
        out[missing & (st == TOO_CLOSE)] = -np.inf
        out[missing & (st == INVALID)] = np.nan
    finite = r[~missing]
    if range_max is None:
        range_max = float(finite.max()) if finite.size else 0.0
    inten = np.array(frame.intensity[ring], np.float32)
    if intensities is None:
        intensities = bool(np.any(inten != 0))
    t = frame.time_offset[ring].astype(np.float64)
    dt = float((t[-1] - t[0]) / (n - 1)) if n >= 2 else 0.0
    return LaserScan(
        angle_min=a0,
        angle_max=a0 + inc * (n - 1) if n else a0,
        angle_increment=inc,
        time_increment=dt,
        scan_time=scan_time,
        range_min=range_min,
        range_max=range_max,
        ranges=out,
        intensities=inten if intensities else np.zeros(0, np.float32),
        stamp=frame.timestamp,
    )
