"""The streaming pipeline against the simulator's truth: fused labels, the glass map, loopback UDP,
the rerun recording read back by rerun's own reader, a real capture, bad input mid-stream."""

import json
import socket
import subprocess
import sys
import threading
import time

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs import sim
from glassrs.metrics import Counts, frame_counts, rates
from glassrs.pipeline import Pipeline, run


def simulate(scene, frames, seed):
    fs, truth = sim.scene(scene).simulate("VLP-16", frames=frames, seed=seed)
    return fs, truth


def score(results, truth, which=None):
    total = Counts()
    for k, r in enumerate(results):
        c = truth.labels.shape[2]
        if which is None:
            lab, rng = r.detection.labels, r.detection.range_m
        else:
            i = r.cue_names.index(which)
            lab, rng = r.cue_labels[i], r.cue_range[i]
        total += frame_counts(
            lab[:, :c],
            rng[:, :c],
            truth.labels[k],
            truth.range_m[k],
            truth.glass_range_m[k],
            truth.pane_id[k],
        )
    return rates(total)


def test_fused_labels_and_maps_on_the_office_walk():
    frames, truth = simulate("office_glass_wall", 12, 1001)
    pipe = Pipeline()
    results = [pipe.process(f, p) for f, p in zip(frames, truth.poses, strict=True)]
    fused = score(results, truth)
    # measured 99.4 % / 99.98 %: the fusion keeps what the best single cue finds
    assert fused["through_glass_detected"] > 0.98
    assert fused["other_rejected"] > 0.999
    assert fused["rmsd_m"] < 0.02
    gm = pipe.glass_map()
    assert gm is not None and gm.panes
    # the pane of the scene stands at x = 3 m, y in [0.25, 1.75]: fitted panes lie on it and cover it
    # to a cell (0.1 m) of its ends
    on = [q for q in gm.panes if abs(q["a"][0] - 3.0) < 0.05 and abs(q["b"][0] - 3.0) < 0.05]
    assert on
    ys = np.linspace(0.35, 1.65, 14)
    covered = [any(min(q["a"][1], q["b"][1]) <= y <= max(q["a"][1], q["b"][1]) for q in on) for y in ys]
    assert all(covered)
    occ = pipe.occupancy()
    i, j = occ.world_to_cell(np.full(10, 3.0), np.linspace(0.4, 1.6, 10))
    # the corrected points end on the pane: its cells are occupied in the map
    assert (occ.data[i, j] >= 65).mean() > 0.8


def test_a_known_pane_labels_later_beams_the_single_frame_cues_miss():
    # walking along glass side panels: at grazing incidence no single-frame cue fires
    frames, truth = simulate("glass_corridor", 30, 1002)
    pipe = Pipeline()
    results = [pipe.process(f, p) for f, p in zip(frames, truth.poses, strict=True)]
    ring = score(results, truth, "ring")
    fused = score(results, truth)
    assert fused["through_glass_detected"] > ring["through_glass_detected"] + 0.2


def test_no_pose_no_maps_and_bad_frames_are_counted():
    frames, truth = simulate("office_glass_wall", 4, 1003)
    pipe = Pipeline()
    f = frames[0]
    bare = glassrs.Frame(f.range, f.azimuth_deg, f.elevation_deg, intensity=f.intensity)  # no pose
    r = pipe.process(bare)
    assert (r.detection.labels == glassrs.Label.BEHIND_GLASS).sum() > 100  # its own cues label it
    assert not r.mapped and pipe.glass_map() is None and pipe.occupancy() is None
    bad_pose = np.eye(4)
    bad_pose[0, 0] = np.nan
    far = np.array(truth.poses[3])
    far[0, 3] += 50.0  # a pose far off: counted, shown, and the stream goes on
    poses = [truth.poses[0], bad_pose, truth.poses[2], far]
    it = iter(poses)
    stats = run(Pipeline(), frames, poses=lambda f: next(it), progress=False)
    assert stats.frames == 3 and stats.bad_frames == 1 and "pose" in stats.errors[0]
    assert stats.pose_jumps == 1 and "1 pose jumps" in stats.line()
    s = stats.summary()
    assert s["frames"] == 3 and s["latency_ms"]["max"] >= s["latency_ms"]["p50"] > 0
    with pytest.raises(glassrs.InputError, match="method"):
        Pipeline(["nope"])
    with pytest.raises(glassrs.InputError, match="params"):
        Pipeline(["ring"], params={"dual": {}})


def test_realtime_replay_drops_late_frames_visibly():
    frames, _ = simulate("office_glass_wall", 6, 1004)

    class Slow(Pipeline):
        def process(self, frame, pose=None, index=None):
            time.sleep(0.05)
            return super().process(frame, pose, index)

    # frames offered every 10 ms to a pipeline that takes 50 ms: most are dropped, and counted
    stats = run(Slow(["ring"]), frames, realtime=True, rate_hz=100.0, queue_frames=1, progress=False)
    assert stats.dropped > 0 and stats.frames + stats.dropped == len(frames)


def test_loopback_udp_stream_is_labelled_like_the_truth():
    frames, truth = simulate("office_glass_wall", 5, 1005)
    packets = [p for f in frames for p in glassrs.encode_packets(f, "VLP-16")]
    port_probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    port_probe.bind(("127.0.0.1", 0))
    port = port_probe.getsockname()[1]
    port_probe.close()
    src = glassrs.open(f"udp://127.0.0.1:{port}", idle_timeout=1.0)

    def send():
        time.sleep(0.3)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for i, p in enumerate(packets):
                s.sendto(bytes(p), ("127.0.0.1", port))
                if i % 20 == 19:
                    time.sleep(0.002)

    th = threading.Thread(target=send)
    th.start()
    results = []
    run(Pipeline(["ring"], glass_map=False), src, on_result=lambda r, f: results.append(r), progress=False)
    th.join()
    # the decoder splits at the wrap of the azimuth: whole rotations arrive as frames
    assert len(results) >= 3
    behind = [int((r.detection.labels == glassrs.Label.BEHIND_GLASS).sum()) for r in results]
    true_behind = int((truth.labels[1] == glassrs.Label.BEHIND_GLASS).sum())
    assert max(behind) > 0.9 * true_behind


def test_cli_writes_outputs_and_a_rerun_recording(tmp_path):
    pytest.importorskip("rerun")
    out = tmp_path / "run"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "glassrs",
            "stream",
            "sim:office_glass_wall",
            "--frames",
            "8",
            "--out",
            str(out),
            "--rerun",
            str(out / "run.rrd"),
            "--clouds",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert "fused" in res.stdout
    stats = json.loads((out / "stats.json").read_text())
    assert stats["frames"] == 8 and stats["dropped_frames"] == 0 and stats["latency_ms"]["p99"] > 0
    z = np.load(out / "detections.npz")
    assert z["labels"].shape[0] == 8 and z["poses"].shape == (8, 4, 4)
    assert (z["labels"] == glassrs.Label.BEHIND_GLASS).any()
    for name in (
        "map.yaml",
        "map.pgm",
        "keepout.yaml",
        "keepout.pgm",
        "glass_map.npz",
        "trajectory.tum",
        "map.png",
    ):
        assert (out / name).exists(), name
    assert len(list((out / "clouds").glob("*.ply"))) == 8
    assert (out / "clouds" / "000000.ply").read_bytes().startswith(b"ply\nformat binary_little_endian")
    # rerun's own reader: the entity tree and one latency sample per frame
    rrd = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "print", "-v", str(out / "run.rrd")],
        capture_output=True,
        text=True,
        check=False,
        env={"RERUN_ANALYTICS": "0", "PATH": ""},
    )
    assert rrd.returncode == 0, rrd.stderr
    text = rrd.stdout
    for entity in (
        "/world/sensor/points",
        "/world/sensor/reconstructed",
        "/world/glass/panes",
        "/world/map/occupancy",
        "/world/map/glass",
        "/world/trajectory",
        "/stats/latency_ms",
    ):
        assert entity in text, entity
    rows = sum(
        int(line.split(" with ")[1].split(" rows")[0])
        for line in text.splitlines()
        if line.startswith("Chunk(") and line.rstrip().endswith("/stats/latency_ms@Scalars:scalars]")
    )
    assert rows == 8
    bad = subprocess.run(
        [sys.executable, "-m", "glassrs", "stream", "sim:office_glass_wall", "--cues", "ring,nope"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode != 0 and "--cues" in bad.stderr


def test_real_capture_replays_without_poses():
    path = data_path("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap")
    results = []
    stats = run(Pipeline(), glassrs.open(str(path)), on_result=lambda r, f: results.append(r), progress=False)
    assert stats.frames == len(results) > 0 and stats.bad_frames == 0
    assert stats.source.get("packets", 0) > 0  # the decoder's counters reach the stats
    flagged = sum(int(np.isin(r.detection.labels, (2, 3)).sum()) for r in results)
    returns = sum(int((r.detection.labels != 0).sum()) for r in results)
    # an ordinary scene: the fused pipeline flags no more than the ring filter alone does there
    ring = sum(int(np.isin(r.cue_labels[r.cue_names.index("ring")], (2, 3)).sum()) for r in results)
    assert flagged / returns < 0.2 and flagged >= ring


def test_cli_config_file_sets_the_fusion(tmp_path):
    cfg = tmp_path / "precise.json"
    cfg.write_text('{"fusion": {"weights": {"ring": 0.3}}}')
    ok = subprocess.run(
        [
            sys.executable,
            "-m",
            "glassrs",
            "stream",
            "sim:office_glass_wall",
            "--frames",
            "3",
            "--config",
            str(cfg),
            "--cues",
            "ring",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0, ok.stderr
    # the ring filter alone never passes the threshold at weight 0.3 (0.3 · p ≤ 0.3)
    fused = [line for line in ok.stdout.splitlines() if line.startswith("fused")][0]
    assert fused.split()[1] == "0.0%"
    cfg.write_text('{"cues": []}')
    bad = subprocess.run(
        [sys.executable, "-m", "glassrs", "stream", "sim:office_glass_wall", "--config", str(cfg)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode != 0 and "--cues" in bad.stderr


def test_the_glass_map_learns_only_from_the_cues_named():
    # single-return office walk: the ring-variance cue finds the pane, the dual-return cue sees
    # nothing (one echo a pulse); a map taught by the dual cue alone learns no pane
    frames, truth = simulate("office_glass_wall", 8, 1004)
    taught = {}
    for learns in ([], ["dual"]):
        pipe = Pipeline(config={"map_learns_from": learns})
        for f, p in zip(frames, truth.poses, strict=True):
            pipe.process(f, p)
        taught[tuple(learns)] = pipe.glass_map().glass_cells().sum()
    assert taught[()] > 10 and taught[("dual",)] == 0
    with pytest.raises(glassrs.InputError, match="map_learns_from"):
        Pipeline(config={"map_learns_from": ["confmap"]})


def test_map_follows_names_registry_methods():
    assert Pipeline().config["map_follows"] == ["structure", "faint", "confmap"]
    Pipeline(config={"map_follows": []})  # nothing followed
    with pytest.raises(glassrs.InputError, match="map_follows"):
        Pipeline(config={"map_follows": ["nope"]})


def test_known_panes_are_followed_along_their_lines_and_heights():
    # a glass meeting room (tuning seeds): the panes' own returns are seen near the normal's foot
    # and at a few heights; following the fitted panes along their lines, then up and down, labels
    # the through-glass returns beyond that part and stays precise (measured found / rejected:
    # fixed 14.4 % / 99.98 %, followed 27.7 % / 99.81 %, and grown 34.8 % / 99.50 %)
    from glassrs.eval import evaluate

    scores = {}
    for reach, grow in ((0.0, 0.0), (1.5, 0.0), (1.5, 1.0)):
        cfg = {"fusion": {"weights": {"ring": 0.3}}, "map": {"extend_m": reach, "grow_z_m": grow}}
        rep = evaluate("fused", ["glass_room"], [0, 1, 2], frames=20, grid=False, workers=1, config=cfg)
        scores[reach, grow] = rates(rep.pooled())
    fixed, followed, grown = scores[0.0, 0.0], scores[1.5, 0.0], scores[1.5, 1.0]
    assert followed["through_glass_detected"] > 1.7 * fixed["through_glass_detected"]
    assert abs(followed["through_glass_detected"] - 0.277) < 0.03
    assert abs(grown["through_glass_detected"] - 0.3475) < 0.03
    assert followed["other_rejected"] > 0.997 and grown["other_rejected"] > 0.993
