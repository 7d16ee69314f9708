"""Timing of the judge: one family × 20 seeds × 40 frames through the whole protocol (simulate →
encode → decode → detect → score, grid level included) on every core. Goal: under a minute on a
2-core machine.

Run with an optimised build (``maturin develop --release``)::

    python benches/eval.py                                   # curtain_wall, seeds 1000-1019, ring
    python benches/eval.py --family glass_room --workers 1   # one process

Prints the wall time, the time per scene and the per-stage split of one scene in this process.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from glassrs import _core
from glassrs import sim as gsim
from glassrs.detect import get
from glassrs.eval import _decode, evaluate, run_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--family", default="curtain_wall")
    ap.add_argument("--method", default="ring")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    seeds = range(1000, 1000 + args.seeds)
    t0 = time.perf_counter()
    rep = evaluate(
        args.method, [args.family], seeds, frames=args.frames, workers=args.workers, progress=False
    )
    wall = time.perf_counter() - t0
    per = [r.seconds for r in rep.results]
    print(
        f"{args.family} × {args.seeds} seeds × {args.frames} frames, method {args.method}, "
        f"{args.workers or os.cpu_count()} workers: {wall:.1f} s wall "
        f"(a scene: median {np.median(per):.2f} s in its process); goal < 60 s"
    )
    # where one scene's time goes (this process, all threads)
    fam = gsim.family(args.family, 1000)
    t = time.perf_counter()
    frames, truth = fam.simulate("VLP-16", frames=args.frames)
    t_sim = time.perf_counter() - t
    t = time.perf_counter()
    dec = _decode(frames, "VLP-16")
    t_dec = time.perf_counter() - t
    det = get(args.method)
    t = time.perf_counter()
    for f, p in zip(dec, truth.poses, strict=True):
        det.detect(f, p)
    t_det = time.perf_counter() - t
    t = time.perf_counter()
    run_scene(args.method, args.family, 1000, args.frames, grid=False)
    t_nogrid = time.perf_counter() - t
    t, c = time.perf_counter(), time.process_time()
    run_scene(args.method, args.family, 1000, args.frames, grid=True)
    t_all, cpu = time.perf_counter() - t, time.process_time() - c
    print(
        f"one scene here: simulate {t_sim:.2f} s, encode+decode {t_dec:.2f} s, detect {t_det:.2f} s, "
        f"whole scene {t_nogrid:.2f} s without the grid level, {t_all:.2f} s with it, "
        f"{cpu:.2f} s CPU ({_core.__version__})"
    )
    print(
        f"CPU-bound estimate on {os.cpu_count()} idle cores: {args.seeds} × {cpu:.2f} s / "
        f"{os.cpu_count()} = {args.seeds * cpu / (os.cpu_count() or 1):.1f} s; load average now "
        f"{os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()
