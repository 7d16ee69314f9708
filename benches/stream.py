"""The streaming pipeline: per-frame latency of every stage on VLP-16 frames of a simulated walk,
and a soak run at the sensor's rate.

Run: ``RAYON_NUM_THREADS=1 python benches/stream.py`` (the per-frame budget is for one core: the
CPU time of the frame, ``time.process_time``, which other processes on the machine hardly move, beside
the wall-clock latency) and
``python benches/stream.py --soak 600`` (10 minutes of 10 Hz frames, paced: latency distribution,
dropped frames, memory at start and end). The frames are simulated once, through the packet path,
and replayed in a loop, each lap shifted 30 m along x so the maps keep growing.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import glassrs
import numpy as np
from glassrs import sim
from glassrs.pipeline import Pipeline, run
from glassrs.sensors import write_pcap


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def walk(scene: str, frames: int, seed: int, tmp: str) -> tuple[list, list]:
    fs, truth = sim.scene(scene).simulate("VLP-16", frames=frames, seed=seed)
    path = os.path.join(tmp, f"{scene}.pcap")
    write_pcap(path, fs, "VLP-16")
    return list(glassrs.open(path)), list(truth.poses)


def per_frame(scene: str, frames: list, poses: list, cues: list[str] | None, glass_map: bool) -> dict:
    pipe = Pipeline(cues, glass_map=glass_map)
    lat, cpu, stages = [], [], {}
    for lap in range(3):
        for f, p in zip(frames, poses, strict=True):
            q = np.array(p)
            q[0, 3] += 30.0 * lap
            c0 = time.process_time()
            r = pipe.process(f, q)
            c1 = time.process_time()
            if lap > 0:  # the first lap warms the maps
                lat.append(1e3 * r.latency_s)
                cpu.append(1e3 * (c1 - c0))
                for k, v in r.timings.items():
                    stages.setdefault(k, []).append(1e3 * v)
    return {
        "cpu": float(np.median(cpu)),
        "p50": float(np.median(lat)),
        "p99": float(np.percentile(lat, 99)),
        "max": float(np.max(lat)),
        "stages": {k: float(np.median(v)) for k, v in stages.items()},
    }


def soak(seconds: float, frames: list, poses: list) -> None:
    laps = int(np.ceil(seconds * 10 / len(frames)))

    def stream():
        for lap in range(laps):
            for f in frames:
                yield lap, f

    pose_of = {}
    for lap in range(laps):
        for k, p in enumerate(poses):
            q = np.array(p)
            q[0, 3] += 30.0 * (lap % 4)  # within the 60 m maps
            pose_of[(lap, k)] = q
    counter = iter(range(10**9))

    def poses_fn(item):
        i = next(counter)
        return pose_of[(i // len(frames), i % len(frames))]

    items = (f for _, f in stream())
    pipe = Pipeline()
    m0 = rss_mib()
    t0 = time.perf_counter()
    stats = run(
        pipe, items, poses=poses_fn, realtime=True, rate_hz=10.0, progress=False, max_frames=int(seconds * 10)
    )
    s = stats.summary()
    lat = s["latency_ms"]
    print(
        f"soak {time.perf_counter() - t0:.0f} s at 10 Hz: {s['frames']} frames, "
        f"{s['dropped_frames']} dropped, "
        f"latency p50 {lat['p50']:.2f} ms p99 {lat['p99']:.2f} ms max {lat['max']:.2f} ms, "
        f"memory {m0:.0f} MiB at start, {rss_mib():.0f} MiB at end"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--soak", type=float, default=0.0, help="seconds of paced 10 Hz stream (0: skip)")
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args()
    import tempfile

    tmp = tempfile.mkdtemp()
    threads = os.environ.get("RAYON_NUM_THREADS", "all")
    print(f"{platform.processor() or platform.machine()}, RAYON_NUM_THREADS={threads}")
    for scene in ("office_glass_wall", "glass_corridor"):
        frames, poses = walk(scene, args.frames, 1000, tmp)
        print(f"{scene}: {len(frames)} VLP-16 frames, ms per frame (median of laps 2-3)")
        for label, cues, gm in (
            ("every cue + glass map", None, True),
            ("ring only", ["ring"], False),
        ):
            r = per_frame(scene, frames, poses, cues, gm)
            st = ", ".join(f"{k} {v:.2f}" for k, v in r["stages"].items())
            print(
                f"  {label:<24} CPU {r['cpu']:.2f}  wall p50 {r['p50']:.2f}  p99 {r['p99']:.2f}  "
                f"max {r['max']:.2f}   [{st}]"
            )
    if args.soak > 0:
        frames, poses = walk("office_glass_wall", 100, 1000, tmp)
        soak(args.soak, frames, poses)


if __name__ == "__main__":
    main()
