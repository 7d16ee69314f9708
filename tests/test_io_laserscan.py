"""LaserScan ⇄ 1-ring frame: REP 117, limits, timing, round trips; the real Hokuyo bag."""

import math
from pathlib import Path

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs.io import laserscan as ls
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

BAG = ("hokuyo_scan_bag", "laser_scan_matcher_demo.bag")


def scan(ranges, intensities=(), **kw):
    n = len(ranges)
    base = dict(
        angle_min=-math.pi / 2,
        angle_max=math.pi / 2,
        angle_increment=math.pi / (n - 1),
        time_increment=1e-4,
        scan_time=0.1,
        range_min=0.1,
        range_max=10.0,
    )
    base.update(kw)
    return ls.LaserScan(
        ranges=np.asarray(ranges, np.float32),
        intensities=np.asarray(intensities, np.float32),
        stamp=3.5,
        **base,
    )


def test_rep117_and_limits():
    m = scan([1.0, np.inf, -np.inf, np.nan, 0.05, 11.0, 10.0, 0.1], intensities=np.arange(8))
    f = ls.frame_from_laserscan(m)
    assert f.shape == (1, 8) and f.timestamp == 3.5
    r = f.range[0]
    assert r[0] == 1 and r[6] == 10 and r[7] == np.float32(0.1)  # limits are inclusive
    assert np.isnan(r[1:6]).all()
    np.testing.assert_array_equal(ls.beam_status(m.ranges, 0.1, 10.0), [0, 1, 2, 3, 2, 1, 0, 0])
    np.testing.assert_allclose(f.time_offset[0], 1e-4 * np.arange(8), rtol=1e-6)
    np.testing.assert_array_equal(f.intensity[0], np.arange(8))
    # azimuths: -90° → 270°, +90° stays, on the ROS convention (counter-clockwise from +x)
    assert f.azimuth_deg[0] == pytest.approx(270.0) and f.azimuth_deg[-1] == pytest.approx(90.0)
    assert f.x[0, 0] == pytest.approx(0, abs=1e-6) and f.y[0, 0] == pytest.approx(-1.0)
    # back to a scan: the statuses restore -Inf / NaN, the rest of the missing beams are +Inf
    back = ls.frame_to_laserscan(f, range_min=0.1, range_max=10.0, status=ls.beam_status(m.ranges, 0.1, 10.0))
    np.testing.assert_array_equal(
        back.ranges, [1.0, np.inf, -np.inf, np.nan, -np.inf, np.inf, 10.0, np.float32(0.1)]
    )


def test_no_intensities_means_zero_and_none_back():
    f = ls.frame_from_laserscan(scan([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(f.intensity, 0)
    assert ls.frame_to_laserscan(f).intensities.size == 0


def test_bad_scans_are_input_errors():
    with pytest.raises(glassrs.InputError, match="intensities"):
        ls.frame_from_laserscan(scan([1.0, 2.0, 3.0], intensities=[1.0]))
    with pytest.raises(glassrs.InputError, match="range_min"):
        ls.frame_from_laserscan(scan([1.0, 2.0], range_min=5.0, range_max=1.0))
    with pytest.raises(glassrs.InputError, match="angle_increment"):
        ls.frame_from_laserscan(scan([1.0, 2.0], angle_increment=float("nan")))
    with pytest.raises(glassrs.InputError, match="ranges"):
        ls.frame_from_laserscan({"angle_min": 0.0})
    uneven = glassrs.Frame(np.ones((1, 3)), [0, 1, 5], [0])
    with pytest.raises(glassrs.InputError, match="evenly"):
        ls.frame_to_laserscan(uneven)


@settings(max_examples=60, deadline=None)
@given(
    hnp.arrays(
        np.float32,
        st.integers(2, 400),
        elements=st.floats(0, 60, width=32) | st.sampled_from([np.inf, -np.inf, np.nan]),
    ),
    st.floats(-math.pi, math.pi),
    st.floats(1e-4, 0.02),
    st.floats(0, 1e-3),
)
def test_laserscan_round_trip(ranges, a0, inc, dt):
    m = scan(
        ranges,
        intensities=np.arange(ranges.size),
        angle_min=a0,
        angle_increment=inc,
        time_increment=dt,
        range_min=0.02,
        range_max=50.0,
    )
    st_ = ls.beam_status(m.ranges, m.range_min, m.range_max)
    f = ls.frame_from_laserscan(m)
    back = ls.frame_to_laserscan(f, range_min=m.range_min, range_max=m.range_max, status=st_)
    ok = st_ == ls.VALID
    np.testing.assert_array_equal(back.ranges[ok], m.ranges[ok])
    np.testing.assert_array_equal(ls.beam_status(back.ranges, 0.02, 50.0), st_)
    np.testing.assert_array_equal(back.intensities, m.intensities)
    d = (back.angle_min - a0 + math.pi) % (2 * math.pi) - math.pi  # the same direction (-π ≡ π)
    assert abs(d) < 1e-6 and -math.pi < back.angle_min <= math.pi
    # the frame keeps column azimuths as float32 degrees in [0, 360): the spacing is resolved to
    # about one float32 step at 360 degrees over the scan's span
    az_step = math.radians(float(np.spacing(np.float32(360.0))))
    assert back.angle_increment == pytest.approx(inc, rel=1e-4, abs=2 * az_step / (ranges.size - 1))
    assert back.time_increment == pytest.approx(dt, rel=1e-5, abs=1e-9)


def test_hokuyo_bag_against_published_figures_and_rosbags():
    from rosbags.highlevel import AnyReader

    path = data_path(*BAG)
    frames = list(glassrs.open(path))
    assert len(frames) == 360  # 360 LaserScan on /scan
    assert all(f.shape == (1, 681) for f in frames)  # 681 beams
    f0 = frames[0]
    span = (f0.azimuth_deg[-1] - f0.azimuth_deg[0]) % 360  # ±119.5° = 239° from first to last beam
    assert span == pytest.approx(239.0, abs=0.1)  # the published figure is rounded to 0.1°
    assert f0.azimuth_deg[0] == pytest.approx(360 - 119.5, abs=0.1)
    assert all(np.nanmax(f.range) <= 5.6 + 1e-6 for f in frames)  # max 5.6 m
    assert all(np.all(f.intensity == 0) for f in frames)  # no intensities
    # against rosbags' own deserialisation of each raw message
    with AnyReader([Path(path)]) as r:
        conns = [c for c in r.connections if c.topic == "/scan"]
        for f, (c, _t, raw) in zip(frames, r.messages(connections=conns), strict=True):
            m = r.deserialize(raw, c.msgtype)
            assert len(m.intensities) == 0 and m.range_max == pytest.approx(5.6)
            rr = np.asarray(m.ranges, np.float32)
            ok = (rr >= m.range_min) & (rr <= m.range_max)
            np.testing.assert_array_equal(np.isfinite(f.range[0]), ok)
            np.testing.assert_array_equal(f.range[0][ok], rr[ok])
            assert f.timestamp == pytest.approx(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, abs=1e-6)
            az = np.mod(np.degrees(m.angle_min + m.angle_increment * np.arange(rr.size)), 360)
            np.testing.assert_allclose(f.azimuth_deg, az, atol=1e-4)
            np.testing.assert_allclose(
                f.time_offset[0], m.time_increment * np.arange(rr.size), rtol=1e-5, atol=1e-9
            )
