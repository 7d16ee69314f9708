"""``glassrs detect SOURCE --out OUT.npz``: per-point glass labels, probabilities and corrected ranges
of every frame of a source (see glassrs.detect.NPZ_FIELDS)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError


def add_parser(sub: Any) -> None:
    from ..detect import NPZ_FIELDS, methods

    fields = "; ".join(f"{k}: {v}" for k, v in NPZ_FIELDS.items())
    p = sub.add_parser(
        "detect",
        help="detect glass in every frame of a source and write labels + corrected ranges to an npz",
        description="Detect glass in every frame of SOURCE and write OUT.npz with " + fields + ". "
        "Frames with fewer columns are padded with NaN / NONE to the largest column count.",
    )
    p.add_argument("source", help="a source glassrs.open reads (pcap, bag, udp://...), or an .npz of frames")
    reg = methods()
    p.add_argument(
        "--method",
        choices=sorted(reg),
        default="ring",
        help="detector (default: ring): " + "; ".join(f"{k}: {v['summary']}" for k, v in sorted(reg.items())),
    )
    p.add_argument(
        "--calibration", metavar="CONFIG", help="the method's config (JSON / TOML, as calibration writes it)"
    )
    p.add_argument("--poses", metavar="TUM_FILE", help="TUM trajectory: writes each frame's pose as 'poses'")
    p.add_argument("--out", required=True, metavar="OUT.npz", help="output file")
    p.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


def _frames(source: str) -> Any:
    import glassrs

    if source.endswith(".npz") and Path(source).exists():
        return _frames_from_npz(Path(source))
    opener = getattr(glassrs, "open", None)
    if opener is None:
        raise InputError(
            f"source: expected an .npz of frames (glassrs.open is not available), got {source!r}"
        )
    return opener(source)


def _frames_from_npz(path: Path) -> Any:
    """Frames from an npz with range (F, R, C), azimuth_deg (F, C) or (C,), elevation_deg (R,), and
    optional intensity (F, R, C) and timestamp_s (F,)."""
    import glassrs

    z = np.load(path)
    if "range" not in z and "range_m" not in z:
        raise InputError(f"source {path}: expected an array 'range' (F, R, C)")
    rng = z["range"] if "range" in z else z["range_m"]
    az = z["azimuth_deg"]
    for i in range(rng.shape[0]):
        yield glassrs.Frame(
            rng[i],
            az[i] if az.ndim == 2 else az,
            z["elevation_deg"],
            intensity=z["intensity"][i] if "intensity" in z else None,
            timestamp=float(z["timestamp_s"][i]) if "timestamp_s" in z else float(i),
        )


def run(args: argparse.Namespace) -> int:
    from ..detect import get, load_config, write_npz

    config = load_config(args.calibration, method=args.method) if args.calibration else None
    detector = get(args.method, config)
    poses_of: Any = None
    if args.poses:
        from ..maps import pose_at, read_tum

        times, traj = read_tum(args.poses)

        def poses_of(frames: list[Any]) -> list[Any]:
            return [pose_at(times, traj, float(f.timestamp)) for f in frames]

    dets = []
    t0 = time.perf_counter()
    batch: list[Any] = []

    def flush() -> None:
        dets.extend(detector.detect_many(batch, poses_of(batch) if poses_of else None))
        batch.clear()
        if not args.quiet:
            n = len(dets)
            print(
                f"\rglassrs detect: {n} frames, {n / (time.perf_counter() - t0):.1f} frames/s",
                end="",
                file=sys.stderr,
                flush=True,
            )

    for k, frame in enumerate(_frames(args.source)):
        if args.max_frames is not None and k >= args.max_frames:
            break
        batch.append(frame)
        if len(batch) == 32:
            flush()
    if batch:
        flush()
    if not args.quiet:
        print(file=sys.stderr)
    if not dets:
        raise InputError(f"source {args.source!r}: no frames")
    extra: dict[str, np.ndarray] = {}
    if args.poses:
        extra["poses"] = np.stack([d.pose for d in dets])
    extra.update(getattr(detector, "npz_extra", lambda _d: {})(dets))  # a method's own arrays
    arrays = write_npz(args.out, dets, **extra)
    if not args.quiet:
        share = float((arrays["labels"] == 3).sum()) / max(1, int((arrays["labels"] != 0).sum()))
        print(
            f"glassrs detect: wrote {args.out} ({len(dets)} frames, {100 * share:.2f} % of returns "
            f"through glass)",
            file=sys.stderr,
        )
    return 0
