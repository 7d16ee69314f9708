"""Grid updates from 2-D scans and from 16-line frames reduced to a planar scan."""

import math

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest
from glassrs.maps import OccupancyGrid


def test_scan_clears_marks_and_leaves_the_rest_unknown():
    g = OccupancyGrid(0.1, (-5.0, -5.0), 100, 100)
    # a wall x = 3.05 m seen by 41 beams over ±20°; one beam without a return, one at max range
    ang = np.deg2rad(np.linspace(-20, 20, 41))
    r = (3.05 / np.cos(ang)).astype(np.float32)
    r[5] = np.nan
    r[30] = 8.0
    n = g.integrate_scan(r, float(ang[0]), float(ang[1] - ang[0]), (0.0, 0.0, 0.0), max_range=4.0)
    assert n == 40
    occ = g.occupancy()
    i, j = g.cell(3.05, 0.0)
    assert occ[i, j] == round(100 * (1 - 1 / (1 + np.exp(0.85))))  # one hit: p = 0.7
    # cleared once by the scan, however many of its beams crossed the cell: p = 0.4
    assert occ[i, j - 10] == round(100 * (1 - 1 / (1 + np.exp(-0.4))))
    assert occ[i, j + 1] == -1 and occ[i, j + 5] == -1  # behind the wall: unknown
    # the max-range beam clears to 4 m and marks nothing; the NaN beam changes nothing
    a30, a5 = ang[30], ang[5]
    i30, j30 = g.cell(3.9 * np.cos(a30), 3.9 * np.sin(a30))
    assert occ[i30, j30] == 40
    nan = OccupancyGrid(0.1, (-5.0, -5.0), 100, 100)
    assert nan.integrate_scan(r[5:6], float(a5), 0.0, (0.0, 0.0, 0.0)) == 0
    assert (nan.occupancy() == -1).all()
    assert (occ >= 0).sum() < 0.2 * occ.size
    # one call changes a cell once: only -1, 40 (cleared) and 70 (an end cell) occur
    assert set(np.unique(occ)) <= {-1, 40, 70}
    # one beam alone: each crossed cell cleared once (p = 0.4), its end marked once (p = 0.7)
    one = OccupancyGrid(0.1, (-5.0, -5.0), 100, 100)
    one.integrate_scan(np.array([2.0], np.float32), 0.3, 0.0, (0.02, 0.03, 0.0))
    o = one.occupancy()
    assert sorted(np.unique(o)) == [-1, 40, 70]
    end = one.cell(0.02 + 2.0 * np.cos(0.3), 0.03 + 2.0 * np.sin(0.3))
    assert o[end] == 70 and (o == 70).sum() == 1
    assert (o == 40).sum() == len(
        one.traverse(0.02, 0.03, *(np.array([0.02, 0.03]) + 2.0 * np.array([np.cos(0.3), np.sin(0.3)])))
    ) - 1
    with pytest.raises(glassrs.InputError):
        g.integrate_scan(r, 0.0, np.nan, (0.0, 0.0, 0.0))
    with pytest.raises(glassrs.InputError):
        g.integrate_scan(r, 0.0, 0.01, (0.0, 0.0, 0.0), max_range=-1.0)


def test_planar_reduction_of_a_simulated_vlp16_frame():
    frames, truth = sim.scene("office_glass_wall").simulate("VLP-16", frames=1, seed=1000)
    f, pose = frames[0], truth.poses[0]
    band = (0.3, 1.5)
    kw = dict(z_min=band[0], z_max=band[1], max_range=30.0)
    g = OccupancyGrid(0.05, (-10.0, -10.0), 400, 400)
    rays = g.integrate_planar(f.x, f.y, f.z, pose, **kw)
    # independent selection: per column the in-band point nearest in x–y, cast one by one
    p = np.stack([f.x, f.y, f.z], -1).astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
    ok = np.isfinite(p).all(-1) & (p[..., 2] >= band[0]) & (p[..., 2] <= band[1])
    ok &= np.linalg.norm(np.stack([f.x, f.y, f.z], -1), axis=-1) <= 30.0
    d2 = np.where(ok, (p[..., 0] - pose[0, 3]) ** 2 + (p[..., 1] - pose[1, 3]) ** 2, np.inf)
    ring = np.argmin(d2, axis=0)
    cols = np.flatnonzero(np.isfinite(d2.min(0)))
    assert rays == len(cols) and rays > 0.9 * f.x.shape[1]
    ref = OccupancyGrid(0.05, (-10.0, -10.0), 400, 400)
    sel = (ring[cols], cols)
    ref.integrate(f.x[sel], f.y[sel], f.z[sel], pose, **kw)
    np.testing.assert_array_equal(g.log_odds, ref.log_odds)
    # far fewer rays than one per in-band point
    assert ok.sum() > 3 * rays
    # the true walls of the room are occupied where the beams end: every end cell is marked
    ends = p[sel]
    occ = g.occupancy()
    hit = [occ[g.cell(x, y)] for x, y in ends[:, :2] if g.cell(x, y) is not None]
    assert np.mean(np.array(hit) > 50) > 0.97
    with pytest.raises(glassrs.InputError):
        g.integrate_planar(f.x[:, :-1], f.y, f.z, pose)


def crossed_cells(res, origin, shape, x0, y0, x1, y1):
    """Every cell whose open square the segment meets over a positive length, and the cells of its
    two ends: a slab test of every cell of the grid."""
    h, w = shape
    lx = origin[0] + res * np.arange(w)[None, :]
    ly = origin[1] + res * np.arange(h)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ax, bx = (lx - x0) / (x1 - x0), (lx + res - x0) / (x1 - x0)
        ay, by = (ly - y0) / (y1 - y0), (ly + res - y0) / (y1 - y0)
    t0 = np.maximum(np.maximum(np.minimum(ax, bx), np.minimum(ay, by)), 0.0)
    t1 = np.minimum(np.minimum(np.maximum(ax, bx), np.maximum(ay, by)), 1.0)
    out = t0 < t1
    for x, y in ((x0, y0), (x1, y1)):
        j, i = int(np.floor((x - origin[0]) / res)), int(np.floor((y - origin[1]) / res))
        if 0 <= i < h and 0 <= j < w:
            out[i, j] = True
    return out


def test_a_scan_changes_each_cell_once_occupied_before_free():
    # the rule of OctoMap written plainly: per scan, the cells the beams cross and the end cells of
    # the beams with a return; each end cell gets l_occ once, each other crossed cell l_free once
    rng = np.random.default_rng(5)
    res, origin, shape = 0.05, (-2.0, -1.0), (70, 90)
    g = OccupancyGrid(res, origin, shape[1], shape[0])
    want = np.zeros(shape, np.float32)
    for scan in range(12):
        pose = (rng.uniform(-2.0, 2.5), rng.uniform(-1.0, 2.5), rng.uniform(0, 2 * np.pi))
        n = int(rng.integers(50, 300))
        ranges = rng.uniform(0.02, 3.5, n).astype(np.float32)
        ranges[rng.random(n) < 0.05] = np.nan
        a0, da = float(rng.uniform(-np.pi, 0)), float(2 * np.pi / n)
        free, occ = np.zeros(shape, bool), np.zeros(shape, bool)
        for k, r in enumerate(ranges.astype(np.float64)):
            if np.isnan(r) or r < 0.1:
                continue
            d = min(r, 3.0)
            a = pose[2] + a0 + k * da
            x1, y1 = pose[0] + d * math.cos(a), pose[1] + d * math.sin(a)
            free |= crossed_cells(res, origin, shape, pose[0], pose[1], x1, y1)
            c = g.cell(x1, y1)
            if r < 3.0 and c is not None:
                occ[c] = True
        inc = np.where(occ, np.float32(0.85), np.where(free, np.float32(-0.4), np.float32(0)))
        want = np.where(occ | free, np.clip(want + inc, np.float32(-5), np.float32(5)), want)
        g.integrate_scan(ranges, a0, da, pose, range_min=0.1, max_range=3.0)
        np.testing.assert_array_equal(g.log_odds, want, err_msg=f"scan {scan}")
    assert (want != 0).sum() > 0.5 * want.size
