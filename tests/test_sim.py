"""The simulator's API, geometry against analytic formulas, and determinism."""

from __future__ import annotations

import os
import subprocess
import sys

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest

VLP16_EL = np.arange(-15.0, 16.0, 2.0)


def wall_scene(distance: float = 5.0, reflectivity: float = 0.5, pane_at: float | None = None, **pane_kw):
    """A large wall facing the sensor at x = distance (front face), no floor or ceiling."""
    b = sim.SceneBuilder("wall").sensor([0.0, 0.0, 0.0])
    b.box([distance + 0.05, 0.0, 0.0], [0.1, 40.0, 40.0], reflectivity=reflectivity)
    if pane_at is not None:
        b.pane([pane_at, 10.0], [pane_at, -10.0], height=20.0, base=-10.0, **pane_kw)
    return b.build()


def test_builtin_scenes_listed_and_built():
    names = sim.list_scenes()
    for n in [
        "office_glass_wall",
        "double_glazing",
        "two_panes",
        "glass_parapet",
        "curved_acrylic",
        "glass_corridor",
    ]:
        assert n in names
        assert sim.scene(n).pane_count >= 1
    with pytest.raises(glassrs.InputError, match="office_glass_wall"):
        sim.scene("no_such_scene")


def test_shapes_and_frame_layout():
    frames, truth = sim.scene("office_glass_wall").simulate("VLP-16", frames=2, seed=1)
    assert len(frames) == 2
    f = frames[0]
    assert isinstance(f, glassrs.Frame)
    r, c = f.shape
    assert r == 16 and 1790 <= c <= 1810
    assert truth.labels.shape == (2, r, c) and truth.labels.dtype == np.uint8
    assert truth.range_m.dtype == np.float32 and truth.glass_range_m.dtype == np.float32
    assert truth.pane_id.dtype == np.int16
    assert truth.azimuth_deg.shape == (2, c) and truth.elevation_deg.shape == (r,)
    assert truth.timestamp_s.shape == (2,) and truth.poses.shape == (2, 4, 4)
    np.testing.assert_array_equal(truth.range_m[0], f.range)
    np.testing.assert_allclose(truth.elevation_deg, VLP16_EL)
    np.testing.assert_allclose(f.elevation_deg, VLP16_EL)
    # VLP-16 timing: 55.296 µs per firing, 2.304 µs between lasers, ids interleaved by elevation
    laser_id = np.array([2 * i if i < 8 else 2 * (i - 8) + 1 for i in range(16)])
    want = np.arange(c)[None, :] * 55.296e-6 + laser_id[:, None] * 2.304e-6
    np.testing.assert_allclose(f.time_offset, want, rtol=0, atol=1e-7)
    # azimuth steps of 360°·10 Hz·55.296 µs, decreasing (clockwise rotation)
    step = np.diff(f.azimuth_deg.astype(np.float64))
    step = (step + 180) % 360 - 180
    np.testing.assert_allclose(step, -360 * 10 * 55.296e-6, atol=1e-3)
    labels = set(np.unique(truth.labels).tolist())
    assert {glassrs.Label.OPAQUE, glassrs.Label.BEHIND_GLASS} <= labels
    # glass truth: pane id and glass range present exactly together
    has_pane = truth.pane_id >= 0
    assert has_pane.any()
    np.testing.assert_array_equal(has_pane, np.isfinite(truth.glass_range_m))
    # a point that passed glass lies behind it: its true range exceeds the true glass range
    bg = truth.labels == glassrs.Label.BEHIND_GLASS
    assert np.all(truth.glass_range_m[bg] < truth.true_range_m[bg])


def test_range_to_plane_matches_analytic_formula():
    d = 5.0
    s = wall_scene(d)
    frames, truth = s.simulate("VLP-16", poses=np.eye(4)[None], seed=2)
    f = frames[0]
    # exact per-laser azimuth: the laser fires (slot · 2.304 µs) after the column start
    laser_id = np.array([2 * i if i < 8 else 2 * (i - 8) + 1 for i in range(16)])
    az = f.azimuth_deg[None, :] - 360 * 10 * laser_id[:, None] * 2.304e-6
    el = np.deg2rad(VLP16_EL)[:, None]
    cosang = np.cos(el) * np.cos(np.deg2rad(az))
    front = cosang > 0.5  # beams that meet the wall at < 60° from its normal
    want = d / cosang[front]
    np.testing.assert_allclose(truth.true_range_m[0][front], want, rtol=0, atol=2e-4)
    # measured ranges scatter around it with the model's few-mm noise
    err = f.range[front] - want
    assert abs(np.nanmean(err)) < 0.002 and np.nanstd(err) < 0.03
    # x of every point on the wall is the wall's distance
    assert np.nanmax(np.abs(f.x[front] - d)) < 0.05
    assert not (truth.pane_id >= 0).any()


def test_deterministic_for_seed_and_different_across_seeds():
    s = sim.scene("two_panes")
    a = s.simulate("VLP-16", frames=1, seed=11)[1]
    b = s.simulate("VLP-16", frames=1, seed=11)[1]
    c = s.simulate("VLP-16", frames=1, seed=12)[1]
    np.testing.assert_array_equal(a.range_m, b.range_m)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert not np.array_equal(np.nan_to_num(a.range_m), np.nan_to_num(c.range_m))
    # the geometry truth does not depend on the seed
    np.testing.assert_array_equal(a.glass_range_m, c.glass_range_m)


def test_thread_count_does_not_change_the_result():
    code = (
        "import glassrs.sim as s, hashlib;"
        "f,t=s.scene('glass_corridor').simulate('VLP-16',frames=1,seed=5);"
        "print(hashlib.sha256(t.range_m.tobytes()+t.labels.tobytes()+f[0].intensity.tobytes()).hexdigest())"
    )
    out = []
    for n in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=n)
        out.append(
            subprocess.run(
                [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
            ).stdout
        )
    assert out[0] == out[1] and len(out[0]) > 10


def test_poses_as_tum_rows_and_matrices_agree(tmp_path):
    s = sim.scene("office_glass_wall")
    yaw = np.deg2rad(30)
    m = np.eye(4)
    m[:3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    m[:3, 3] = [0.5, -0.2, 0.9]
    q = [0, 0, np.sin(yaw / 2), np.cos(yaw / 2)]
    a = s.simulate("VLP-16", poses=m[None], seed=3)[1]
    b = s.simulate("VLP-16", poses=np.array([[0.5, -0.2, 0.9, *q]]), seed=3)[1]
    np.testing.assert_allclose(np.nan_to_num(a.true_range_m), np.nan_to_num(b.true_range_m), atol=1e-4)
    c = s.simulate("VLP-16", poses=np.array([[2.5, 0.5, -0.2, 0.9, *q]]), seed=3)[1]
    np.testing.assert_array_equal(c.timestamp_s, [2.5])
    np.testing.assert_allclose(np.nan_to_num(c.true_range_m), np.nan_to_num(b.true_range_m), atol=1e-4)
    p = tmp_path / "traj.txt"
    sim.write_tum(p, [0.25], m[None])
    t, poses = sim.read_tum(p)
    np.testing.assert_allclose(t, [0.25])
    np.testing.assert_allclose(poses[0], m, atol=1e-12)


def test_bad_inputs_raise_input_errors():
    s = sim.scene("office_glass_wall")
    with pytest.raises(glassrs.InputError, match="sensor"):
        s.simulate("HDL-64")
    with pytest.raises(glassrs.InputError, match="poses"):
        s.simulate(poses=np.zeros((2, 3)))
    with pytest.raises(glassrs.InputError, match="rigid"):
        s.simulate(poses=np.ones((1, 4, 4)))
    with pytest.raises(glassrs.InputError, match="return_mode"):
        s.simulate(return_mode="first")
    with pytest.raises(glassrs.InputError, match="no_such"):
        s.simulate(physics={"no_such": 1.0})
    with pytest.raises(glassrs.InputError, match="refractive_index"):
        s.simulate(physics={"refractive_index": 0.5})


def test_truth_npz_round_trip(tmp_path):
    _, t = sim.scene("double_glazing").simulate("RS-16", frames=1, seed=4)
    p = tmp_path / "truth.npz"
    t.save_npz(p)
    z = np.load(p)
    for k in ["labels", "range_m", "glass_range_m", "pane_id", "azimuth_deg", "elevation_deg", "timestamp_s"]:
        assert k in z
    assert z["labels"].dtype == np.uint8 and z["pane_id"].dtype == np.int16
    assert z["trajectory_tum"].shape == (1, 8)
    back = sim.Truth.load_npz(p)
    np.testing.assert_array_equal(back.labels, t.labels)
    assert back.sensor == "RS-16"
