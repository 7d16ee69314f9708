"""The whole ring-variance filter on one VLP-16 frame (16 × 1800), median and best per frame.
Run: ``RAYON_NUM_THREADS=1 python benches/ring_variance.py`` (and ``=2``; ``GLASSRS_ISA=portable`` for
the portable build of the kernels)."""

from __future__ import annotations

import os
import sys
import timeit
from pathlib import Path

import numpy as np
from glassrs import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_ring_variance import room  # noqa: E402  (the analytic glass-wall room of the tests)


def median_us(fn, number=100, repeat=15):
    """(median, best) µs per call over `repeat` runs of `number` calls (the best is the steadier
    figure on a shared machine: interference only adds time)."""
    fn()
    t = 1e6 * np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(np.median(t)), float(t.min())


def main() -> None:
    frame, labels, _ = room(3)
    cfg = {"threshold_m": 0.035}
    det = _core.ring_variance_detect(frame, cfg)
    share = float((det["labels"] == 3).mean())
    frames = [room(s)[0] for s in range(8)]
    t_one = median_us(lambda: _core.ring_variance_detect(frame, cfg))
    many = median_us(lambda: _core.ring_variance_detect_many(frames, cfg), number=20)
    t_many = [t / len(frames) for t in many]
    isa = os.environ.get("GLASSRS_ISA", "the CPU's widest")
    print(f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}, GLASSRS_ISA={isa}")
    print(f"ring-variance filter, one VLP-16 frame 16 x 1800 ({100 * share:.1f} % through glass)")
    print(f"  detect(frame)              {t_one[0]:8.1f} us per frame (best {t_one[1]:.1f})")
    print(f"  detect_many(8 frames)      {t_many[0]:8.1f} us per frame (best {t_many[1]:.1f})")


if __name__ == "__main__":
    main()
