"""CPU time of one thread per call for the frame-sized kernels and their peers, in one process:
the VLP-16 decode (velodyne-decoder), the rolling std (bottleneck.move_std) and the ring-variance
filter. CPU time (``time.process_time``) hardly moves when other processes share the cores, where
wall time swings by several times; run it on one thread.
Run: ``RAYON_NUM_THREADS=1 python benches/cpu_time.py`` (and ``GLASSRS_ISA=portable``)."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))

import bottleneck as bn  # noqa: E402
import glassrs  # noqa: E402
from decode import CAPTURE, data_packets  # noqa: E402
from glassrs import _core  # noqa: E402
from glassrs.stats import rolling_std  # noqa: E402
from test_ring_variance import room  # noqa: E402  (the analytic glass-wall room of the tests)


def cpu_us(fn, number: int, repeat: int = 9) -> tuple[float, float]:
    """(median, best) CPU µs per call over `repeat` runs of `number` calls."""
    fn()
    ts = []
    for _ in range(repeat):
        c = time.process_time()
        for _ in range(number):
            fn()
        ts.append((time.process_time() - c) / number * 1e6)
    return float(np.median(ts)), float(min(ts))


def main() -> int:
    frame = room(3)[0]
    cfg = {"threshold_m": 0.035}
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.5, 30.0, (16, 1800)).astype(np.float32)
    holes = ranges.copy()
    holes[rng.random(holes.shape) < 0.2] = np.nan
    rows = {
        "ring-variance detect(frame)": cpu_us(lambda: _core.ring_variance_detect(frame, cfg), 40),
        "glassrs rolling_std f32 out, trailing 11": cpu_us(
            lambda: rolling_std(ranges, 10, 0, min_count=11, dtype=np.float32), 100
        ),
        "bottleneck.move_std 11": cpu_us(lambda: bn.move_std(ranges, 11, axis=-1), 100),
        "glassrs rolling_std f32 out, 20 % NaN, 5+1+5": cpu_us(
            lambda: rolling_std(holes, 5, 5, dtype=np.float32), 100
        ),
        "bottleneck.move_std 11, 20 % NaN, min_count 1": cpu_us(
            lambda: bn.move_std(holes, 11, min_count=1, axis=-1), 100
        ),
    }
    if CAPTURE.exists():
        import velodyne_decoder as vd

        packets, stamps = data_packets(CAPTURE, 75)
        vd_packets = vd.PacketVector([vd.VelodynePacket(t, p) for p, t in zip(packets, stamps, strict=True)])
        vd_decoder = vd.ScanDecoder(vd.Config(model=vd.Model.VLP16))
        rows["glassrs decode_scan, 75 packets"] = cpu_us(lambda: glassrs.decode_scan(packets, stamps), 100)
        rows["velodyne-decoder ScanDecoder.decode"] = cpu_us(lambda: vd_decoder.decode(vd_packets), 20)
    isa = os.environ.get("GLASSRS_ISA", "the CPU's widest")
    print(f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}, GLASSRS_ISA={isa}")
    for name, (m, b) in rows.items():
        print(f"  {name:48s} median {m:8.1f}  best {b:8.1f} µs CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
