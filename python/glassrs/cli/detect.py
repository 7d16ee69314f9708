"""``glassrs detect SOURCE --out OUT.npz``: per-point glass labels, probabilities and corrected ranges
of every frame of a source (see glassrs.detect.NPZ_FIELDS)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError
from . import _common

EPILOG = """\
examples:
  glassrs detect capture.pcap --out labels.npz
  glassrs detect run_2024-05-01/ --topic /velodyne_packets --method structure --poses run.tum --out l.npz
  glassrs detect udp://0.0.0.0:2368 --out live.npz        (Ctrl-C stops it; what was detected is kept)
"""


def add_parser(sub: Any) -> None:
    from ..detect import NPZ_FIELDS, methods

    fields = "; ".join(f"{k}: {v}" for k, v in NPZ_FIELDS.items())
    p = sub.add_parser(
        "detect",
        help="detect glass in every frame of a source and write labels + corrected ranges to an npz",
        description="Detect glass in every frame of SOURCE and write OUT.npz with " + fields + ". "
        "Frames with fewer columns are padded with NaN / NONE to the largest column count.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "source", help="pcap/pcapng capture, ROS bag (file or folder), udp://HOST:PORT, or an .npz of frames"
    )
    reg = methods()
    p.add_argument(
        "--method",
        choices=sorted(reg),
        default="ring",
        help="detector (default: ring): " + "; ".join(f"{k}: {v['summary']}" for k, v in sorted(reg.items())),
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="the method's parameters (JSON / TOML, as glassrs.detect.save_config writes)",
    )
    p.add_argument("--poses", metavar="TUM_FILE", help="TUM trajectory: writes each frame's pose as 'poses'")
    _common.add_pose_offset_option(p)
    p.add_argument("--out", metavar="OUT.npz", help="output file (.npz is appended if missing)")
    p.add_argument(
        "--bag",
        metavar="DIR",
        help="also write a ROS 2 bag (a new folder): the labelled corrected clouds as "
        "sensor_msgs/PointCloud2 on /glassrs/cloud, and the poses on /glassrs/pose and /tf",
    )
    p.add_argument(
        "--bag-storage", choices=("mcap", "sqlite3"), default="mcap", help="the bag's storage (default mcap)"
    )
    _common.add_frames_option(p)
    _common.add_source_options(p)
    _common.add_progress_option(p)
    p.set_defaults(func=run)


def _frames(args: argparse.Namespace) -> Any:
    if args.source.endswith(".npz") and Path(args.source).is_file():
        return _frames_from_npz(Path(args.source))
    return _common.open_source(args)


_NPZ_KEYS = "range (F, R, C), azimuth_deg (F, C) or (C,), elevation_deg (R,)"


def _frames_from_npz(path: Path) -> Iterator[Any]:
    """Frames from an npz with range (F, R, C), azimuth_deg (F, C) or (C,), elevation_deg (R,), and
    optional intensity (F, R, C) and timestamp_s (F,)."""
    import zipfile

    import glassrs

    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, OSError, zipfile.BadZipFile) as e:
        raise FormatError(f"source {path}: not an npz archive of arrays ({e})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise FormatError(f"source {path}: a single .npy array, expected an npz archive with {_NPZ_KEYS}")
    with z:
        rng_key = "range" if "range" in z else "range_m"
        missing = [k for k in (rng_key, "azimuth_deg", "elevation_deg") if k not in z]
        if missing:
            raise InputError(
                f"source {path}: missing {', '.join(missing)}; expected {_NPZ_KEYS} "
                f"(has {', '.join(sorted(z.files)) or 'nothing'})"
            )
        rng, az, el = z[rng_key], z["azimuth_deg"], z["elevation_deg"]
        inten = z["intensity"] if "intensity" in z else None
        stamps = z["timestamp_s"] if "timestamp_s" in z else None
    if rng.ndim != 3:
        raise InputError(f"source {path}: {rng_key} has shape {rng.shape}, expected (frames, rings, columns)")
    if az.ndim not in (1, 2):
        raise InputError(
            f"source {path}: azimuth_deg has shape {az.shape}, expected (columns,) or (frames, columns)"
        )
    for name, a in (("intensity", inten), ("timestamp_s", stamps)):
        if a is not None and len(a) != rng.shape[0]:
            raise InputError(f"source {path}: {name} has {len(a)} frames, {rng_key} {rng.shape[0]}")
    if az.ndim == 2 and az.shape[0] != rng.shape[0]:
        raise InputError(f"source {path}: azimuth_deg has {az.shape[0]} frames, {rng_key} {rng.shape[0]}")
    for i in range(rng.shape[0]):
        yield glassrs.Frame(
            rng[i],
            az[i] if az.ndim == 2 else az,
            el,
            intensity=None if inten is None else inten[i],
            timestamp=float(stamps[i]) if stamps is not None else float(i),
        )


def run(args: argparse.Namespace) -> int:
    from ..detect import get, load_config, write_npz
    from ..io import source_kind

    if args.out is None and args.bag is None:
        raise InputError("--out / --bag: expected at least one output")
    # the outputs are checked before any work
    out = _common.output_file(args.out, ".npz") if args.out is not None else None
    bag = _common.new_output_dir(args.bag, "--bag") if args.bag is not None else None
    config = load_config(args.config, method=args.method) if args.config else None
    detector = get(args.method, config)
    lookup: Any = None
    if args.poses:
        from ..trajectory import TumPoses

        lookup = TumPoses(args.poses, offset_s=args.pose_offset)
    live = args.source.startswith("udp:") and source_kind(args.source) == "udp"
    source = _frames(args)
    dets: list[Any] = []
    batch: list[Any] = []

    writer: Any = None
    if bag is not None:
        from ..io.bag_writer import RosbagWriter

        writer = RosbagWriter(bag, storage=args.bag_storage).open()

    def flush() -> None:
        poses = [lookup(float(f.timestamp)) for f in batch] if lookup else None
        got = detector.detect_many(batch, poses)
        if writer is not None:
            for d, f in zip(got, batch, strict=True):
                writer.write(d, frame=f)
        dets.extend(got)
        batch.clear()

    interrupted = False
    try:
        for frame in _common.progress(_common.ExplainedFrames(args.source, source), args, desc="detect"):
            batch.append(frame)
            if len(batch) == 32:
                flush()
            if args.frames is not None and len(dets) + len(batch) >= args.frames:
                break
        if batch:
            flush()
    except KeyboardInterrupt:
        interrupted = True
        if batch:
            flush()
    finally:
        if writer is not None:
            writer.close()
    if not dets:
        if interrupted:
            raise KeyboardInterrupt
        raise InputError(f"source {args.source!r}: no frames")
    extra: dict[str, np.ndarray] = {}
    if args.poses:
        extra["poses"] = np.stack([d.pose for d in dets])
    extra.update(getattr(detector, "npz_extra", lambda _d: {})(dets))  # a method's own arrays
    written = [str(p) for p in (out, bag) if p is not None]
    if out is not None:
        write_npz(out, dets, **extra)
    if not args.quiet:
        through = sum(int((np.asarray(d.labels) == 3).sum()) for d in dets)
        share = through / max(1, sum(int((np.asarray(d.labels) != 0).sum()) for d in dets))
        print(
            f"glassrs detect: {'interrupted: ' if interrupted else ''}wrote {' and '.join(written)} "
            f"({len(dets)} frames{' detected so far' if interrupted else ''}, {100 * share:.2f} % of "
            "returns through glass)",
            file=sys.stderr,
        )
    # a live stream ends with Ctrl-C; a file cut short by it is an interrupted run (130)
    return 130 if interrupted and not live else 0
