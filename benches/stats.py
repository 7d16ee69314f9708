"""Rolling std on one VLP-16 frame of ranges (16 × 1800 float32, window 11) against
bottleneck.move_std, in the same run (median and best of 15 repeats); accuracies on data offset by
+1000 against a float64 two-pass reference.
Run: ``RAYON_NUM_THREADS=1 python benches/stats.py`` (and ``=2``; ``GLASSRS_ISA=portable`` for the
portable build of the kernel)."""

from __future__ import annotations

import os
import platform
import timeit
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import bottleneck as bn  # noqa: E402
import numpy as np
from glassrs.stats import rolling_std
from numpy.lib.stride_tricks import sliding_window_view


def median_us(fn, number=200, repeat=15):
    """(median, best) µs per call over `repeat` runs of `number` calls (the best is the steadier
    figure on a shared machine: interference only adds time)."""
    fn()
    t = 1e6 * np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(np.median(t)), float(t.min())


def line(name, t, ref=None):
    """One printed line: median and best, and the ratios to `ref` (the peer's timing)."""
    text = f"  {name:<40} {t[0]:8.1f}  best {t[1]:7.1f}"
    if ref is not None:
        text += f"   ratio {ref[0] / t[0]:5.1f}x  best {ref[1] / t[1]:5.1f}x"
    print(text)


def reference_trailing(a, w):
    """float64 two-pass std of the trailing window (bottleneck's alignment)."""
    v = sliding_window_view(a.astype(np.float64), w, axis=-1)
    out = np.full(a.shape, np.nan)
    out[..., w - 1 :] = v.std(axis=-1)
    return out


def reference_trailing_nan(a, w):
    """The same over the finite samples of each window (NaN where none is)."""
    v = sliding_window_view(a.astype(np.float64), w, axis=-1)
    out = np.full(a.shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out[..., w - 1 :] = np.nanstd(v, axis=-1)
    return out


def main() -> None:
    rng = np.random.default_rng(0)
    w = 11
    ranges = rng.uniform(0.5, 30.0, (16, 1800)).astype(np.float32)
    offset = (1000.0 + rng.normal(0.0, 1.0, (16, 1800))).astype(np.float32)
    threads = os.environ.get("RAYON_NUM_THREADS", "all")
    # 20 % missing (NaN = no return): half scattered, half in runs of 2 .. 40 samples
    holes = ranges.copy()
    holes[rng.random(holes.shape) < 0.1] = np.nan
    flat = holes.reshape(-1)
    while np.isnan(flat).mean() < 0.2:
        start = int(rng.integers(0, flat.size))
        flat[start : start + int(rng.integers(2, 41))] = np.nan

    # same alignment for both: trailing window of 11 (before=10, after=0), min_count = window
    t_bn = median_us(lambda: bn.move_std(ranges, w, axis=-1))
    t_f64 = median_us(lambda: rolling_std(ranges, w - 1, 0, min_count=w))
    t_f32 = median_us(lambda: rolling_std(ranges, w - 1, 0, min_count=w, dtype=np.float32))
    t_centred = median_us(lambda: rolling_std(ranges, 5, 5, dtype=np.float32))
    # on 20 % NaN: bottleneck with min_count 1 against the same trailing window with min_count 1
    t_bn_nan = median_us(lambda: bn.move_std(holes, w, min_count=1, axis=-1))
    t_nan = median_us(lambda: rolling_std(holes, w - 1, 0, min_count=1, dtype=np.float32))
    t_nan_centred = median_us(lambda: rolling_std(holes, 5, 5, dtype=np.float32))

    ref = reference_trailing(offset, w)
    err_bn = float(np.nanmax(np.abs(bn.move_std(offset, w, axis=-1).astype(np.float64) - ref)))
    err_gl = float(np.nanmax(np.abs(rolling_std(offset, w - 1, 0, min_count=w) - ref)))
    err_gl32 = float(np.nanmax(np.abs(rolling_std(offset, w - 1, 0, min_count=w, dtype=np.float32) - ref)))

    offset_holes = np.where(np.isnan(holes), np.float32(np.nan), offset)
    ref = reference_trailing_nan(offset_holes, w)
    err_bn_nan = float(np.nanmax(np.abs(bn.move_std(offset_holes, w, min_count=1, axis=-1) - ref)))
    err_nan = float(np.nanmax(np.abs(rolling_std(offset_holes, w - 1, 0, min_count=1) - ref)))

    isa = os.environ.get("GLASSRS_ISA", "the CPU's widest")
    machine = platform.processor() or platform.machine()
    print(f"machine: {machine}, RAYON_NUM_THREADS={threads}, GLASSRS_ISA={isa}")
    print("rolling std, 16 x 1800 float32, window 11 (median and best us per call)")
    line("bottleneck.move_std (float32 out)", t_bn)
    line("glassrs rolling_std float32 out", t_f32, t_bn)
    line("glassrs rolling_std float64 out", t_f64, t_bn)
    line("glassrs rolling_std centred 5+1+5, f32", t_centred)
    share = 100 * np.isnan(holes).mean()
    print(f"rolling std, the same with {share:.0f} % NaN (scattered and in runs), min_count 1")
    line("bottleneck.move_std (float32 out)", t_bn_nan)
    line("glassrs rolling_std float32 out", t_nan, t_bn_nan)
    line("glassrs rolling_std centred 5+1+5, f32", t_nan_centred)
    print("max abs error on data offset by +1000 (std ~1), vs float64 two-pass")
    print(f"  bottleneck {err_bn:.3g}   glassrs float64 {err_gl:.3g}   glassrs float32 out {err_gl32:.3g}")
    print(f"  {share:.0f} % NaN, min_count 1: bottleneck {err_bn_nan:.3g}   glassrs float64 {err_nan:.3g}")


if __name__ == "__main__":
    main()
