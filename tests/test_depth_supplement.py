"""Map supplementation against the simulator's ground truth: a 10 × 6 m room split by a glass
partition at x = 6 m. The 2-D LiDAR's map has the glass free and the space behind it free; depth
images of the glass (the simulator's true masks) are repaired, reduced to planar scans and merged
(Eq. 6): the glass cells become occupied and the coverage path stays in front of the glass."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import coverage as gc
from glassrs import depth as gd
from glassrs import sim as gs
from glassrs.maps import OccupancyMap, grid_from_frames

RES = 0.05
ORIGIN = (-0.5, -0.5, 0.0)


def pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    t[:3, 3] = [x, y, z]
    return t


def scene() -> gs.Scene:
    return (
        gs.SceneBuilder("glass_partition").room((0, 0), (10, 6), 2.7).pane((6, 0.05), (6, 5.95), 2.5).build()
    )


def lidar_map(sc: gs.Scene) -> OccupancyMap:
    poses = [pose(x, y, 0.3, 0.0) for x in (1.5, 3.0, 4.5) for y in (1.5, 3.0, 4.5)]
    frames, _ = sc.simulate("UTM-30LX", poses=np.array(poses), seed=1)
    g = grid_from_frames(frames, poses, resolution=RES, bounds=(-0.5, -0.5, 10.5, 6.5), max_range=30.0)
    p = g.probability()
    return OccupancyMap(np.where(p > 0.65, 100, np.where(p < 0.35, 0, -1)).astype(np.int8), RES, ORIGIN)


def camera_views():
    return [pose(2.5, y, 0.4, yaw) for y in (0.8, 2.0, 3.0, 4.0, 5.2) for yaw in (0.0, 0.5, -0.5)]


def true_map(shape: tuple[int, int]) -> OccupancyMap:
    """Walls (0.1 m thick, centred on the room's edges) and the pane, rasterised from the scene."""
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    x = ORIGIN[0] + (xx + 0.5) * RES
    y = ORIGIN[1] + (yy + 0.5) * RES
    t = np.zeros(shape, np.int8)
    t[(x < 0.05) | (x > 9.95) | (y < 0.05) | (y > 5.95)] = 100
    t[np.abs(x - 6.0) < 0.05] = 100
    return OccupancyMap(t, RES, ORIGIN)


def glass_rows_occupied(m: OccupancyMap) -> float:
    """Share of the pane's rows (y in 0.5 … 5.5 m) with an occupied cell within a cell of x = 6 m."""
    j = int((6.0 - ORIGIN[0]) / RES)
    i0, i1 = int((0.5 - ORIGIN[1]) / RES), int((5.5 - ORIGIN[1]) / RES)
    return float(m.occupied[i0:i1, j - 1 : j + 2].any(axis=1).mean())


@pytest.fixture(scope="module")
def supplemented():
    sc = scene()
    lidar = lidar_map(sc)
    cam = gd.CameraModel.from_sim(gs.default_depth_camera())
    scans, errs = [], []
    for k, t in enumerate(camera_views()):
        img = sc.simulate_depth(t, seed=k)
        rep = gd.repair(img.depth_m, img.glass_mask)
        # the repaired depth of the pane's lower part (what the planar scan uses) is right
        low = (img.glass_mask > 0) & (np.arange(img.depth_m.shape[0])[:, None] > cam.cy)
        errs.append(np.abs(rep - img.true_depth_m)[low & (img.true_depth_m > 0)])
        scans.append(gd.to_scan(rep, cam, t, z_min=0.1, z_max=1.5, range_max=4.0))
    fixed, counts = gd.supplement(lidar, scans, epsilon=0.1)
    return lidar, fixed, counts, np.concatenate(errs)


def test_lidar_map_misses_the_glass(supplemented):
    lidar, _, _, _ = supplemented
    assert glass_rows_occupied(lidar) < 0.1  # measured 0.01: the beams pass through
    behind = lidar.free[int(1.0 / RES) : int(5.0 / RES), int(7.0 / RES) : int(9.5 / RES)]
    assert behind.mean() > 0.95  # and the room behind is mapped free


def test_glass_cells_become_occupied_where_the_pane_is(supplemented):
    lidar, fixed, counts, errs = supplemented
    assert np.median(errs) < 0.05  # repaired depth below the image centre, against the truth
    assert glass_rows_occupied(fixed) > 0.9  # measured 0.97
    added = fixed.occupied & ~lidar.occupied
    assert counts["cells_added"] == added.sum() > 100
    # the added cells lie on the pane or on a wall (within 2 cells = 10 cm, none beyond 3)
    truth = true_map(lidar.data.shape)
    ii, jj = np.nonzero(added)
    ti, tj = np.nonzero(truth.occupied)
    d = np.min(np.hypot(ii[:, None] - ti[None, :], jj[:, None] - tj[None, :]), axis=1)
    assert (d <= 1.0).mean() > 0.7  # measured 0.78
    assert (d <= 2.0).mean() > 0.95  # measured 0.96
    assert d.max() <= 3.0
    assert not (fixed.free & ~lidar.free).any()  # nothing becomes free


def test_coverage_before_and_after_supplementation(supplemented):
    lidar, fixed, _, _ = supplemented
    truth = true_map(lidar.data.shape)
    before = gc.evaluate(gc.plan(lidar, robot_radius=0.2, start=(1.0, 1.0)), lidar, truth)
    after = gc.evaluate(gc.plan(fixed, robot_radius=0.2, start=(1.0, 1.0)), fixed, truth)
    # before: the path sweeps the room behind the glass (measured WCR 45 %), after: none of it
    assert before["CP"] is True and before["WCR"] > 30.0
    assert after["CP"] is False and after["WCR"] <= 1.0
    assert after["coverage"] > 99.0
    assert after["OPN"] > before["OPN"] and after["CPL"] < before["CPL"]
