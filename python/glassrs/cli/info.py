"""``glassrs info SOURCE``: what a capture, bag or live stream holds, frame by frame."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, TextIO

import numpy as np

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
  glassrs info capture.pcap --calibration VLP16db.yaml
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
    p.add_argument("--sensor", default="auto", help="VLP-16, RS-16 or auto (default: auto, from the data)")
    p.add_argument("--topic", default=None, help="bag topic to read (needed only when a bag has several)")
    p.add_argument("--port", type=int, default=None, help="UDP port of the data packets inside a pcap")
    p.add_argument(
        "--calibration",
        default=None,
        metavar="FILE",
        help="VLP-16 calibration: ROS velodyne_pointcloud YAML or VeloView XML (default: factory table)",
    )
    p.add_argument("--frames", type=int, default=None, metavar="N", help="stop after N frames")
    p.add_argument(
        "--idle", type=float, default=None, metavar="S", help="live UDP: stop after S seconds without data"
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress line on stderr (default: only when stderr is a terminal)",
    )
    p.set_defaults(func=run)


class _Progress:
    """A one-line, dependency-free progress display on a stream, redrawn at most 10 times a second."""

    def __init__(self, stream: TextIO, total: int | None) -> None:
        self.stream, self.total, self.t0, self.last = stream, total, time.monotonic(), 0.0

    def update(self, n: int, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < 0.1:
            return
        self.last = now
        el = now - self.t0
        if self.total:
            frac = min(1.0, n / self.total)
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            msg = f"\r[{bar}] {100 * frac:5.1f}%  {n} frames  {el:6.1f} s"
        else:
            msg = f"\r{n} frames  {el:6.1f} s"
        self.stream.write(msg)
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\r\033[K")
        self.stream.flush()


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


def run(args: argparse.Namespace) -> int:
    from ..io import open as open_source

    kw: dict[str, Any] = {}
    if str(args.source).startswith("udp://"):
        kw["idle_timeout"] = args.idle
        kw["max_frames"] = args.frames
    if args.calibration is not None:
        from ..sensors import load_calibration

        kw["calibration"] = load_calibration(args.calibration)
    it = open_source(args.source, sensor=args.sensor, topic=args.topic, port=args.port, **kw)
    show = sys.stderr.isatty() if args.progress is None else args.progress
    prog = _Progress(sys.stderr, _expected_frames(args) if show else None) if show else None
    stamps: list[float] = []
    points: list[int] = []
    ranges: list[np.ndarray] = []
    intens: list[np.ndarray] = []
    partial = 0
    rings: set[int] = set()
    columns: list[int] = []
    returns = 1
    rng = np.random.default_rng(0)
    n = 0
    try:
        for f in it:
            n += 1
            stamps.append(f.timestamp)
            points.append(f.valid_points)
            partial += bool(f.partial)
            rings.add(f.rings)
            columns.append(f.columns)
            returns = max(returns, f.returns)
            r = f.range
            ok = np.isfinite(r)
            rv, iv = r[ok], f.intensity[ok]
            if rv.size > _SAMPLE_PER_FRAME:  # a bounded sample keeps memory constant on long captures
                pick = rng.choice(rv.size, _SAMPLE_PER_FRAME, replace=False)
                rv, iv = rv[pick], iv[pick]
            ranges.append(rv)
            intens.append(iv)
            if prog:
                prog.update(n)
            if args.frames is not None and n >= args.frames:
                break
    except KeyboardInterrupt:
        pass
    finally:
        if prog:
            prog.close()
    out = sys.stdout
    print(f"source           {args.source}", file=out)
    print(f"frames           {n}" + (f" ({partial} partial)" if n else ""), file=out)
    if n == 0:
        return 0
    st = np.asarray(stamps)
    dt = np.diff(st)
    dt = dt[dt > 0]
    rate = f"{1.0 / np.median(dt):.2f} Hz" if dt.size else "n/a"
    print(f"rate             {rate}  (median frame interval; span {st[-1] - st[0]:.3f} s)", file=out)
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
    return 0
