"""``glassrs demo`` end to end on a short run: every output exists and agrees with the ground truth."""

import numpy as np
import pytest
from glassrs.cli import main


def test_demo_writes_every_output(tmp_path, capsys):
    assert main(["demo", "--frames", "4", "--seed", "3", "--out", str(tmp_path), "--no-rerun"]) == 0
    out = capsys.readouterr().out
    for name in (
        "capture.pcap",
        "truth.npz",
        "detections.npz",
        "map.pgm",
        "map.yaml",
        "keepout.yaml",
        "glass_map.npz",
        "stats.json",
        "map_before.png",
        "map_after.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    truth = np.load(tmp_path / "truth.npz")
    det = np.load(tmp_path / "detections.npz")
    c = truth["labels"].shape[2]
    # the decoded capture carries the simulated ranges (2 mm packet quantisation)
    raw = det["raw_range_m"][:, :, :c]
    both = np.isfinite(raw) & np.isfinite(truth["range_m"])
    assert both.sum() > 0.9 * np.isfinite(truth["range_m"]).sum()
    assert np.max(np.abs(raw[both] - truth["range_m"][both])) <= 0.0021
    assert "fused" in out and "latency" in out
    assert (tmp_path / "map_after.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_rejects_zero_frames(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["demo", "--frames", "0", "--out", str(tmp_path)])
    assert e.value.code == 2 and "argument --frames" in capsys.readouterr().err
