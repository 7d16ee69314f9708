"""``glassrs info SOURCE``: what a capture, bag or live stream holds, frame by frame."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ..errors import SourceError
from . import _common

DESCRIPTION = """\
Summarise a LiDAR or laser-scanner source: how many frames (one sensor rotation, or one LaserScan),
their rate, points per frame, the spread of ranges and intensities, partial frames (the first and
last rotation of a capture are usually incomplete) and packets the decoder skipped.

SOURCE is a pcap/pcapng capture, a ROS 1 bag (.bag), a ROS 2 bag (its folder, or the .db3 / .mcap
file) with a VelodyneScan, PointCloud2 or LaserScan topic, or udp://HOST:PORT for a live sensor
(stop it with Ctrl-C, or give --frames / --idle).
"""

EPILOG = """\
examples:
  glassrs info capture.pcap
  glassrs info run_2024-05-01/ --topic /velodyne_packets
  glassrs info udp://0.0.0.0:2368 --frames 50
  glassrs info capture.pcap --sensor-calibration VLP16db.yaml
"""

PERCENTILES = (1, 5, 50, 95, 99)
_SAMPLE_PER_FRAME = 4096


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "info",
        help="summarise a capture, bag or live stream (frames, rate, points, ranges)",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "source", metavar="SOURCE", help="pcap/pcapng file, ROS bag (file or folder) or udp://HOST:PORT"
    )
    _common.add_source_options(p)
    _common.add_frames_option(p)
    _common.add_progress_option(p)
    p.set_defaults(func=run)


def _pct(v: np.ndarray) -> str:
    if v.size == 0:
        return "n/a"
    q = np.percentile(v, PERCENTILES)
    return "  ".join(f"p{p}={x:.3g}" for p, x in zip(PERCENTILES, q, strict=True))


def _expected_frames(args: argparse.Namespace) -> int | None:
    """Message count of the bag topic (LaserScan / PointCloud2: one frame each)."""
    try:
        from ..io import bag, source_kind

        if source_kind(args.source) not in ("rosbag1", "rosbag2"):
            return None
        topics = bag.bag_topics(bag_path(args.source))
        ok = {t: v for t, v in topics.items() if v[0] in bag.SUPPORTED_TYPES}
        t = args.topic or (next(iter(ok)) if len(ok) == 1 else None)
        if t in ok and ok[t][0] != "velodyne_msgs/msg/VelodyneScan":
            return int(ok[t][1])
    except Exception:
        return None
    return None


def bag_path(source: str) -> Any:
    from pathlib import Path

    from ..io import _single_bag_inside

    return _single_bag_inside(Path(source))


def _rotation(f: Any) -> tuple[float, float]:
    """(degrees swept, seconds) of a frame's columns, from the azimuths and the per-point times of
    its packets; (0, 0) when the source has no point times (LaserScan, clouds without a time field)."""
    if f.columns < 2:
        return 0.0, 0.0
    t = np.asarray(f.time_offset, np.float64)
    if not np.isfinite(t).any():
        return 0.0, 0.0
    col_t = np.nanmin(np.where(np.isfinite(t), t, np.inf), axis=0)
    ok = np.isfinite(col_t)
    if ok.sum() < 2:
        return 0.0, 0.0
    az = np.unwrap(np.deg2rad(np.asarray(f.azimuth_deg, np.float64)[ok]))
    ct = col_t[ok]
    dur = float(ct.max() - ct.min())
    return (float(np.rad2deg(abs(az[-1] - az[0]))), dur) if dur > 0 else (0.0, 0.0)


def run(args: argparse.Namespace) -> int:
    it = _common.open_source(args)
    on = _common.progress_enabled(args)
    # (the bag's message count, read only when a bar is shown)
    total = _expected_frames(args) if on or (on is None and sys.stderr.isatty()) else None
    stamps: list[float] = []
    points: list[int] = []
    ranges: list[np.ndarray] = []
    intens: list[np.ndarray] = []
    partial = 0
    rings: set[int] = set()
    columns: list[int] = []
    returns = 1
    swept = spun = 0.0
    rng = np.random.default_rng(0)
    n = 0
    try:
        for f in _common.progress(it, args, desc="info", total=total):
            n += 1
            stamps.append(f.timestamp)
            points.append(f.valid_points)
            partial += bool(f.partial)
            rings.add(f.rings)
            columns.append(f.columns)
            returns = max(returns, f.returns)
            deg, sec = _rotation(f)
            swept, spun = swept + deg, spun + sec
            r = f.range
            ok = np.isfinite(r)
            rv, iv = r[ok], f.intensity[ok]
            if rv.size > _SAMPLE_PER_FRAME:  # a bounded sample keeps memory constant on long captures
                pick = rng.choice(rv.size, _SAMPLE_PER_FRAME, replace=False)
                rv, iv = rv[pick], iv[pick]
            ranges.append(rv)
            intens.append(iv)
            if args.frames is not None and n >= args.frames:
                break
    except KeyboardInterrupt:
        pass
    out = sys.stdout
    print(f"source           {args.source}", file=out)
    print(f"frames           {n}" + (f" ({partial} partial)" if n else ""), file=out)
    if n == 0:
        raise SourceError(_common.why_no_frames(args.source, it))
    st = np.asarray(stamps)
    if spun > 0:
        rate = f"{swept / 360.0 / spun:.2f} Hz  (rotation rate, from the beams' azimuths and times)"
    else:
        dt = np.diff(st)
        dt = dt[dt > 0]
        rate = f"{1.0 / np.median(dt):.2f} Hz  (median frame interval)" if dt.size else "n/a"
    print(f"rate             {rate}; span {st[-1] - st[0]:.3f} s", file=out)
    ring_s = "/".join(map(str, sorted(rings)))
    cols = f"{min(columns)}" if min(columns) == max(columns) else f"{min(columns)}–{max(columns)}"
    shape = f"{ring_s} ring{'s' if rings != {1} else ''} × {cols} columns"
    print(f"layout           {shape}" + (f", {returns} returns" if returns > 1 else ""), file=out)
    p = np.asarray(points)
    print(f"points/frame     min {p.min()}  median {np.median(p):.0f}  max {p.max()}", file=out)
    r_all = np.concatenate(ranges)
    i_all = np.concatenate(intens)
    print(f"range (m)        {_pct(r_all)}", file=out)
    if i_all.size and not np.any(i_all):
        print("intensity        all 0 (the source carries no intensities)", file=out)
    else:
        print(f"intensity        {_pct(i_all)}", file=out)
    stats = getattr(it, "stats", None)
    if isinstance(stats, dict):
        skip_keys = ("wrong_size", "bad_packets", "truncated", "non_udp")
        skipped = {k: int(stats[k]) for k in skip_keys if stats.get(k)}
        detail = ", ".join(f"{k} {v}" for k, v in skipped.items())
        print(f"skipped packets  {sum(skipped.values())}" + (f"  ({detail})" if detail else ""), file=out)
        if "packets" in stats:
            print(f"data packets     {stats['packets']}", file=out)
        if stats.get("other_port"):
            n_other = stats["other_port"]
            print(f"other ports      {n_other} packets (e.g. position packets, not decoded)", file=out)
        if stats.get("bad_messages"):
            first = getattr(it, "first_error", None)
            print(f"bad messages     {stats['bad_messages']} skipped (first: {first})", file=out)
        if stats.get("dropped"):
            print(f"dropped          {stats['dropped']} datagrams (the reader fell behind)", file=out)
    return 0
