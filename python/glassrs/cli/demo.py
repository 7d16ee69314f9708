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

from . import _common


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
    p.add_argument(
        "--frames",
        type=_common.positive_int,
        default=40,
        help="frames to simulate (default 40 = 4 s at 10 Hz)",
    )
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

    from ..outputs import map_picture, write_png
    from . import stream

    out: Path = _common.output_dir(args.out)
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
        frames=args.frames,
        seed=args.seed,
        sensor="VLP-16",
        topic=None,
        port=None,
        sensor_calibration=None,
        idle=None,
        pose_offset=0.0,
        clouds=None,
        bag=None,
        progress=None,
        quiet=False,
        config=None,
    )
    stream.run(ns)

    # the map a glass-blind pipeline builds from the same capture (the same grid, fed the raw points:
    # the dual-return cue alone sees nothing in a single-return capture): beams through glass clear
    # the pane's cells
    import glassrs

    from ..maps import load_map
    from ..pipeline import Pipeline
    from ..pipeline import run as run_pipeline

    frames = glassrs.open(str(out / "capture.pcap"))
    poses = list(np.load(out / "truth.npz")["poses"])
    blind = Pipeline(["dual"], glass_map=False)
    it = iter(poses)
    run_pipeline(blind, frames, poses=lambda f: next(it), progress=False)
    after = load_map(out / "map.yaml")
    occ = blind.occupancy().data
    x0, y0, _ = after.origin
    h, w = after.data.shape
    # the pictures: the area around the walk (its extent plus 8 m), before | after
    xy = np.asarray([p[:2, 3] for p in poses])
    lo = np.floor((xy.min(0) - 8.0 - (x0, y0)) / after.resolution).astype(int).clip(0)
    hi = np.ceil((xy.max(0) + 8.0 - (x0, y0)) / after.resolution).astype(int).clip(None, (w, h))
    win = (slice(lo[1], hi[1]), slice(lo[0], hi[0]))
    left = map_picture(occ[win], None, out / "map_before.png")
    right = map_picture(after.data[win], None, out / "map_after.png")
    gap = np.full((left.shape[0], 8, 3), 255, np.uint8)
    write_png(out / "map_before_after.png", np.concatenate([left, gap, right], 1))
    _say(
        f"pictures: {out}/map_before_after.png (left: raw points, beams through glass clear the pane; "
        "right: corrected points, the pane is occupied)"
    )
    if rerun:
        _say(f"rerun recording: {rerun} (open it with: rerun {rerun})")
    return 0
