"""Coverage paths and the map metrics on analytic maps: a rectangular room (lanes, length and
coverage known in closed form) and a room whose glass wall is missing from the map."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import coverage as gc
from glassrs.errors import InputError
from glassrs.maps import OccupancyMap

RES = 0.1


def room(w: int, h: int) -> np.ndarray:
    d = np.zeros((h, w), np.int8)
    d[0, :] = d[-1, :] = d[:, 0] = d[:, -1] = 100
    return d


def test_rectangle_room_lanes_length_and_full_coverage():
    # interior 4.0 × 2.0 m; radius 0.2 m (+ half a cell): the centre stays ≥ 3 cells from a wall,
    # free columns 3…38 and rows 3…18; lanes ≤ 4 cells apart: 10 lanes of 1.5 m joined by steps
    # adding up to the 3.5 m between the first and last lane
    m = OccupancyMap(room(42, 22), RES, (0.0, 0.0, 0.0))
    p = gc.plan(m, robot_radius=0.2, lane_spacing=0.4, start=(0.35, 0.35))
    assert p.cells == 1
    assert p.reachable_cells == 36 * 16
    assert p.length == pytest.approx(10 * 1.5 + 3.5, abs=1e-9)
    lanes = np.unique(np.round(p.xy[:, 0], 6))
    assert len(lanes) == 10 and np.diff(lanes).max() <= 0.4 + 1e-9
    met = gc.evaluate(p, m, m, robot_radius=0.2)
    assert met["CPL"] == pytest.approx(p.length)
    assert met["WCR"] == 0.0 and met["CP"] is False
    assert met["coverage"] == 100.0
    assert met["OPN"] == 2 * 42 + 2 * 20
    assert met["GOR"] == 100.0


def test_obstacle_in_the_middle_splits_the_sweep_and_is_avoided():
    d = room(60, 40)
    d[15:25, 25:35] = 100  # a pillar
    m = OccupancyMap(d, RES, (0.0, 0.0, 0.0))
    p = gc.plan(m, robot_radius=0.15, start=(0.5, 0.5))
    assert p.cells >= 4  # before, below, above and after the pillar
    met = gc.evaluate(p, m, m, robot_radius=0.15)
    assert not met["CP"] and met["collision_m"] == 0.0
    assert met["WCR"] < 0.5  # only corner cuts of the joins between lanes
    assert met["coverage"] > 99.0


def glass_office():
    """A 10 × 6 m room; a glass wall at x = 6 m closes off the part behind it (x > 6 m). The LiDAR
    map lacks the glass (its cells free, the space behind mapped free through it)."""
    truth = room(100, 60)
    truth[:, 60] = 100  # the glass wall, column 60
    lidar = truth.copy()
    lidar[1:-1, 60] = 0
    return OccupancyMap(lidar, RES, (0.0, 0.0, 0.0)), OccupancyMap(truth, RES, (0.0, 0.0, 0.0))


def test_glass_wall_missing_from_the_map_wcr_and_cp():
    lidar, truth = glass_office()
    before = gc.plan(lidar, robot_radius=0.2, start=(1.0, 1.0))
    mb = gc.evaluate(before, lidar, truth, robot_radius=0.2)
    assert mb["CP"] is True
    assert mb["collision_m"] > 0
    # the path covers the whole room: free columns for the centre 3…96 on the map, truly reachable
    # 3…57; 25 lanes ≤ 4 cells apart at 3 + round(k·93/24), each 53 cells long (rows 3…56), joined
    # by steps adding up to 93 cells. Outside: the lanes past column 57 and the steps past the
    # edge of column 57 (x = 58 cells) up to the last lane's centre (96.5)
    cols = 3 + (np.arange(25) * 93 + 12) // 24
    outside = (cols > 57).sum() * 53 + (96.5 - 58.0)
    assert mb["WCR"] == pytest.approx(100 * outside / (25 * 53 + 93), abs=0.5)
    after = gc.plan(truth, robot_radius=0.2, start=(1.0, 1.0))
    ma = gc.evaluate(after, truth, truth, robot_radius=0.2)
    assert ma["CP"] is False and ma["WCR"] == 0.0
    assert ma["CPL"] < mb["CPL"]
    assert ma["OPN"] == mb["OPN"] + 58


def test_path_files_and_picture(tmp_path):
    m = OccupancyMap(room(42, 22), RES, (0.0, 0.0, 0.0))
    p = gc.plan(m, robot_radius=0.2, start=(0.35, 0.35))
    p.save(tmp_path / "path.csv")
    xy = np.loadtxt(tmp_path / "path.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(xy, p.xy, atol=1e-4)
    p.save(tmp_path / "path.tum", speed=0.5)
    tum = np.loadtxt(tmp_path / "path.tum")
    assert tum.shape == (len(p.xy), 8)
    assert tum[-1, 0] == pytest.approx(p.length / 0.5, rel=1e-5)
    np.testing.assert_allclose(np.hypot(tum[:, 6], tum[:, 7]), 1.0, atol=1e-6)
    out = gc.render(m, p, tmp_path / "p.png", scale=3)
    PIL = pytest.importorskip("PIL.Image")
    with PIL.open(out) as im:
        assert im.size == (42 * 3, 22 * 3)
        a = np.asarray(im)
    assert (a == (230, 180, 0)).all(axis=2).sum() > 100


def test_bad_input_is_a_clear_error():
    m = OccupancyMap(room(42, 22), RES, (0.0, 0.0, 0.0))
    with pytest.raises(InputError, match="robot_radius"):
        gc.plan(m, robot_radius=-1.0)
    with pytest.raises(InputError, match="start"):
        gc.plan(m, start=(100.0, 0.0))
    with pytest.raises(InputError, match="free space"):
        gc.plan(m, robot_radius=5.0)
    other = OccupancyMap(room(40, 22), RES, (0.0, 0.0, 0.0))
    p = gc.plan(m)
    with pytest.raises(InputError, match="truth"):
        gc.evaluate(p, m, other)
    with pytest.raises(InputError, match="OccupancyMap"):
        gc.plan(np.zeros((4, 4)))
