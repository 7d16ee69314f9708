"""``glassrs demo``: the main job on a built-in simulated walk, with nothing to download.

A simulated VLP-16 walks through a glass office; its frames are encoded as real sensor packets,
decoded back and streamed through the fused pipeline (every cue, the glass map, the occupancy
grid), scored cue by cue against the simulator's ground truth, and written out: the detection
file, the glass-aware map and keepout mask, the glass map, a rerun recording (with the viz extra)
and pictures of the map before (raw points) and after (corrected points).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "demo",
        help="run the main job (glassrs stream) on a built-in simulated walk (no data needed)",
        description="Simulate a VLP-16 walking through a built-in glass scene, encode the frames as sensor "
        "packets, decode them and stream them through the fused glass pipeline; print the cue-by-cue "
        "scores against the ground truth and the latency, and write the outputs of glassrs stream plus "
        "pictures of the map before and after the glass correction.",
    )
    p.add_argument("--scene", default="office_glass_wall", help="built-in scene (see: glassrs sim --list)")
    p.add_argument("--frames", type=int, default=40, help="frames to simulate (default 40 = 4 s at 10 Hz)")
    p.add_argument("--seed", type=int, default=1000, help="random seed of the simulation (default 1000)")
    p.add_argument(
        "--out", type=Path, default=Path("glassrs-demo"), help="output folder (default ./glassrs-demo)"
    )
    p.add_argument("--no-rerun", action="store_true", help="do not write the rerun recording")
    p.set_defaults(func=run)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import importlib.util

    import numpy as np

    from ..maps import grid_from_frames
    from ..outputs import map_picture
    from . import stream

    if args.frames < 1:
        raise InputError(f"--frames: expected ≥ 1, got {args.frames}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    rerun = None
    if not args.no_rerun and importlib.util.find_spec("rerun") is not None:
        rerun = str(out / "demo.rrd")
    _say(
        f"glassrs demo: a VLP-16 walking through '{args.scene}' ({args.frames} frames, seed {args.seed}), "
        "through sensor packets, into glassrs stream"
    )
    ns = argparse.Namespace(
        source=f"sim:{args.scene}",
        poses=None,
        odometry=False,
        out=out,
        rerun=rerun,
        realtime=False,
        cues=None,
        max_frames=None,
        frames=args.frames,
        seed=args.seed,
        sensor="VLP-16",
        topic=None,
        clouds=False,
        quiet=True,
    )
    stream.run(ns)

    # the map a glass-blind pipeline would build from the same capture: beams through glass clear
    # the pane's cells
    import glassrs

    from ..maps import load_map

    frames = list(glassrs.open(str(out / "capture.pcap")))
    poses = list(np.load(out / "truth.npz")["poses"])
    after = load_map(out / "map.yaml")
    x0, y0, _ = after.origin
    h, w = after.data.shape
    bounds = (x0, y0, x0 + w * after.resolution, y0 + h * after.resolution)
    z0 = float(poses[0][2, 3])
    before = grid_from_frames(
        frames, poses, resolution=after.resolution, z_band=(z0 - 0.3, z0 + 0.3), bounds=bounds
    )
    occ = np.asarray(before.occupancy())
    map_picture(occ, None, out / "map_before.png")
    map_picture(after.data, None, out / "map_after.png")
    _say(
        f"pictures: {out}/map_before.png (raw points), {out}/map_after.png (corrected), {out}/map.png (glass)"
    )
    if rerun:
        _say(f"rerun recording: {rerun} (open it with: rerun {rerun})")
    return 0
