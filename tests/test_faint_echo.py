"""The faint glass echo cue against the simulator's ground truth on the judge's tuning seeds, and
its false-alarm level on the real VLP-16 captures of the shared data set (no labels there)."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import Label, open
from glassrs.detect import get
from glassrs.eval import evaluate
from glassrs.metrics import rates


@pytest.fixture(scope="module")
def report():
    families = ["curtain_wall", "balustrade", "glass_room", "hard_negatives"]
    return evaluate("faint", families, [0, 1], frames=20, grid=False, workers=1)


# measured on these scenes (20 frames, tuning seeds 0-1): share of the pane's own returns found
SURFACE = {"curtain_wall": 0.8833, "balustrade": 0.9285, "glass_room": 0.8414}


@pytest.mark.parametrize("family", sorted(SURFACE))
def test_faint_echoes_lie_on_panes(report, family):
    r = rates(report.per_family()[family])
    # what it flags is the pane (precision against the truth), and it finds most of its returns
    assert r["R_c"] >= 0.9995, r["R_c"]
    assert r["other_rejected"] >= 0.99999, r["other_rejected"]
    assert abs(r["glass_surface_detected"] - SURFACE[family]) <= 0.02, r["glass_surface_detected"]
    # it marks the pane only: no through-glass return is moved
    assert r["through_glass_detected"] == 0.0


def test_no_false_alarm_on_the_hard_negatives(report):
    c = report.per_family()["hard_negatives"]
    assert rates(c)["flagged"] <= 1e-5


# measured: returns flagged (GLASS) / returns, on the real captures
REAL = {"vlp-16-test-90deg-1-50-frames.pcap": 0.00216, "rust-lidar-utils_velodyne_vlp16.pcap": 0.00296}


CAPTURES = [
    ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap"),
    ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap"),
]


@pytest.mark.parametrize("folder, name", CAPTURES)
def test_false_alarm_level_on_real_captures(shared_data, folder, name):
    det = get("faint")
    flagged = returns = 0
    for f in open(shared_data(folder, name)):
        d = det.detect(f)
        flagged += int((d.labels == Label.GLASS).sum())
        assert not (d.labels == Label.BEHIND_GLASS).any()
        returns += int(np.isfinite(np.asarray(f.range)).sum())
    assert returns > 0
    assert flagged / returns == pytest.approx(REAL[name], abs=0.0005)
