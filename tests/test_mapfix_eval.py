"""The map-repair judge (``glassrs eval --mapfix``): the stops of the walk, a glass scene whose
LiDAR map the camera path repairs (against the simulator's true map), a scene without glass that
the camera must not spoil, a scene that raises, and the command line's errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from glassrs import mapfix_eval as me
from glassrs.cli import main
from glassrs.errors import InputError


def test_stops_keep_the_corners_and_the_step():
    wp = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.2]])
    s = me.stops(wp, 0.5)
    # 2 m in 4 steps of 0.5 m, 1.2 m in 3 steps of 0.4 m, the start and the corner included
    assert len(s) == 1 + 4 + 3
    np.testing.assert_allclose(s[0], wp[0])
    np.testing.assert_allclose(s[4], wp[1])
    np.testing.assert_allclose(s[-1], wp[2])
    steps = np.hypot(*np.diff(s, axis=0).T)
    np.testing.assert_allclose(steps, [0.5] * 4 + [0.4] * 3)


def test_true_map_marks_obstacles_voids_and_glass():
    from glassrs import sim

    # a 4 × 4 m floor (nothing beyond it: a void), a pane across it at x = 3 m, a 0.4 m box, and a
    # shelf board at 2.5 m, above the robot's heights
    sc = (
        sim.SceneBuilder("t")
        .box((2.0, 2.0, -0.05), (4.0, 4.0, 0.1))
        .pane((3.0, 0.0), (3.0, 4.0), 2.0)
        .box((1.02, 3.03, 0.5), (0.4, 0.4, 1.0))
        .box((2.0, 1.0, 2.5), (0.5, 0.5, 0.05))
        .build()
    )
    m, glass = me.true_map(sc, (0.05, 2.0), 0.1, (-1.0, -1.0), 70, 70)
    x, y = m.cell_centers()
    inside = (x > 0) & (x < 4) & (y > 0) & (y < 4)
    on_pane = np.abs(x - 3.0) < 0.1
    # a cell is occupied when its square meets the box (no edge of one on the other's)
    on_box = (np.abs(x - 1.02) < 0.25) & (np.abs(y - 3.03) < 0.25)
    np.testing.assert_array_equal(m.occupied[~inside], True)  # the void
    np.testing.assert_array_equal(glass, inside & on_pane)
    np.testing.assert_array_equal(m.occupied[inside], (on_pane | on_box)[inside])
    # the lattice of stops: every lattice point before the pane whose clearance to the occupied
    # cells (brute force, between cell centres) is at least 0.4 m + half a cell, none behind it
    st = me.explore_stops(m, (0.5, 0.5), 1.0, 0.4)
    ox, oy = x[m.occupied], y[m.occupied]
    want = {
        (round(px, 2), round(py, 2))
        for px in np.arange(-0.45, 5.6, 1.0)
        for py in np.arange(-0.45, 5.6, 1.0)
        if px < 3.0 and np.hypot(ox - px, oy - py).min() >= 0.45 - 1e-9
    }
    assert {(round(a, 2), round(b, 2)) for a, b in st} == want and len(want) >= 4
    assert me.explore_stops(m, (0.5, 0.5), 0.0, 0.4).shape == (0, 2)


@pytest.fixture(scope="module")
def door():
    # a tuning seed: a corridor closed by a glass door, the corridor going on behind it
    return me.run_scene("glass_door", 1)


def test_the_lidar_map_misses_the_door_and_the_camera_closes_it(door):
    r = door
    assert r.error is None, r.traceback
    # 15 stops along the walk and the lattice's stops in the reachable corridor, 8 headings each
    assert r.stops > 15 and r.images == 8 * r.stops
    # the 2-D LiDAR's map has the glass door mostly free: the coverage path sweeps the corridor
    # behind it (measured: 53.8 % of the glass cells occupied, WCR 47 %, CP +)
    assert r.before["glass_cells"] < 65.0
    assert r.before["CP"] is True and r.before["WCR"] > 30.0
    # repaired depth merged in: the door is closed, nothing of the path lies behind it
    # (measured: 73.5 % of the glass cells, WCR 0, CP −)
    assert r.after["glass_cells"] > 70.0
    assert r.after["CP"] is False and r.after["WCR"] <= 1.0
    assert r.after["coverage"] > 98.0
    assert r.after["OPN"] > r.before["OPN"] and r.after["CPL"] < r.before["CPL"]
    assert r.glass_in_range == 100.0  # the walk ends 0.8–1.5 m before the door


def test_without_glass_the_camera_does_not_cut_the_map():
    r = me.run_scene("hard_negatives", 2)
    assert r.error is None, r.traceback
    assert np.isnan(r.before["glass_cells"]) and np.isnan(r.glass_in_range)
    # the LiDAR map misses what lies below or above its scan line (table tops: measured WCR 2.0 %,
    # CP +); the camera adds those obstacles and never cuts the reachable space off (measured WCR
    # 0.97 %, CP −, 98.5 % of the truly reachable area covered)
    assert r.before["WCR"] < 3.0
    assert r.after["CP"] is False and r.after["WCR"] <= 1.5
    assert r.after["coverage"] > 97.5


def test_a_scene_that_raises_is_reported_with_family_and_seed(monkeypatch):
    def boom(name, seed):
        raise RuntimeError(f"no building {name} {seed}")

    monkeypatch.setattr(me._sim, "family", boom)
    rep = me.evaluate(["glass_door"], [7, 8], workers=1, progress=False)
    assert [(e.family, e.seed) for e in rep.errors] == [("glass_door", 7), ("glass_door", 8)]
    assert "no building glass_door 7" in rep.errors[0].error
    assert "error in glass_door seed 8" in rep.table()


def test_bad_inputs_name_what_is_wrong(capsys):
    with pytest.raises(InputError, match="families"):
        me.evaluate(["no_such_family"], [0])
    with pytest.raises(InputError, match="seeds"):
        me.evaluate(["glass_door"], "5-3")
    with pytest.raises(InputError, match="step_m"):
        me.evaluate(["glass_door"], [0], protocol=me.Protocol(step_m=0.0))
    with pytest.raises(InputError, match="explore_m"):
        me.evaluate(["glass_door"], [0], protocol=me.Protocol(explore_m=float("nan")))
    with pytest.raises(InputError, match="headings"):
        me.evaluate(["glass_door"], [0], protocol=me.Protocol(headings=0))
    assert main(["eval", "--mapfix", "--method", "ring", "--families", "glass_door", "--seeds", "0"]) == 1
    assert "--method" in capsys.readouterr().err
    assert main(["eval", "--mapfix", "--no-grid", "--families", "glass_door", "--seeds", "0"]) == 1
    assert "--no-grid" in capsys.readouterr().err


def test_cli_prints_the_table_and_writes_json(tmp_path, capsys, door, monkeypatch):
    # the scene of the fixture stands in for the run (the protocol is tested above)
    monkeypatch.setattr(me, "run_scene", lambda f, s, p=None: door)
    out = tmp_path / "m.json"
    argv = ["eval", "--mapfix", "--families", "glass_door", "--seeds", "1", "--workers", "1"]
    assert main([*argv, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "glass_door" in text and "WCR %" in text and "→" in text
    d = json.loads(out.read_text())
    row = d["table"][0]
    assert row["family"] == "glass_door" and row["scenes"] == 1
    assert row["before"]["CP"] == 1 and row["after"]["CP"] == 0
    assert row["before"]["ok"] == 0 and row["after"]["ok"] == 1
    assert row["after"]["WCR"] == pytest.approx(door.after["WCR"], abs=1e-9)
    assert d["protocol"]["headings"] == 8
