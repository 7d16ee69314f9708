"""KISS-ICP odometry with and without the through-glass returns: the trajectory error (ATE, after
the best rigid alignment) on simulated walks of the judge's families, against the simulator's
poses, and the time per frame.

Run: ``python benches/odometry.py [--families glass_room,curtain_wall] [--seeds 1000-1001]``
(needs the ``odometry`` extra). Three runs per walk: every return, the returns the ring-variance
filter does not put behind glass (what ``glassrs stream --odometry`` does), and the returns the
truth does not put behind glass (the best any labeller can do).
"""

from __future__ import annotations

import argparse

import numpy as np
from glassrs import sim
from glassrs.eval import parse_seeds
from glassrs.odometry import GlassAwareOdometry, absolute_trajectory_error


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--families", default="glass_room,curtain_wall,side_panels")
    ap.add_argument("--seeds", default="1000-1001")
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args()
    cols = ("path m", "every return", "ring labels", "true labels", "ms/frame")
    print(f"{'walk':<28} {cols[0]:>7} {cols[1]:>13} {cols[2]:>12} {cols[3]:>12} {cols[4]:>9}")
    for fam in args.families.split(","):
        for seed in parse_seeds(args.seeds):
            walk = sim.family(fam, seed)
            frames, truth = walk.simulate("VLP-16", frames=args.frames)
            ate = []
            for mode in ("all", "ring", "truth"):
                odo = GlassAwareOdometry(exclude_glass=mode == "ring")
                est = [
                    odo.predict(f, truth.labels[k] if mode == "truth" else None) for k, f in enumerate(frames)
                ]
                ate.append(absolute_trajectory_error(np.stack(est), truth.poses))
            path = float(np.sum(np.linalg.norm(np.diff(truth.poses[:, :3, 3], axis=0), axis=1)))
            ms = 1e3 * float(np.median(odo.seconds))
            name = f"{fam} {seed}"
            print(f"{name:<28} {path:7.2f} {ate[0]:12.3f}m {ate[1]:11.3f}m {ate[2]:11.3f}m {ms:9.1f}")


if __name__ == "__main__":
    main()
