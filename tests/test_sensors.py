"""Sensor decoding against published values (VeloView, gadomski/velodyne) and bad input."""

from __future__ import annotations

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs import sensors
from hypothesis import given, settings
from hypothesis import strategies as st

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


def test_encoder_reproduces_dual_return_packets():
    """nebula's dual-return packets decoded and encoded again come back byte for byte, but for the
    slots the frame cannot represent (a pulse with one of its two slots empty,
    or equal distances with different reflectivities: one echo either way)."""
    from test_sensors_nebula import BAG, NEBULA, read_scans

    packets = [p for s in read_scans(data_path(NEBULA, BAG)) for p, _ in s]
    frame = glassrs.decode_scan(packets)
    enc = glassrs.encode_packets(frame, "VLP-16")
    assert len(enc) == len(packets)
    same = differ = 0
    for e, o in zip(enc, packets, strict=True):
        a, b = (
            np.frombuffer(e[:1200], np.uint8).reshape(12, 100),
            np.frombuffer(o[:1200], np.uint8).reshape(12, 100),
        )
        np.testing.assert_array_equal(a[:, :4], b[:, :4])  # flags and azimuths
        assert e[1204:1206] == o[1204:1206]
        slots_a, slots_b = a[:, 4:].reshape(6, 2, 32, 3), b[:, 4:].reshape(6, 2, 32, 3)
        dist_b = slots_b[..., 0].astype(int) + 256 * slots_b[..., 1].astype(int)
        last, strong = dist_b[:, 0], dist_b[:, 1]
        refl_differ = slots_b[:, 0, :, 2] != slots_b[:, 1, :, 2]
        ok_pulse = ~(((last == 0) != (strong == 0)) | ((last == strong) & refl_differ))
        for blk in range(2):
            sa, sb = slots_a[:, blk], slots_b[:, blk]
            np.testing.assert_array_equal(sa[..., :2][ok_pulse], sb[..., :2][ok_pulse])
            has = ok_pulse & (dist_b[:, blk] != 0)
            np.testing.assert_array_equal(sa[..., 2][has], sb[..., 2][has])
        same += ok_pulse.sum()
        differ += (~ok_pulse).sum()
    assert same > 0.99 * (same + differ)


def test_write_pcap_round_trip(tmp_path):
    path = data_path("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap")
    f = glassrs.decode_scan([p for p, _ in _payloads(path)][:75])
    out = tmp_path / "again.pcap"
    assert glassrs.write_pcap(out, [f], "VLP-16") == 75
    g = list(glassrs.read_pcap(out))
    assert sum(x.columns for x in g) == f.columns
    joined = np.concatenate([x.range for x in g], axis=1)
    np.testing.assert_allclose(joined, f.range, atol=1e-6)  # already on the 2 mm grid
    np.testing.assert_array_equal(np.concatenate([x.intensity for x in g], axis=1), f.intensity)


def _payloads(path):
    raw = path.read_bytes()
    off, out = 24, []
    while off + 16 <= len(raw):
        sec, usec, incl, _ = np.frombuffer(raw[off : off + 16], "<u4")
        rec = raw[off + 16 : off + 16 + int(incl)]
        off += 16 + int(incl)
        if len(rec) == 42 + 1206 and int.from_bytes(rec[36:38], "big") == 2368:
            out.append((rec[42:], sec + usec * 1e-6))
    return out


def test_encoder_rejects_frames_it_cannot_write():
    f = glassrs.Frame(np.ones((4, 24)), np.linspace(0, 10, 24), np.linspace(-15, 15, 4))
    with pytest.raises(glassrs.InputError, match="rings"):
        glassrs.encode_packets(f, "VLP-16")
    f = glassrs.Frame(np.ones((16, 24)), np.linspace(0, 10, 24), np.linspace(-30, 30, 16))
    with pytest.raises(glassrs.InputError, match="elevation"):
        glassrs.encode_packets(f, "VLP-16")
    with pytest.raises(glassrs.InputError, match="frames"):
        glassrs.write_pcap("x.pcap", [1, 2], "VLP-16")


def test_calibration_arguments():
    cal = sensors.default_calibration("VLP-16")
    d = glassrs.PacketDecoder("VLP-16", calibration=cal)
    assert d.sensor == "VLP-16"
    glassrs.PacketDecoder("RS-16", calibration=cal["elevation_deg"])
    with pytest.raises(glassrs.InputError, match="16 values"):
        glassrs.PacketDecoder("VLP-16", calibration=[1.0, 2.0])
    with pytest.raises(glassrs.InputError, match="elevation_deg"):
        glassrs.PacketDecoder("VLP-16", calibration={"elevation_deg": [float("nan")] * 16})
    with pytest.raises(glassrs.InputError):
        glassrs.PacketDecoder("VLP-16", calibration={"azimuth_offset_deg": [0.0] * 16})


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=0, max_size=1300), st.sampled_from(["VLP-16", "RS-16"]))
def test_fuzz_push_raises_only_format_errors(payload, sensor):
    d = glassrs.PacketDecoder(sensor)
    try:
        d.push(payload, 0.0)
    except glassrs.FormatError:
        pass
    d.finish()


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=0, max_size=400))
def test_fuzz_capture_reader(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("fuzz") / "f.pcap"
    p.write_bytes(b"\xd4\xc3\xb2\xa1\x02\x00\x04\x00" + bytes(8) + b"\xff\xff\x00\x00\x01\x00\x00\x00" + data)
    try:
        for _ in glassrs.read_pcap(p):
            pass
    except glassrs.FormatError:
        pass


def test_payloads_as_bytearray_memoryview_and_numpy():
    path = data_path("vlp16_pcap_small", "gadomski_single.pcap")
    (payload, t), *_ = _payloads(path)
    ref = glassrs.decode_scan([payload], [t])
    for form in (bytearray(payload), memoryview(payload), np.frombuffer(payload, np.uint8)):
        d = glassrs.PacketDecoder()
        assert d.push(form, t) == []
        (f,) = d.finish()
        np.testing.assert_array_equal(f.range, ref.range)
        g = glassrs.decode_scan([form], [t])
        np.testing.assert_array_equal(g.x, ref.x)
    with pytest.raises(glassrs.InputError, match="payload"):
        glassrs.PacketDecoder().push(12345, 0.0)


@pytest.mark.parametrize("n", [3, 10])
def test_write_pcap_streams_frames_continuously(tmp_path, n):
    import glassrs.sim as sim

    frames, _ = sim.scene("office_glass_wall").simulate("VLP-16", frames=n, seed=1)
    p = tmp_path / "stream.pcap"
    c = frames[0].columns
    assert glassrs.write_pcap(p, frames, "VLP-16") == -(-n * c // 24)
    back = list(glassrs.read_pcap(p))
    assert len(back) == n
    assert back[0].partial  # the first frame of a stream
    for i, (a, b) in enumerate(zip(frames, back, strict=True)):
        if i < n - 1:
            assert b.columns == a.columns
        else:  # padding of the last packet: trailing no-return columns, no new frame
            assert a.columns <= b.columns < a.columns + 24
            assert np.isnan(b.range[:, a.columns :]).all()
        ra, rb = a.range, b.range[:, : a.columns]
        np.testing.assert_array_equal(np.isfinite(ra), np.isfinite(rb))
        ok = np.isfinite(ra)
        assert np.max(np.abs(ra[ok] - rb[ok])) <= 0.002 + 1e-6
        d = (a.azimuth_deg - b.azimuth_deg[: a.columns] + 180) % 360 - 180
        assert np.max(np.abs(d)) < 0.01
        # the decoder times firings by the sensor cadence from the packet time: simulated frames
        # start every 0.1 s, 25 µs after the cadence would place the firing after the last one
        assert abs(b.timestamp - a.timestamp) < 3e-5
