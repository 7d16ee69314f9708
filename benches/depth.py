"""Depth repair of one 640×480 frame with 20 % of its pixels holes (glass-like masks refilled whole,
and scattered small defects outside them), against an IP-Basic-style fill (Ku et al. 2018, fast
mode: OpenCV morphology and blurs) and cv2.inpaint (Navier–Stokes) in the same run: median and
best of the repeats, ms per frame.
Run: ``RAYON_NUM_THREADS=1 python benches/depth.py`` (and ``=2``)."""

from __future__ import annotations

import os
import platform
import timeit

import cv2
import numpy as np
from glassrs import depth as gd


def ms(fn, number=20, repeat=15):
    """(median, best) ms per call over `repeat` runs of `number` calls (the best is the steadier
    figure on a shared machine: interference only adds time)."""
    fn()
    t = 1e3 * np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(np.median(t)), float(t.min())


def line(name, t, ref=None):
    text = f"  {name:<44} {t[0]:8.3f}  best {t[1]:7.3f}"
    if ref is not None:
        text += f"   ratio {ref[0] / t[0]:5.1f}x  best {ref[1] / t[1]:5.1f}x"
    print(text)


def ipbasic_fill(depth_m: np.ndarray, max_depth: float = 10.0) -> np.ndarray:
    """IP-Basic-style fast fill: inverted depth, diamond dilation, closing, 7×7 and 31×31 dilation
    of the remaining holes, median and Gaussian blur, back to depth."""
    d = depth_m.copy()
    v = d > 0.1
    d[v] = max_depth - d[v]
    diamond = np.array(
        [[0, 0, 1, 0, 0], [0, 1, 1, 1, 0], [1, 1, 1, 1, 1], [0, 1, 1, 1, 0], [0, 0, 1, 0, 0]], np.uint8
    )
    d = cv2.dilate(d, diamond)
    d = cv2.morphologyEx(d, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    for k in (7, 31):
        e = d < 0.1
        d[e] = cv2.dilate(d, np.ones((k, k), np.uint8))[e]
    for blur in (cv2.medianBlur(d, 5), cv2.GaussianBlur(d, (5, 5), 0)):
        v = d > 0.1
        d[v] = blur[v]
    v = d > 0.1
    d[v] = max_depth - d[v]
    return d


def frame(seed: int = 0):
    """A smooth scene (planes and a bump, mm) with glass ellipses (all pixels void, 15 %) and
    scattered small defects outside them (5 %): 20 % of the pixels to fill."""
    rng = np.random.default_rng(seed)
    h, w = 480, 640
    i, j = np.mgrid[:h, :w]
    z = 1500.0 + 1.5 * i + 0.8 * j + 300.0 * np.exp(-(((i - 240) / 90.0) ** 2 + ((j - 320) / 120.0) ** 2))
    mask = np.zeros((h, w), bool)
    for cy, cx, ry, rx in ((140, 180, 70, 90), (300, 460, 80, 80), (380, 170, 45, 110)):
        mask |= ((i - cy) / ry) ** 2 + ((j - cx) / rx) ** 2 < 1
    depth = np.round(z).astype(np.uint16)
    depth[mask] = 0
    outside = np.flatnonzero(~mask)
    k = int(0.20 * h * w) - int(mask.sum())
    depth.flat[rng.choice(outside, max(k, 0), replace=False)] = 0
    return depth, mask, z


def main() -> None:
    depth, mask, truth = frame()
    print(
        f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cpus, "
        f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}, cv2 threads {cv2.getNumThreads()}"
    )
    print(f"frame 640×480 uint16 mm, holes {(depth == 0).mean():.1%} (glass masks {mask.mean():.1%})")
    dm = depth.astype(np.float32) / 1000.0
    hole = (depth == 0).astype(np.uint8)
    t_ip = ms(lambda: ipbasic_fill(dm))
    t_ns = ms(lambda: cv2.inpaint(depth, hole, 5, cv2.INPAINT_NS), number=2, repeat=5)
    t_u16 = ms(lambda: gd.repair(depth, mask))
    t_f32 = ms(lambda: gd.repair(dm, mask))
    print("ms per frame (median, best):")
    line("IP-Basic-style fill (cv2, float m)", t_ip)
    line("cv2.inpaint NS r=5 (uint16)", t_ns)
    line("glassrs.depth.repair uint16 mm", t_u16, t_ip)
    line("glassrs.depth.repair float32 m", t_f32, t_ip)
    r = gd.repair(depth, mask).astype(np.float64)
    ip = ipbasic_fill(dm).astype(np.float64) * 1000
    ns = cv2.inpaint(depth, hole, 5, cv2.INPAINT_NS).astype(np.float64)
    ev = depth == 0
    for name, x in (("glassrs", r), ("IP-Basic-style", ip), ("inpaint NS", ns)):
        e = np.abs(x - truth)[ev]
        med, p90 = np.median(e), np.percentile(e, 90)
        print(f"  error at the filled pixels, {name:<15} median {med:6.1f} mm  p90 {p90:6.1f} mm")


if __name__ == "__main__":
    main()
