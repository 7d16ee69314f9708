"""``glassrs demo``: the whole pipeline on a built-in scene, with nothing to download.

A simulated VLP-16 drives past a glass wall; its frames are written as a real pcap of sensor packets,
read back through the decoder, run through the ring-variance filter, scored against the simulator's
ground truth, and turned into occupancy grids from the raw and the corrected points.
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
        help="run the whole pipeline on a built-in simulated scene (no data needed)",
        description="Simulate a VLP-16 in a built-in glass scene, write the capture as a pcap, decode it, "
        "detect glass with the ring-variance filter, score it against the ground truth and write "
        "occupancy grids (ROS map_server pgm + yaml) from the raw and the corrected points.",
    )
    p.add_argument("--scene", default="office_glass_wall", help="built-in scene (see: glassrs sim --list)")
    p.add_argument("--frames", type=int, default=10, help="frames to simulate (default 10 = 1 s at 10 Hz)")
    p.add_argument("--seed", type=int, default=1, help="random seed of the simulation (default 1)")
    p.add_argument("--calibration", metavar="CONFIG", help="ring-variance config (default: built-in)")
    p.add_argument(
        "--out", type=Path, default=Path("glassrs-demo"), help="output folder (default ./glassrs-demo)"
    )
    p.set_defaults(func=run)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import glassrs

    from .. import sim
    from ..detect import write_npz
    from ..detect.ring_variance import RingVarianceDetector, load_config
    from ..maps import grid_from_frames
    from ..metrics import point_metrics
    from ..sensors import write_pcap

    if args.frames < 1:
        raise InputError(f"--frames: expected ≥ 1, got {args.frames}")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)

    _say(f"[1/5] simulating {args.frames} VLP-16 frames of '{args.scene}' (seed {args.seed})")
    scene = sim.scene(args.scene)
    frames, truth = scene.simulate("VLP-16", frames=args.frames, seed=args.seed)
    truth.save_npz(out / "truth.npz")

    _say("[2/5] writing the capture as VLP-16 packets and decoding it back")
    write_pcap(out / "capture.pcap", frames, "VLP-16")
    decoded = list(glassrs.open(str(out / "capture.pcap")))
    if len(decoded) != len(frames):
        raise InputError(f"decoded capture: expected {len(frames)} frames, got {len(decoded)}")

    _say("[3/5] detecting glass (ring-variance filter)")
    cfg = load_config(args.calibration) if args.calibration else None
    dets = RingVarianceDetector(cfg).detect_many(decoded)
    write_npz(out / "detections.npz", dets)

    _say("[4/5] scoring against the ground truth")
    c = truth.labels.shape[2]
    m = point_metrics(
        [d.labels[:, :c] for d in dets],
        [d.range_m[:, :c] for d in dets],
        truth.labels,
        truth.range_m,
        truth.glass_range_m,
    )

    _say("[5/5] occupancy grids from the raw and the corrected points")
    poses = list(truth.poses)
    band = (-0.5, 0.5)  # a slice around the sensor's height, as a 2-D map of a 16-line LiDAR
    raw = grid_from_frames(decoded, poses, resolution=0.05, z_band=band)
    fixed = grid_from_frames(
        decoded,
        poses,
        points=[d.points for d in dets],
        resolution=0.05,
        z_band=band,
        bounds=_bounds(raw),
    )
    raw.save(str(out / "map_raw"))
    fixed.save(str(out / "map_corrected"))

    returns = sum(f.valid_points for f in decoded)
    print(f"scene                  {args.scene}: {len(decoded)} frames, {returns} returns")
    print(f"through-glass returns  {m.glass_points} (truth), other returns {m.other_points}")
    print(f"detected               {100 * m.detected:.1f} %   (paper: 96.2 %)")
    print(f"correctly rejected     {100 * m.rejected:.2f} %")
    print(f"corrected-range RMSD   {m.rmsd_m:.4f} m over {m.corrected_points} points (paper: 0.0429 m)")
    print(f"outputs                {out}/: capture.pcap truth.npz detections.npz map_raw.* map_corrected.*")
    return 0


def _bounds(grid: Any) -> tuple[float, float, float, float]:
    x0, y0 = grid.origin
    h, w = grid.shape
    return (x0, y0, x0 + w * grid.resolution, y0 + h * grid.resolution)
