"""``glassrs sim``: list the built-in scenes, or simulate a scene and write a capture and its
ground truth."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from . import _common


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="simulate a glass scene: a pcap capture and its ground truth",
        description="Simulate LiDAR frames of a built-in scene or a scene file (.toml / .json) "
        "with per-point ground truth. --list prints the built-in scenes. Without --out / --truth, "
        "writes SCENE.pcap and SCENE.truth.npz in the current folder.",
    )
    p.add_argument("scene", nargs="?", help="built-in scene name or scene file")
    p.add_argument("--list", action="store_true", help="print the built-in scenes, one per line")
    p.add_argument("--out", type=Path, help="write the frames as a pcap of sensor packets")
    p.add_argument("--truth", type=Path, help="write the ground truth as .npz")
    _common.add_frames_option(p, default=10, what=" (the frames simulated)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--sensor", default="VLP-16", choices=["VLP-16", "RS-16"], help="sensor model")
    p.add_argument(
        "--return-mode", default="strongest", choices=["strongest", "last", "dual"], help="echoes reported"
    )
    p.add_argument("--trajectory", type=Path, help="TUM file of sensor poses")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import sim

    if args.list:
        for name in sim.list_scenes():
            print(name)
        return 0
    if not args.scene:
        raise InputError("scene: expected a built-in scene name or a scene file (see glassrs sim --list)")
    if args.out is None and args.truth is None:
        stem = Path(args.scene).stem if Path(args.scene).suffix else args.scene
        args.out, args.truth = Path(f"{stem}.pcap"), Path(f"{stem}.truth.npz")
    # checked before the work
    out = _common.output_file(args.out, ".pcap") if args.out is not None else None
    truth_path = _common.output_file(args.truth, ".npz", "--truth") if args.truth is not None else None
    scene = sim.scene(args.scene)
    poses = timestamps = None
    if args.trajectory is not None:
        timestamps, poses = sim.read_tum(args.trajectory)
        if len(poses) == 0:
            raise InputError(f"--trajectory: {args.trajectory} holds no pose")
        poses, timestamps = poses[: args.frames], timestamps[: args.frames]
    frames, truth = scene.simulate(
        args.sensor,
        poses=poses,
        frames=None if poses is not None else args.frames,
        seed=args.seed,
        timestamps=timestamps,
        return_mode=args.return_mode,
    )
    if truth_path is not None:
        truth.save_npz(truth_path)
    if out is not None:
        _write_capture(out, frames, args.sensor)
    n = sum(f.valid_points for f in frames)
    print(
        f"{scene.name}: {len(frames)} {args.sensor} frames, {n} points"
        + (f", capture {out}" if out else "")
        + (f", truth {truth_path}" if truth_path else ""),
        file=sys.stderr,
    )
    return 0


def _write_capture(path: Path, frames: list, sensor: str) -> None:
    from ..sensors import write_pcap

    write_pcap(path, frames, sensor)
