"""`glassrs info` on real data, checked against rosbags' reading of the same bag."""

from pathlib import Path

import numpy as np
import pytest
from conftest import data_path
from glassrs.cli import main


def test_info_on_the_hokuyo_bag(capsys):
    from rosbags.highlevel import AnyReader

    path = data_path("hokuyo_scan_bag", "laser_scan_matcher_demo.bag")
    assert main(["info", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    stamps, valid = [], []
    with AnyReader([Path(path)]) as r:
        for c, _t, raw in r.messages():
            m = r.deserialize(raw, c.msgtype)
            stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
            rr = np.asarray(m.ranges)
            valid.append(int(((rr >= m.range_min) & (rr <= m.range_max)).sum()))
    rate = 1 / np.median(np.diff(stamps))
    assert "frames           360 (0 partial)" in out
    assert f"rate             {rate:.2f} Hz" in out
    assert "1 ring × 681 columns" in out
    assert f"min {min(valid)}  median {np.median(valid):.0f}  max {max(valid)}" in out
    assert "the source carries no intensities" in out


def test_info_errors_are_one_line(capsys, tmp_path):
    (tmp_path / "x.pcap").write_bytes(b"")
    assert main(["info", str(tmp_path / "x.pcap")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("glassrs info: error:") and "empty file" in err


def test_info_help_names_the_sources(capsys):
    with pytest.raises(SystemExit):
        main(["info", "--help"])
    out = capsys.readouterr().out
    for word in ("pcap", "ROS 2 bag", "udp://HOST:PORT", "--topic", "partial"):
        assert word in out


def test_progress_line_goes_to_stderr_only(capsys):
    path = data_path("hokuyo_scan_bag", "laser_scan_matcher_demo.bag")
    assert main(["info", str(path), "--progress", "--frames", "5"]) == 0
    cap = capsys.readouterr()
    assert "frame" in cap.err and "/360" in cap.err  # the bag's message count gives the total
    assert "frames           5 (0 partial)" in cap.out and "\r" not in cap.out
