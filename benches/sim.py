"""Simulator timing: one VLP-16 frame (16 × 1808 beams) of a 20-object random room, from Python.

Run with a release build (``maturin develop --release``)::

    python benches/sim.py                          # all threads
    RAYON_NUM_THREADS=1 python benches/sim.py      # one thread
    python benches/sim.py --scene glass_corridor   # a built-in scene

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
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
