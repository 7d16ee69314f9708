"""Map kernels against numpy references in the same run (median and best of the repeats):

- expected ranges of 1800 beams from one pose on the real TurtleBot3 office map (0.05 m) and on
  the Willow Garage map, exact, against a vectorised numpy Amanatides–Woo DDA (checked equal);
- a grid update (clearing + marking) from one simulated VLP-16 frame at 5 cm: glassrs's planar
  reduction (one ray per column) and its per-point update, against a numpy DDA of every point.

Run: ``RAYON_NUM_THREADS=1 python benches/maps.py`` (and ``=2``). Needs the shared data set for the
real maps (skipped otherwise)."""

from __future__ import annotations

import os
import platform
import timeit
import warnings
from pathlib import Path

import glassrs.sim as sim
import numpy as np
from glassrs import _core
from glassrs.maps import OccupancyGrid, OccupancyMap, load_map

DATA = Path(os.environ.get("GLASSRS_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))


def timed(fn, number, repeat=15):
    fn()
    t = 1e6 * np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(np.median(t)), float(t.min())


def line(name, t, ref=None):
    text = f"  {name:<44} {t[0]:9.1f} µs  best {t[1]:9.1f}"
    if ref is not None:
        text += f"   ratio {ref[0] / t[0]:6.1f}x  best {ref[1] / t[1]:6.1f}x"
    print(text)


def numpy_dda_ranges(occ, res, origin, pose, angles, max_range):
    """All beams stepped together, one Amanatides–Woo step per iteration (float64)."""
    h, w = occ.shape
    gx, gy = (pose[0] - origin[0]) / res, (pose[1] - origin[1]) / res
    th = pose[2] + angles
    dx, dy = np.cos(th), np.sin(th)
    with np.errstate(divide="ignore"):
        tdx, tdy = np.abs(1 / dx), np.abs(1 / dy)
    sx, sy = np.where(dx > 0, 1, -1), np.where(dy > 0, 1, -1)
    cx = np.full(len(th), int(np.floor(gx)))
    cy = np.full(len(th), int(np.floor(gy)))
    fx, fy = gx - np.floor(gx), gy - np.floor(gy)
    with np.errstate(invalid="ignore"):
        tmx = np.where(dx > 0, (1 - fx) * tdx, np.where(dx < 0, fx * tdx, np.inf))
        tmy = np.where(dy > 0, (1 - fy) * tdy, np.where(dy < 0, fy * tdy, np.inf))
    t = np.zeros(len(th))
    out = np.full(len(th), max_range / res)
    live = np.ones(len(th), bool)
    max_t = max_range / res
    while live.any():
        inside = (cx >= 0) & (cy >= 0) & (cx < w) & (cy < h)
        done = live & (~inside | (t >= max_t))
        live &= ~done
        hit = live & occ[np.clip(cy, 0, h - 1), np.clip(cx, 0, w - 1)]
        out[hit] = t[hit]
        live &= ~hit
        stepx = tmx < tmy
        t = np.where(stepx, tmx, tmy)
        cx = np.where(live & stepx, cx + sx, cx)
        cy = np.where(live & ~stepx, cy + sy, cy)
        tmx = np.where(live & stepx, tmx + tdx, tmx)
        tmy = np.where(live & ~stepx, tmy + tdy, tmy)
    return np.minimum(out * res, max_range)


def bench_raycast():
    maps = []
    y = DATA / "maps_tb3_office" / "map_office_raw.yaml"
    if y.exists():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            maps.append(("tb3 office 384×384", load_map(y), (0.0, 0.0)))
    p = DATA / "maps_willow" / "willow-full-0.05.pgm"
    if p.exists():
        px, mx = _core.read_pgm(p)
        maps.append(("willow 962×1088", OccupancyMap(_core.pgm_to_occupancy(px, mx), 0.05), None))
    if not maps:
        print("  (shared data set absent: no real maps)")
    for name, m, at in maps:
        bench_one_map(name, m, at)


def bench_one_map(name, m, at):
    angles = np.linspace(-np.pi, np.pi, 1800, endpoint=False)
    if at is None:  # a free cell near the middle
        fr = np.argwhere(m.free)
        c = fr[np.argmin(np.abs(fr - np.array(m.data.shape) / 2).sum(1))]
        at = (m.origin[0] + (c[1] + 0.5) * m.resolution, m.origin[1] + (c[0] + 0.5) * m.resolution)
    pose = np.array([[at[0] + 0.013, at[1] + 0.021, 0.3]])
    r = m.raycast(pose, angles, 30.0)
    ref = numpy_dda_ranges(m.occupied, m.resolution, m.origin, pose[0], angles, 30.0)
    assert np.abs(r[0] - ref).max() < 1e-4, np.abs(r[0] - ref).max()
    print(f"expected ranges, 1 pose × 1800 beams, {name}, median range {np.median(r):.2f} m")
    t_np = timed(lambda: numpy_dda_ranges(m.occupied, m.resolution, m.origin, pose[0], angles, 30.0), 3, 7)
    t_rs = timed(lambda: m.raycast(pose, angles, 30.0), 200)
    line("numpy DDA (all beams in step)", t_np)
    line("glassrs OccupancyMap.raycast (exact)", t_rs, t_np)
    poses = np.repeat(pose, 100, 0) + np.random.default_rng(0).normal(0, 0.05, (100, 3))
    t100 = timed(lambda: m.raycast(poses, angles, 30.0), 5)
    line("glassrs, 100 poses × 1800 beams (per pose)", (t100[0] / 100, t100[1] / 100))


def numpy_dda_update(log_odds, res, origin, o, ends, l_free=-0.4, l_occ=0.85):
    """Clear every cell before each end point and mark the end cells, all rays stepped together."""
    h, w = log_odds.shape
    g0 = (np.asarray(o[:2]) - origin) / res
    g1 = (ends - origin) / res
    c = np.floor(g0).astype(int)
    e = np.floor(g1).astype(int)
    n = len(ends)
    d = g1 - g0
    with np.errstate(divide="ignore", invalid="ignore"):
        td = np.abs(1 / d)
        tm = np.where(d > 0, (np.floor(g0) + 1 - g0) * td, np.where(d < 0, (g0 - np.floor(g0)) * td, np.inf))
    s = np.where(d > 0, 1, -1)
    cur = np.tile(c, (n, 1))
    steps = np.abs(e - cur).sum(1)
    for k in range(int(steps.max(initial=0))):
        live = k < steps
        ci = cur[live]
        ok = (ci[:, 0] >= 0) & (ci[:, 1] >= 0) & (ci[:, 0] < w) & (ci[:, 1] < h)
        np.add.at(log_odds, (ci[ok, 1], ci[ok, 0]), l_free)
        stepx = (tm[:, 0] < tm[:, 1]) & live
        stepy = ~stepx & live
        cur[stepx, 0] += s[stepx, 0]
        tm[stepx, 0] += td[stepx, 0]
        cur[stepy, 1] += s[stepy, 1]
        tm[stepy, 1] += td[stepy, 1]
    ok = (e[:, 0] >= 0) & (e[:, 1] >= 0) & (e[:, 0] < w) & (e[:, 1] < h)
    np.add.at(log_odds, (e[ok, 1], e[ok, 0]), l_occ)


def bench_update():
    frames, truth = sim.scene("office_glass_wall").simulate("VLP-16", frames=1, seed=1000)
    f, pose = frames[0], truth.poses[0]
    kw = dict(z_min=-1e9, z_max=1e9, max_range=30.0)
    valid = np.isfinite(f.x)
    print(f"grid update, one VLP-16 frame ({valid.sum()} returns, {f.x.shape[1]} columns), 5 cm cells")
    pts = np.stack([f.x[valid], f.y[valid], f.z[valid]], 1).astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
    origin = np.array([-20.0, -20.0])

    def numpy_all():
        numpy_dda_update(np.zeros((800, 800), np.float32), 0.05, origin, pose[:3, 3], pts[:, :2])

    def planar():
        OccupancyGrid(0.05, (-20.0, -20.0), 800, 800).integrate_planar(f.x, f.y, f.z, pose, **kw)

    def per_point():
        OccupancyGrid(0.05, (-20.0, -20.0), 800, 800).integrate(f.x, f.y, f.z, pose, **kw)

    def alloc():
        OccupancyGrid(0.05, (-20.0, -20.0), 800, 800)

    t_np = timed(numpy_all, 1, 5)
    t_alloc = timed(alloc, 50)
    t_pp = timed(per_point, 5, 9)
    t_pl = timed(planar, 50)
    line("numpy DDA, every point its own ray", t_np)
    line("glassrs integrate, every point its own ray", t_pp, t_np)
    line("glassrs integrate_planar, one ray per column", t_pl, t_np)
    line("  (of which a fresh 800×800 grid)", t_alloc)


if __name__ == "__main__":
    threads = os.environ.get("RAYON_NUM_THREADS", "all")
    print(f"{platform.machine()} {platform.processor() or ''}, RAYON_NUM_THREADS={threads}")
    bench_raycast()
    bench_update()
