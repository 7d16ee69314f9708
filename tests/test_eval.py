"""The judge: trivial detectors score exactly what the truth implies, the grid metrics on the
true geometry, a detector that raises, and the command line's errors."""

from __future__ import annotations

import json

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest
from glassrs.cli import main
from glassrs.detect import Detection
from glassrs.eval import evaluate, parse_seeds
from glassrs.metrics import frame_counts, grid_counts, rates, truth_points

L = glassrs.Label


class _Constant:
    """Labels every return with one label and keeps the raw ranges."""

    name = "constant"

    def __init__(self, label: int):
        self.label = label

    def detect(self, frame, pose=None):
        r = np.asarray(frame.range)
        lab = np.where(np.isfinite(r), self.label, L.NONE).astype(np.uint8)
        return Detection(
            labels=lab,
            glass_prob=(lab == L.BEHIND_GLASS).astype(np.float32),
            range_m=r,
            raw_range_m=r,
            reconstructed=np.zeros(r.shape, bool),
            x=np.asarray(frame.x),
            y=np.asarray(frame.y),
            z=np.asarray(frame.z),
            azimuth_deg=np.asarray(frame.azimuth_deg),
            elevation_deg=np.asarray(frame.elevation_deg),
            timestamp_s=float(frame.timestamp),
            pose=pose,
        )

    def reset(self):
        pass


def _all_opaque():
    return _Constant(L.OPAQUE)


def _all_glass():
    return _Constant(L.BEHIND_GLASS)


CASES = [("glass_door", 1001), ("curtain_wall", 3)]


def _truth(name, seed, frames):
    return sim.family(name, seed).simulate("VLP-16", frames=frames)[1]


def test_trivial_detectors_score_what_the_truth_implies():
    frames = 4
    opq = evaluate(
        _all_opaque, [c[0] for c in CASES], [1001, 3], frames=frames, workers=1, progress=False, grid=False
    )
    gls = evaluate(
        _all_glass, [c[0] for c in CASES], [1001, 3], frames=frames, workers=1, progress=False, grid=False
    )
    for r_o, r_g in zip(opq.results, gls.results, strict=True):
        t = _truth(r_o.family, r_o.seed, frames)
        ret = np.isfinite(t.range_m) & (t.labels != L.NONE)
        behind = int((t.labels == L.BEHIND_GLASS).sum())
        met = int((ret & np.isin(t.labels, [L.GLASS, L.BEHIND_GLASS])).sum())
        assert behind > 0 and met > behind
        for r in (r_o, r_g):
            assert r.error is None
            assert r.counts.returns == int(ret.sum())
            assert r.counts.through_glass == behind
            assert r.counts.frames_with_glass == frames
            seen = ret & np.isin(t.labels, [L.GLASS, L.BEHIND_GLASS]) & (t.pane_id >= 0)
            assert r.counts.panes_seen == sum(
                np.unique(p[s]).size for p, s in zip(t.pane_id, seen, strict=True)
            )
        o, g = rates(r_o.counts), rates(r_g.counts)
        assert o["through_glass_detected"] == 0.0 and g["through_glass_detected"] == 1.0
        assert o["other_rejected"] == 1.0 and g["other_rejected"] == 0.0
        assert o["glass_surface_detected"] == 0.0 and g["glass_surface_detected"] == 0.0
        assert o["flagged"] == 0.0 and g["flagged"] == 1.0
        assert o["R_f"] == 0.0 and g["R_f"] == 1.0
        assert o["R_g"] == 0.0 and g["R_g"] == 1.0
        assert np.isnan(o["R_c"]) and g["R_c"] == met / int(ret.sum())
        # raw ranges of through-glass returns lie behind the pane: their RMSD is the mean
        # squared depth of what lies behind, from the truth (to the packets' float32 round trip)
        both = (t.labels == L.BEHIND_GLASS) & np.isfinite(t.glass_range_m)
        want = np.sqrt(np.mean((t.range_m[both].astype(np.float64) - t.glass_range_m[both]) ** 2))
        assert g["rmsd_m"] == pytest.approx(want, rel=1e-6) and np.isnan(o["rmsd_m"])
    # the pooled rows are sums of the scenes
    pooled = gls.pooled()
    assert pooled.through_glass == sum(r.counts.through_glass for r in gls.results)
    assert "all (pooled)" in gls.table() and "flanked (pooled)" in gls.table()


def test_grid_metrics_on_the_true_geometry():
    fam = sim.family("glass_door", 1002)
    frames, t = fam.simulate("VLP-16", frames=6)
    ends, on_pane, raw = [], [], []
    for i, f in enumerate(frames):
        p, op = truth_points(f.x, f.y, f.z, t.labels[i], t.glass_range_m[i], t.true_range_m[i])
        ends.append(p)
        on_pane.append(op)
        raw.append((f.x, f.y, f.z))
    poses = list(t.poses)
    # points on the true geometry: every true glass cell occupied, no free cell occupied
    perfect = grid_counts(ends, ends, on_pane, poses)
    assert perfect.glass_cells >= 15  # a door about 1 m wide, 5 cm cells
    assert perfect.glass_cells_occupied / perfect.glass_cells > 0.97
    assert perfect.free_cells > 1000 and perfect.free_cells_occupied == 0
    # the raw points (through the glass): the door's cells stay mostly open
    rawc = grid_counts(raw, ends, on_pane, poses)
    assert rawc.glass_cells == perfect.glass_cells
    assert rawc.glass_cells_occupied < 0.9 * perfect.glass_cells_occupied
    with pytest.raises(glassrs.InputError, match="one entry per pose"):
        grid_counts(raw[:2], ends, on_pane, poses)


def test_frame_counts_by_hand():
    tl = np.array([[L.BEHIND_GLASS, L.BEHIND_GLASS, L.GLASS, L.OPAQUE, L.OPAQUE, L.NONE]], np.uint8)
    pid = np.array([[0, 1, 1, -1, -1, -1]], np.int16)
    tr = np.array([[5.0, 6.0, 2.0, 3.0, 4.0, np.nan]], np.float32)
    tg = np.array([[2.0, 2.1, 2.0, np.nan, np.nan, np.nan]], np.float32)
    lab = np.array([[L.BEHIND_GLASS, L.OPAQUE, L.GLASS, L.BEHIND_GLASS, L.OPAQUE, L.NONE]], np.uint8)
    rng = np.array([[2.1, 6.0, 2.0, 3.0, 4.0, np.nan]], np.float32)
    c = frame_counts(lab, rng, tl, tr, tg, pid)
    assert (c.returns, c.through_glass, c.through_glass_detected) == (5, 2, 1)
    assert (c.glass_surface, c.glass_surface_detected, c.other, c.other_rejected) == (1, 1, 3, 2)
    assert (c.flagged, c.flagged_glass, c.panes_seen, c.panes_recognised) == (3, 2, 2, 2)
    assert c.sq_error_m2 == pytest.approx(0.01, rel=1e-5) and c.corrected_points == 1
    with pytest.raises(glassrs.InputError, match="shape"):
        frame_counts(lab[:, :3], rng, tl, tr, tg, pid)


_calls = {"n": 0}


class _FailsOnSecondScene:
    name = "fragile"

    def __init__(self):
        _calls["n"] += 1
        self.bad = _calls["n"] == 2

    def detect(self, frame, pose=None):
        if self.bad:
            raise RuntimeError("this detector breaks here")
        return _Constant(L.OPAQUE).detect(frame, pose)

    def reset(self):
        pass


def test_a_detector_that_raises_is_reported_with_scene_and_seed():
    _calls["n"] = 0
    rep = evaluate(
        _FailsOnSecondScene, ["glass_door"], [5, 6, 7], frames=2, workers=1, progress=False, grid=False
    )
    assert [r.seed for r in rep.errors] == [6]
    assert "this detector breaks here" in rep.errors[0].error
    assert sum(r.error is None for r in rep.results) == 2
    assert "error in glass_door seed 6" in rep.table()
    assert rep.per_family()["glass_door"].frames == 4


def test_bad_inputs_name_the_option(capsys):
    with pytest.raises(glassrs.InputError, match="families.*igloo"):
        evaluate("ring", ["igloo"], [1000], frames=2, workers=1, progress=False)
    with pytest.raises(glassrs.InputError, match="method"):
        evaluate("no_such_method", ["glass_door"], [1000], frames=2, workers=1, progress=False)
    with pytest.raises(glassrs.InputError, match="seeds"):
        evaluate("ring", ["glass_door"], [], frames=2, workers=1, progress=False)
    with pytest.raises(glassrs.InputError, match="frames"):
        evaluate("ring", ["glass_door"], [1000], frames=0, workers=1, progress=False)
    assert parse_seeds("1000-1002,7") == [1000, 1001, 1002, 7]
    for argv, opt in [
        (["--families", "igloo"], "--families"),
        (["--method", "nope"], "--method"),
        (["--seeds", "1005-1000"], "--seeds"),
        (["--seeds", "a-b"], "--seeds"),
        (["--sensor", "HDL-64"], "--sensor"),
        (["--return-mode", "both"], "--return-mode"),
    ]:
        assert main(["eval", *argv]) == 1
        err = capsys.readouterr().err
        assert "error" in err and opt in err, (argv, err)
    with pytest.raises(SystemExit) as e:  # argparse's usage error
        main(["eval", "--frames", "0"])
    assert e.value.code == 2 and "argument --frames" in capsys.readouterr().err


def test_cli_lists_families_and_runs(tmp_path, capsys):
    assert main(["eval", "--list-families"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == sim.family_names()
    out = tmp_path / "r.json"
    rc = main(
        [
            "eval",
            "--method",
            "ring",
            "--families",
            "glass_door,hard_negatives",
            "--seeds",
            "1000-1001",
            "--frames",
            "3",
            "--json",
            str(out),
            "--workers",
            "2",
            "--progress",
        ]
    )
    assert rc == 0
    cap = capsys.readouterr()
    assert "glass_door" in cap.out and "all (pooled)" in cap.out
    assert "/4 [" in cap.err and "/4 [" not in cap.out  # the progress bar on stderr
    d = json.loads(out.read_text())
    assert d["method"] == "ring" and d["seeds"] == [1000, 1001] and len(d["scenes"]) == 4
    rows = {r["family"]: r for r in d["table"]}
    assert rows["glass_door"]["counts"]["frames"] == 6
    assert rows["hard_negatives"]["rates"]["through_glass_detected"] is None  # no glass: null


def test_dual_returns_score_the_strongest_layer():
    rep = evaluate(
        _all_glass,
        ["glass_door"],
        [1001],
        frames=2,
        workers=1,
        progress=False,
        grid=False,
        return_mode="dual",
    )
    (r,) = rep.results
    t = sim.family("glass_door", 1001).simulate("VLP-16", frames=2, return_mode="dual")[1]
    assert t.labels_second is not None
    assert r.error is None and r.counts.through_glass == int((t.labels == L.BEHIND_GLASS).sum()) > 0
    assert rates(r.counts)["through_glass_detected"] == 1.0
    with pytest.raises(glassrs.InputError, match="return_mode"):
        evaluate(_all_glass, ["glass_door"], [1], frames=1, workers=1, progress=False, return_mode="both")


@pytest.mark.skipif(
    not __import__("os").path.isdir("/proc/self"), reason="needs /proc (Linux) to list processes"
)
def test_workers_exit_when_the_run_is_killed(tmp_path):
    """A run killed from outside (SIGTERM to the command, not to its group) leaves no worker
    processes behind waiting for work."""
    import os
    import signal
    import subprocess
    import sys
    import time

    def read(path: str) -> str:
        try:
            with open(path) as f:
                return f.read()
        except OSError:  # the process is gone
            return ""

    def state(pid: int) -> list[str]:
        """(state, ppid, …) of /proc/PID/stat, after the command name; [] when gone."""
        text = read(f"/proc/{pid}/stat")
        return text.rsplit(")", 1)[1].split() if text else []

    def children(pid: int) -> list[int]:
        return [int(d) for d in os.listdir("/proc") if d.isdigit() and state(int(d))[1:2] == [str(pid)]]

    cmd = [sys.executable, "-m", "glassrs", "eval", "--method", "ring", "--families", "glass_door"]
    p = subprocess.Popen([*cmd, "--seeds", "0-40", "--workers", "2", "--no-grid"], cwd=tmp_path)
    try:
        workers: list[int] = []
        for _ in range(300):  # the pool's processes are up within seconds
            workers = [c for c in children(p.pid) if "spawn_main" in read(f"/proc/{c}/cmdline")]
            if len(workers) == 2:
                break
            time.sleep(0.1)
        assert len(workers) == 2
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=10)
        deadline = time.time() + 10

        def alive() -> list[int]:  # (a zombie has exited)
            return [w for w in workers if state(w)[:1] not in ([], ["Z"])]

        while time.time() < deadline and alive():
            time.sleep(0.2)
        assert alive() == []
    finally:
        if p.poll() is None:
            p.kill()
