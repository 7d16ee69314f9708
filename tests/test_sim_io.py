"""Simulator I/O: encoder → decoder round trip of simulated frames, the CLI, scene files, the
builder, the 2-D scanner and the depth camera."""

from __future__ import annotations

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest
from glassrs.cli import main
from hypothesis import given, settings
from hypothesis import strategies as st


@pytest.mark.parametrize("sensor", ["VLP-16", "RS-16"])
@pytest.mark.parametrize("mode", ["strongest", "dual"])
def test_pcap_round_trip_reproduces_the_frames(tmp_path, sensor, mode):
    frames, _ = sim.scene("double_glazing").simulate(sensor, frames=2, seed=3, return_mode=mode)
    p = tmp_path / "cap.pcap"
    assert glassrs.write_pcap(p, frames, sensor) > 0
    c = frames[0].columns
    back = [f for f in glassrs.read_pcap(p) if f.columns >= c]  # padding columns form stubs
    assert len(back) == len(frames)
    for a, b in zip(frames, back, strict=True):
        assert b.returns == a.returns
        for layer in range(a.returns):
            la, lb = a.layer(layer), b.layer(layer)
            ra, rb = la["range"], lb["range"][:, :c]
            np.testing.assert_array_equal(np.isfinite(ra), np.isfinite(rb))
            ok = np.isfinite(ra)
            assert np.max(np.abs(ra[ok] - rb[ok])) <= 0.002  # the packet's range quantum
            np.testing.assert_array_equal(la["intensity"][ok], lb["intensity"][:, :c][ok])
            for k in ("x", "y", "z"):
                assert np.max(np.abs(la[k][ok] - lb[k][:, :c][ok])) < 0.003
        d = (a.azimuth_deg - b.azimuth_deg[:c] + 180) % 360 - 180
        assert np.max(np.abs(d)) < 0.01


def test_cli_list_and_truth(tmp_path, capsys, monkeypatch):
    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == sim.list_scenes()
    t = tmp_path / "t.npz"
    cap = tmp_path / "c.pcap"
    rc = main(["sim", "two_panes", "--truth", str(t), "--out", str(cap), "--frames", "2", "--seed", "4"])
    assert rc == 0 and t.exists() and cap.stat().st_size > 0
    z = np.load(t)
    assert z["labels"].shape[0] == 2 and z["labels"].dtype == np.uint8
    assert z["pane_id"].dtype == np.int16 and z["glass_range_m"].dtype == np.float32
    assert z["trajectory_tum"].shape == (2, 8)
    # the same seed gives the same truth as the Python API
    _, truth = sim.scene("two_panes").simulate("VLP-16", frames=2, seed=4)
    np.testing.assert_array_equal(z["labels"], truth.labels)
    assert main(["sim", "no_such_scene", "--truth", str(t)]) == 1
    assert "error" in capsys.readouterr().err
    # no output named: the capture and the truth go to the current folder, named after the scene
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "two_panes", "--frames", "2"]) == 0
    assert "two_panes.pcap" in capsys.readouterr().err
    assert len(list(glassrs.open(tmp_path / "two_panes.pcap"))) == 2
    assert np.load(tmp_path / "two_panes.truth.npz")["labels"].shape[0] == 2


def test_scene_file_round_trip_and_errors(tmp_path):
    s = sim.scene("glass_corridor")
    p = tmp_path / "corridor.toml"
    s.save(p)
    s2 = sim.scene(str(p))
    assert s2.pane_count == s.pane_count
    a = s.simulate(frames=1, seed=1)[1]
    b = s2.simulate(frames=1, seed=1)[1]
    np.testing.assert_array_equal(a.labels, b.labels)
    j = tmp_path / "c.json"
    s.save(j)
    assert sim.load_scene(j).pane_count == s.pane_count
    bad = tmp_path / "bad.toml"
    bad.write_text('[[object]]\nkind = "box"\ncenter = [1, 0, 0]\nsize = [1, -2, 1]\n')
    with pytest.raises(glassrs.InputError, match=r"line 4.*size\[1\]"):
        sim.load_scene(bad)
    bad.write_text('[[object]]\nkind = "teapot"\n')
    with pytest.raises(glassrs.InputError, match="teapot"):
        sim.load_scene(bad)
    bad.write_text("[[object]\nkind = 1\n")
    with pytest.raises(glassrs.FormatError, match="line 1"):
        sim.load_scene(bad)
    with pytest.raises(glassrs.SourceError):
        sim.load_scene(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    ("text", "error", "pattern"),
    [
        # a value out of range, found after parsing: the line and column of the value
        (
            '{"object": [\n  {"kind": "box", "center": [1, 0, 0],\n   "size": [1, -2, 1]}\n]}',
            glassrs.InputError,
            r"line 3 column 16: object\[0\]: size\[1\]",
        ),
        (
            '{"object": [\n {"kind": "pane", "from": [0, 0], "to": [1, 0],\n  "height": 2, "glazing": 3}]}',
            glassrs.InputError,
            r"line 3 column 27: .*glazing",
        ),
        (
            '{\n "name": "x",\n "sensor": {"yaw_deg": "north"}\n}',
            glassrs.InputError,
            r"line 3 .*sensor\.yaw_deg",
        ),
        ('{"object": [\n  {"kind": "box", "centre": [0, 0, 0]}]}', glassrs.InputError, r"line 2 .*centre"),
        ('{"object": [\n  {"kind": "box",, }]}', glassrs.FormatError, r"line 2 column"),
    ],
)
def test_json_scene_errors_name_field_and_line(tmp_path, text, error, pattern):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(error, match=pattern):
        sim.load_scene(p)


def test_builder_geometry():
    b = sim.SceneBuilder("lab").sensor([0, 0, 1.0]).room([-4, -4], [4, 4], height=3.0)
    b.pane([2, -1], [2, 1], height=2.5, glazing=2, frame=0.05).cylinder([-2, 2], 0.1, 3.0)
    lab = b.build()
    assert lab.pane_count == 1
    _, t = lab.simulate("VLP-16", seed=0)
    # the beam straight ahead (elevation −1°, azimuth 0) meets the framed double pane: its second
    # sheet lies left of from → to (towards the sensor here), 0.016 + 0.006 m before the first,
    # whose mid-plane is x = 2: the near face is at 2 − 0.022 − 0.003
    c0 = int(np.argmin(np.abs((t.azimuth_deg[0] + 180) % 360 - 180)))
    assert t.pane_id[0, 7, c0] == 0
    assert abs(t.glass_range_m[0, 7, c0] * np.cos(np.deg2rad(1.0)) - 1.975) < 0.002
    with pytest.raises(glassrs.InputError, match="glazing"):
        sim.SceneBuilder().pane([0, 0], [1, 0], height=2, glazing=3).build()
    with pytest.raises(glassrs.InputError, match="radius"):
        sim.SceneBuilder().cylinder([0, 0], -1.0, 2.0).build()


def test_scanner_2d_frames():
    frames, t = sim.scene("glass_corridor").simulate("UTM-30LX", poses=np.array([[9.0, 0, 0.3, 0, 0, 0, 1]]))
    f = frames[0]
    assert f.shape == (1, 1081) and t.labels.shape == (1, 1, 1081)
    np.testing.assert_allclose(np.diff(f.azimuth_deg.astype(np.float64)) % 360, 0.25, atol=1e-4)
    assert np.nanmax(f.range) <= 30.0
    assert (t.labels == glassrs.Label.GLASS).any() and (t.labels == glassrs.Label.BEHIND_GLASS).any()
    assert f.intensity.max() > 255  # 16-bit scale


def test_depth_camera_holes_and_noise():
    b = sim.SceneBuilder("bottle").box([1.6, 0, 0], [0.1, 6, 6], reflectivity=0.6)
    b.pane([1.0, 0.6], [1.0, -0.2], height=2.0, base=-1.0)  # glass in front of part of the view
    img = b.build().simulate_depth(np.eye(4), camera="640x480", seed=2)
    g = img.glass_mask == 1
    assert g.any() and (~g).any()
    holes = (img.depth_m == 0) & g
    share = holes.sum() / g.sum()
    assert 0.29 <= share <= 0.77
    # through-glass depth is the wall's (1.55 m), not the glass's (≈ 1 m)
    through = g & (img.depth_m > 0)
    assert abs(np.median(img.depth_m[through]) - 1.55) < 0.02
    # outside glass: mm noise (σ = z²·0.08 / (615·0.05) ≈ 6 mm at 1.55 m)
    out = ~g & (img.depth_m > 0)
    err = img.depth_m[out] - img.true_depth_m[out]
    assert abs(np.std(err) - 1.55**2 * 0.08 / (615 * 0.05)) < 0.001
    with pytest.raises(glassrs.InputError, match="camera"):
        b.build().simulate_depth(np.eye(4), camera="4k")


def test_builder_names_non_finite_values():
    with pytest.raises(glassrs.InputError, match=r"object\[0\]\.size\[2\]"):
        sim.SceneBuilder().box([0, 0, 0], [1, 1, float("nan")]).build()


_TOKENS = [
    "[[object]]\n",
    'kind = "box"\n',
    'kind = "pane"\n',
    'kind = "wall"\n',
    'kind = "cylinder"\n',
    'kind = "curved_pane"\n',
    "center = [1, 0, 0.5]\n",
    "center = [1, 0]\n",
    "size = [1, 1, 1]\n",
    "size = [-1, 1e308, 0]\n",
    "from = [0, 0]\n",
    "to = [1, 0]\n",
    "to = [0, 0]\n",
    "height = 2\n",
    "height = -2\n",
    "radius = 0.1\n",
    "glazing = 2\n",
    "glazing = 300\n",
    "segments = 0\n",
    "start_deg = 0\nend_deg = 90\n",
    'material = "glass"\n',
    "reflectivity = 1.5\n",
    "nan = nan\n",
    "= =\n",
    "[sensor]\nposition = [0, 0, 1]\n",
    '"\n',
]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.sampled_from(_TOKENS), max_size=14))
def test_scene_files_never_crash(parts):
    text = "".join(parts)
    try:
        s = sim.Scene(glassrs._core.SimScene.from_toml(text))
    except glassrs.GlassrsError as e:
        assert isinstance(e, glassrs.InputError | glassrs.FormatError) and str(e)
        return
    assert s.pane_count >= 0
