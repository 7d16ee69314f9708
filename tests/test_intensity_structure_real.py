"""The intensity + local-structure detector on the real VLP-16 captures of the shared data set
(read with glassrs.open). There are no labels and, as far as is known, no glass within the
detector's 2 m: the candidates and accepted planes per frame and the share of returns flagged are
its false-alarm level, with the paper's IntensityThreshold (80, an RS-16 value) and with the
VLP-16 value (120, above the diffuse band of calibrated reflectivity)."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import Label, open
from glassrs.detect.intensity_structure import IntensityStructureConfig, IntensityStructureDetector

# measured (docs/intensity_structure.md): candidates / frame, planes / frame, % of returns flagged
MEASURED = {
    ("vlp-16-test-90deg-1-50-frames.pcap", "paper"): (1396.65, 0.154, 0.1446),
    ("vlp-16-test-90deg-1-50-frames.pcap", "VLP-16"): (0.46, 0.0, 0.0),
    ("rust-lidar-utils_velodyne_vlp16.pcap", "paper"): (0.0, 0.0, 0.0),
    ("rust-lidar-utils_velodyne_vlp16.pcap", "VLP-16"): (0.0, 0.0, 0.0),
    ("ScanParser_my.pcap", "paper"): (0.0, 0.0, 0.0),
    ("ScanParser_my.pcap", "VLP-16"): (0.0, 0.0, 0.0),
    ("1673400471837873222", "paper"): (1617.4, 2.8, 10.0467),
    ("1673400471837873222", "VLP-16"): (0.0, 0.0, 0.0),
}

CAPTURES = [
    ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap"),
    ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap"),
    ("vlp16_pcap_small", "ScanParser_my.pcap"),
    ("nebula_vlp16", "1673400471837873222"),
]


@pytest.mark.parametrize("setting", ["paper", "VLP-16"])
@pytest.mark.parametrize("folder, name", CAPTURES)
def test_false_alarm_level_on_real_captures(shared_data, folder, name, setting):
    path = shared_data(folder, name)
    frames = list(open(path))
    assert frames, path
    cfg = IntensityStructureConfig() if setting == "paper" else IntensityStructureConfig.for_sensor("VLP-16")
    det = IntensityStructureDetector(cfg)
    cands, planes, flagged, returns = [], [], 0, 0
    for f in frames:
        d = det.detect(f)
        cands.append(int(d.extra["candidates"]))
        planes.append(len(d.extra["planes"]["ring"]))
        fl = (d.labels == Label.GLASS) | (d.labels == Label.BEHIND_GLASS)
        flagged += int(fl.sum())
        valid = np.isfinite(np.asarray(f.range))
        returns += int(valid.sum())
        assert (d.labels[~valid] == Label.NONE).all()
        assert (d.range_m[d.reconstructed] <= d.raw_range_m[d.reconstructed] + 1e-6).all()
    c, p, s = float(np.mean(cands)), float(np.mean(planes)), 100.0 * flagged / max(1, returns)
    print(
        f"\n{folder}/{name} [{setting}]: {len(frames)} frames, {c:.2f} candidates/frame, "
        f"{p:.3f} planes/frame, {s:.4f} % flagged"
    )
    wc, wp, ws = MEASURED[(name, setting)]
    assert abs(c - wc) <= 0.1 * wc + 1.0
    assert abs(p - wp) <= 0.3 * wp + 0.05
    assert abs(s - ws) <= 0.3 * ws + 0.01
