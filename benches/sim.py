"""Simulator timing: one VLP-16 frame (16 × 1808 beams) of a 20-object random room, from Python.

Run with a release build (``maturin develop --release``)::

    python benches/sim.py                          # all threads
    RAYON_NUM_THREADS=1 python benches/sim.py      # one thread
    python benches/sim.py --scene glass_corridor   # a built-in scene
    python benches/sim.py --depth glass_room       # a D435-like 640 × 480 depth image in a family's
                                                   # building (reporting seed 1000)

Prints the median wall time and CPU time per frame over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time

import glassrs.sim as sim
import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--scene", default="random20")
    ap.add_argument("--depth", metavar="FAMILY", help="time depth images in a family's building instead")
    args = ap.parse_args()
    if args.depth:
        depth_images(args.depth, args.repeats)
        return
    scene = sim.random_scene(1, objects=20) if args.scene == "random20" else sim.scene(args.scene)
    pose = np.eye(4)
    pose[2, 3] = 0.9
    scene.simulate("VLP-16", poses=pose[None], seed=0)  # warm-up
    wall, cpu = [], []
    for i in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        scene.simulate("VLP-16", poses=pose[None], seed=i)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(
        f"{args.scene}: VLP-16 frame median wall {statistics.median(wall) * 1e3:.2f} ms, "
        f"CPU {statistics.median(cpu) * 1e3:.2f} ms ({args.repeats} repeats)"
    )


def depth_images(family: str, repeats: int) -> None:
    """Depth images from the family's walk, turning on the spot (the map-repair judge's views)."""
    fam = sim.family(family, 1000)
    h = fam.mounting["height_m"]
    x, y = fam.waypoints[0]
    wall, cpu, masked = [], [], []
    for i in range(repeats + 1):
        a = 2 * np.pi * i / 8
        pose = np.eye(4)
        pose[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
        pose[:3, 3] = (x, y, h)
        t0, c0 = time.perf_counter(), time.process_time()
        img = fam.scene.simulate_depth(pose, seed=1000, frame=i)
        if i:  # the first is the warm-up
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            masked.append(float(img.glass_mask.mean()))
    print(
        f"{family} 1000: 640x480 depth image median wall {statistics.median(wall) * 1e3:.2f} ms, "
        f"CPU {statistics.median(cpu) * 1e3:.2f} ms ({repeats} repeats, "
        f"{100 * np.mean(masked):.1f} % of the pixels on glass)"
    )


if __name__ == "__main__":
    main()
