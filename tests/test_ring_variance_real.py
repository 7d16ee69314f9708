"""The filter on every real VLP-16 capture of the shared data set (read with glassrs.open). There are
no labels: the share of returns it flags is its false-alarm level on scenes without known glass."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import Label, open
from glassrs.detect.ring_variance import RingVarianceDetector

CONFIG: dict = {}

# (folder, capture, share of returns flagged BEHIND_GLASS with the default config, as measured;
# docs/ring_variance.md lists them)
CAPTURES = [
    ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap", 0.0754),
    ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap", 0.0488),
    ("vlp16_pcap_small", "ScanParser_my.pcap", 0.0),
    ("vlp16_pcap_small", "gadomski_single.pcap", 0.0),
    ("nebula_vlp16", "1673400471837873222", 0.0279),
]


def near(share: float, measured: float) -> bool:
    """Within 10 % of the measured share, plus 0.1 percentage point: a change of the filter that
    moves its false alarms shows, the rounding of the measured figure does not."""
    return abs(share - measured) <= 0.1 * measured + 0.001


@pytest.mark.parametrize("folder, name, measured", CAPTURES)
def test_flag_share_on_real_captures(shared_data, folder, name, measured):
    path = shared_data(folder, name)
    frames = list(open(path))
    assert frames, path
    dets = RingVarianceDetector(**CONFIG).detect_many(frames)
    flagged = sum(int((d.labels == Label.BEHIND_GLASS).sum()) for d in dets)
    returns = sum(int((d.labels != Label.NONE).sum()) for d in dets)
    share = flagged / max(1, returns)
    print(f"\n{folder}/{name}: {len(frames)} frames, {returns} returns, {100 * share:.2f} % flagged")
    for d, f in zip(dets, frames, strict=True):
        valid = np.isfinite(np.asarray(f.range))
        assert (d.labels[~valid] == Label.NONE).all() and (d.labels[valid] != Label.NONE).all()
        assert (d.range_m[valid] <= d.raw_range_m[valid]).all()
    assert near(share, measured), f"{100 * share:.2f} % flagged, measured {100 * measured:.2f} %"


def test_real_2d_scans_without_intensity(shared_data):
    """A real Hokuyo bag (681 beams over ±119.5°, no intensities): one-ring frames, truncated edges,
    range-only filter 2."""
    frames = list(open(shared_data("hokuyo_scan_bag", "laser_scan_matcher_demo.bag")))
    dets = RingVarianceDetector(**CONFIG).detect_many(frames)
    assert all(d.shape[0] == 1 for d in dets)
    assert all(d.extra["edge"] == "truncate" and d.extra["used_intensity"] is False for d in dets)
    share = sum(int((d.labels == Label.BEHIND_GLASS).sum()) for d in dets) / sum(
        int((d.labels != Label.NONE).sum()) for d in dets
    )
    print(f"\nhokuyo_scan_bag: {len(frames)} scans, {100 * share:.2f} % flagged")
    assert near(share, 0.0140), f"{100 * share:.2f} % flagged, measured 1.40 %"
