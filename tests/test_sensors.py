"""Sensor decoding against published values (VeloView, gadomski/velodyne) and bad input."""

from __future__ import annotations

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs import sensors

VELOVIEW = ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap")
# VLP-16 laser id -> ring (rings sorted by elevation)
VLP_RING = np.argsort(np.argsort(sensors.default_calibration("VLP-16")["elevation_deg"], kind="stable"))


def test_veloview_frame_counts_and_points():
    frames = list(glassrs.read_pcap(data_path(*VELOVIEW)))
    assert len(frames) == 52
    counts = [f.valid_points for f in frames]
    assert (counts[0], counts[2], counts[16], counts[51]) == (5736, 13898, 13860, 274)
    assert frames[0].partial and frames[51].partial
    assert not any(f.partial for f in frames[1:51])
    f = frames[16]
    # point 0 of frame 16 is laser 0 of the first firing; VeloView prints the manual frame
    assert np.isfinite(f.range[VLP_RING[0], 0])
    x_vv, y_vv, z = -f.y[VLP_RING[0], 0], f.x[VLP_RING[0], 0], f.z[VLP_RING[0], 0]
    assert f"{x_vv:.6g} {y_vv:.6g} {z:.6g}" == "0.0801272 6.04037 -1.61865"
    assert f.intensity[VLP_RING[0], 0] == 4
    assert set(np.unique(f.return_type)) <= {glassrs.ReturnType.UNKNOWN, glassrs.ReturnType.STRONGEST}


def test_gadomski_single_packet():
    path = data_path("vlp16_pcap_small", "gadomski_single.pcap")
    it = sensors.open_pcap(path)
    frames = list(it)
    assert it.stats["packets"] == 1 and len(frames) == 1
    f = frames[0]
    assert f.columns == 24 and f.partial
    # ROS azimuth = 360 - sensor azimuth
    assert f.azimuth_deg[0] == pytest.approx(360 - 229.70, abs=1e-4)
    assert f.azimuth_deg[22] == pytest.approx(360 - 234.08, abs=1e-4)
    assert f.range[VLP_RING[0], 0] == pytest.approx(6.524, abs=1e-6)
    assert f.intensity[VLP_RING[0], 0] == 4


def test_packet_decoder_matches_capture_reader():
    path = data_path("vlp16_pcap_small", "ScanParser_my.pcap")
    ref = list(glassrs.read_pcap(path))
    # the same payloads pushed one by one (UDP payload = record minus the 42-byte header)
    raw = path.read_bytes()
    dec = glassrs.PacketDecoder("VLP-16")
    got: list[glassrs.Frame] = []
    off = 24
    while off + 16 <= len(raw):
        sec, usec, incl, _ = np.frombuffer(raw[off : off + 16], "<u4")
        rec = raw[off + 16 : off + 16 + int(incl)]
        off += 16 + int(incl)
        if len(rec) == 42 + 1206 and int.from_bytes(rec[36:38], "big") == 2368:
            got += dec.push(rec[42:], sec + usec * 1e-6)
    got += dec.finish()
    assert len(got) == len(ref)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a.range, b.range)
        assert a.timestamp == b.timestamp


def test_bad_payloads_raise_format_error_and_are_counted():
    dec = glassrs.PacketDecoder("VLP-16")
    with pytest.raises(glassrs.FormatError, match="1206"):
        dec.push(b"\x00" * 100, 0.0)
    with pytest.raises(glassrs.FormatError, match="flag"):
        dec.push(bytes(1206), 0.0)
    assert dec.stats["wrong_size"] == 1 and dec.stats["bad_packets"] == 1
    assert dec.finish() == []
    with pytest.raises(glassrs.InputError):
        glassrs.PacketDecoder("HDL-64")


def test_broken_and_empty_captures(tmp_path):
    empty = tmp_path / "empty.pcap"
    empty.write_bytes(b"")
    with pytest.raises(glassrs.FormatError, match="empty"):
        list(glassrs.read_pcap(empty))
    junk = tmp_path / "junk.pcap"
    junk.write_bytes(b"not a capture at all")
    with pytest.raises(glassrs.FormatError, match="magic"):
        list(glassrs.read_pcap(junk))
    with pytest.raises(glassrs.SourceError):
        list(glassrs.read_pcap(tmp_path / "missing.pcap"))
