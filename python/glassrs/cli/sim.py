"""``glassrs sim``: list the built-in scenes, or simulate a scene and write a capture and its
ground truth."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="simulate a glass scene: a pcap capture and its ground truth",
        description="Simulate LiDAR frames of a built-in scene or a scene file (.toml / .json) "
        "with per-point ground truth. --list prints the built-in scenes.",
    )
    p.add_argument("scene", nargs="?", help="built-in scene name or scene file")
    p.add_argument("--list", action="store_true", help="print the built-in scenes, one per line")
    p.add_argument("--out", type=Path, help="write the frames as a pcap of sensor packets")
    p.add_argument("--truth", type=Path, help="write the ground truth as .npz")
    p.add_argument("--frames", type=int, default=10, help="frames to simulate (default 10)")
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
        raise InputError("--out / --truth: expected at least one output")
    if args.frames < 1:
        raise InputError(f"--frames: expected ≥ 1, got {args.frames}")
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
    if args.truth is not None:
        truth.save_npz(args.truth)
    if args.out is not None:
        _write_capture(args.out, frames, args.sensor)
    n = sum(f.valid_points for f in frames)
    print(
        f"{scene.name}: {len(frames)} {args.sensor} frames, {n} points"
        + (f", capture {args.out}" if args.out else "")
        + (f", truth {args.truth}" if args.truth else ""),
        file=sys.stderr,
    )
    return 0


def _write_capture(path: Path, frames: list, sensor: str) -> None:
    from ..sensors import write_pcap

    write_pcap(path, frames, sensor)
