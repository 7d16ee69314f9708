"""Grid updates from 2-D scans and from 16-line frames reduced to a planar scan."""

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
    assert 0 <= occ[i, j - 10] < 40  # cleared (by this beam and its neighbours)
    assert occ[i, j + 1] == -1 and occ[i, j + 5] == -1  # behind the wall: unknown
    # the max-range beam clears to 4 m and marks nothing; the NaN beam changes nothing
    a30, a5 = ang[30], ang[5]
    i30, j30 = g.cell(3.9 * np.cos(a30), 3.9 * np.sin(a30))
    assert 0 <= occ[i30, j30] < 50
    nan = OccupancyGrid(0.1, (-5.0, -5.0), 100, 100)
    assert nan.integrate_scan(r[5:6], float(a5), 0.0, (0.0, 0.0, 0.0)) == 0
    assert (nan.occupancy() == -1).all()
    assert (occ >= 0).sum() < 0.2 * occ.size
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
