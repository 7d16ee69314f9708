"""Glass confidence maps (Jiang et al.) against the simulator's ground truth: the core's inference
against torch, sample accuracy and the grid-level shares on reporting seeds, the CLI end to end."""

import json
import struct

import glassrs
import glassrs.confmap as cm
import numpy as np
import pytest
from glassrs.cli import main
from glassrs.maps import OccupancyMap


def test_scores_and_pairing_by_hand():
    prob = np.array([[0.9, 0.2, np.nan], [0.6, 0.4, 0.1]], np.float32)
    cls = np.array([[1, 1, 1], [0, 0, -1]], np.int8)
    s = cm.score(prob, cls)
    assert (s.glass_right, s.nonglass_right) == (0.5, 0.5)
    assert (s.glass_cells, s.nonglass_cells) == (2, 2)
    assert s.glass_observed == pytest.approx(2 / 3) and s.histogram.sum() == 2
    np.testing.assert_array_equal(cm.nearest_scans([0.0, 0.1, 0.2], [0.04, 0.06, 0.5, -1.0]), [0, 1, 2, 0])
    occ = OccupancyMap(np.array([[100, 100, 0]], np.int8), 0.1)
    glass = OccupancyMap(np.array([[100, 0, 100]], np.int8), 0.1)
    np.testing.assert_array_equal(cm.glass_classes(occ, glass), [[1, 0, -1]])


def test_bad_model_files(tmp_path):
    p = tmp_path / "m.safetensors"
    header = json.dumps({"fc1.weight": {"dtype": "F32", "shape": [100, 3], "data_offsets": [0, 1200]}})
    p.write_bytes(struct.pack("<Q", len(header)) + header.encode() + b"\0" * 16)
    with pytest.raises(glassrs.FormatError, match="fc1.weight"):
        cm.load_model(p)
    p.write_bytes(b"\x05\0\0\0\0\0\0\0{}")
    with pytest.raises(glassrs.FormatError):
        cm.load_model(p)
    with pytest.raises(glassrs.SourceError):
        cm.load_model(tmp_path / "none.safetensors")


def test_core_inference_matches_torch(tmp_path):
    torch = pytest.importorskip("torch")
    from glassrs.confmap.model import build_net, save_weights, torch_probs

    torch.manual_seed(3)
    net = build_net()
    with torch.no_grad():  # larger weights than the initialisation: saturated and mixed outputs
        for prm in net.parameters():
            prm.mul_(3.0)
    path = save_weights(
        tmp_path / "m.safetensors", net, np.array([20000.0, 30.0, 4.0]), np.array([9000, 20, 3])
    )
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(0, 60000, 5000), rng.uniform(0, 90, 5000), rng.uniform(0.1, 30, 5000)])
    want = torch_probs(path, x)
    got = cm.load_model(path).probs(x[:, 0], x[:, 1], x[:, 2])
    assert got.dtype == np.float32 and got.shape == (5000,)
    assert np.abs(got - want).max() < 1e-5
    assert 0.05 < (want > 0.5).mean() < 0.95


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A classifier trained on tuning seeds 0 and 1 of the corridor (the CLI's steps)."""
    pytest.importorskip("torch")
    d = tmp_path_factory.mktemp("confmap")
    samples = []
    for seed in (0, 1):
        sd = d / f"sim{seed}"
        assert (
            main(
                [
                    "confmap",
                    "simulate",
                    "glass_corridor",
                    "--out",
                    str(sd),
                    "--seed",
                    str(seed),
                    "--every",
                    "4",
                ]
            )
            == 0
        )
        s = sd / "samples.npz"
        args = ["confmap", "samples", str(sd / "scans.npz"), "--poses", str(sd / "poses.tum")]
        args += ["--map", str(sd / "map.yaml"), "--glass-map", str(sd / "glass.yaml"), "--out", str(s)]
        assert main(args) == 0
        samples.append(str(s))
    model = d / "model.safetensors"
    assert (
        main(["confmap", "train", *samples, "--out", str(model), "--max-samples", "30000", "--epochs", "12"])
        == 0
    )
    return d, model


def test_sample_accuracy_and_grid_shares_on_reporting_seeds(trained, capsys):
    d, model = trained
    capsys.readouterr()
    cap = cm.simulate_capture("glass_corridor", seed=1000, every=2)
    s = cm.extract_samples(cap.scans, cap.pose_times, cap.poses, cap.map, cap.glass)
    p = cm.load_model(model).probs(s["intensity"], s["incidence_deg"], s["range_m"])
    acc = float(((p > 0.5) == (s["label"] == 1)).mean())
    assert acc >= 0.975, acc  # paper: 97.3 %
    res = {}
    for fusion in ("mean", "bayes"):
        b = cm.build_confidence(
            cap.scans, cap.pose_times, cap.poses, cap.map, cm.load_model(model), fusion=fusion
        )
        res[fusion] = cm.score(b.glass_prob(), cm.glass_classes(cap.map, cap.glass))
    # paper: 83 % of glass cells, 98 % of non-glass cells; the misses sit beside the metal frames
    assert res["mean"].glass_right >= 0.90 and res["mean"].nonglass_right >= 0.99, res["mean"]
    assert res["bayes"].glass_right >= 0.93 and res["bayes"].nonglass_right >= 0.99, res["bayes"]
    # the glass cells the scans can see: the near row of the pane (the far row lies behind it)
    assert res["mean"].glass_cells >= 250


def test_build_cli_outputs(trained, tmp_path, capsys):
    d, model = trained
    sd = tmp_path / "run"
    assert (
        main(["confmap", "simulate", "glass_corridor", "--out", str(sd), "--seed", "1001", "--every", "8"])
        == 0
    )
    capsys.readouterr()
    out = tmp_path / "out"
    args = [
        "confmap",
        "build",
        str(sd / "scans.npz"),
        "--poses",
        str(sd / "poses.tum"),
        "--map",
        str(sd / "map.yaml"),
    ]
    args += ["--model", str(model), "--out", str(out), "--glass-map", str(sd / "glass.yaml")]
    assert main(args) == 0
    rep = json.loads(capsys.readouterr().out)
    m = glassrs.maps.load_map(sd / "map.yaml")
    with np.load(out / "confidence.npz") as z:
        p = z["glass_prob"]
    assert p.shape == m.data.shape and p.dtype == np.float32
    assert np.isnan(p[~m.occupied]).all() and np.isfinite(p[m.occupied]).any()
    assert (out / "confidence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    k = glassrs.maps.load_map(out / "keepout.yaml")
    glass = glassrs.maps.load_map(sd / "glass.yaml")
    # the keepout mask covers the true glass it marks
    assert (glass.occupied[k.occupied]).mean() > 0.9 and k.occupied.sum() == rep["glass_cells"]
    assert rep["scores"]["nonglass_right"] >= 0.99
    with pytest.raises(SystemExit):
        main(["confmap", "build", str(sd / "scans.npz")])


SICK = [
    # file, scans (README: 140–175 each), beams, start °, step ° (datasheets: TiM 270° at 1/3°, LMS111
    # 270° at 0.5°, LMS511 190° at 1/6°), scan period s (TiM 15 Hz, LMS111 50 Hz, LMS511 25 Hz), RSSI
    ("20210113_tim871s_elephant.pcapng.json", 150, 811, -45.0, 1 / 3, 1 / 15, True),
    ("20210125-tim781s-scandata.pcapng.json", 140, 811, -45.0, 1 / 3, 1 / 15, True),
    ("20210302_lms111.pcapng.json", 175, 541, -45.0, 0.5, 1 / 50, False),
    ("20210302_lms511.pcapng.json", 174, 1141, -5.0, 1 / 6, 1 / 25, True),
]


@pytest.mark.parametrize("name,n,beams,start,step,period,rssi", SICK)
def test_real_sick_scans(shared_data, name, n, beams, start, step, period, rssi):
    from glassrs.confmap.sick import read_sick_json

    s = read_sick_json(shared_data("sick_scans", name))
    assert len(s) == n and s.ranges.shape[1] == beams
    assert np.rad2deg(s.angle_min) == pytest.approx(start) and np.rad2deg(s.angle_increment) == pytest.approx(
        step, abs=1e-4
    )
    assert np.median(np.diff(s.timestamp_s)) == pytest.approx(period, rel=0.02)
    assert np.isfinite(s.intensities).all() == rssi and (np.isnan(s.intensities).all() == (not rssi))
    assert 0.3 < np.nanmedian(s.ranges) < 3.0  # an indoor test bench


def test_real_scans_through_build(trained, shared_data, tmp_path, capsys):
    """No labels: the real TiM871S scans (a standing sensor) through `confmap build` with a map built
    from them; the Hokuyo bag has no intensities: a clear error."""
    from glassrs.confmap.sick import read_sick_json
    from glassrs.maps import OccupancyGrid
    from glassrs.trajectory import write_tum

    _, model = trained
    s = read_sick_json(shared_data("sick_scans", "20210113_tim871s_elephant.pcapng.json"))
    s.save(tmp_path / "scans.npz")
    g = OccupancyGrid(0.05, (-4.0, -4.0), 160, 160)
    for r in s.ranges:
        g.integrate_scan(r, s.angle_min, s.angle_increment, (0.0, 0.0, 0.0), max_range=10.0)
    p = g.probability()
    data = np.where(p > 0.65, 100, np.where(p < 0.25, 0, -1)).astype(np.int8)
    OccupancyMap(data, 0.05, (-4.0, -4.0, 0.0)).save(tmp_path / "map.yaml")
    poses = np.tile(np.eye(4), (len(s), 1, 1))
    write_tum(tmp_path / "poses.tum", s.timestamp_s, poses)
    out = tmp_path / "out"
    args = ["confmap", "build", str(tmp_path / "scans.npz"), "--poses", str(tmp_path / "poses.tum")]
    assert main([*args, "--map", str(tmp_path / "map.yaml"), "--model", str(model), "--out", str(out)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["scans"] == 150 and rep["cells_observed"] > 100
    print("TiM871S: cells observed", rep["cells_observed"], "flagged glass", rep["glass_cells"])
    bag = shared_data("hokuyo_scan_bag", "laser_scan_matcher_demo.bag")
    hs = cm.load_scans(bag)
    assert len(hs) == 360 and hs.ranges.shape[1] == 681
    write_tum(tmp_path / "h.tum", hs.timestamp_s, np.tile(np.eye(4), (len(hs), 1, 1)))
    args = [
        "confmap",
        "build",
        str(bag),
        "--poses",
        str(tmp_path / "h.tum"),
        "--map",
        str(tmp_path / "map.yaml"),
    ]
    assert main([*args, "--model", str(model), "--out", str(tmp_path / "h")]) == 1
    assert "no intensities" in capsys.readouterr().err
