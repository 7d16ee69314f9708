"""Sources that go through the packet decoder: pcap captures, the nebula VelodyneScan rosbag2, live UDP
on loopback. Checked against published counts (VeloView) and against the same packets read from
the capture file."""

import glassrs
import numpy as np
import pytest
from conftest import data_path
from glassrs import _core
from glassrs.cli import main
from test_io_udp import SMALL, send_paced, udp_payloads

pytestmark = pytest.mark.skipif(
    not hasattr(_core, "PacketDecoder"), reason="needs the packet decoder (glassrs._core.PacketDecoder)"
)
VELOVIEW = ("veloview_vlp16", "vlp-16-test-90deg-1-50-frames.pcap")


def test_veloview_capture_gives_the_published_52_frames():
    frames = list(glassrs.open(data_path(*VELOVIEW)))
    assert len(frames) == 52  # VeloView's own test (Testing/vlp-16.test)
    assert frames[0].rings == 16
    assert frames[0].valid_points == 5736 and frames[51].valid_points == 274  # partial first and last
    assert frames[2].valid_points == 13898 and frames[16].valid_points == 13860


def test_nebula_rosbag2_velodyne_scans():
    from pathlib import Path

    from glassrs.io.bag import _typestore
    from rosbags.highlevel import AnyReader

    folder = data_path("nebula_vlp16")
    frames = list(glassrs.open(folder))
    # 4 scans (one rotation each) in the bag; frames are cut where the azimuth wraps
    store = _typestore()
    (bagdir,) = [p for p in folder.iterdir() if p.is_dir()]
    with AnyReader([Path(bagdir)], default_typestore=store) as r:
        scans = [r.deserialize(raw, c.msgtype) for c, _t, raw in r.messages()]
    assert len(scans) == 4 and sum(len(s.packets) for s in scans) == 603
    assert 4 <= len(frames) <= 5
    assert all(f.rings == 16 and f.returns == 2 for f in frames)  # dual return
    whole = [f for f in frames if not f.partial]
    assert len(whole) >= 3
    # nebula's reference decoding of one rotation of this capture has 14,831 points (both returns)
    for f in whole:
        assert abs(f.valid_points - 14831) / 14831 < 0.01
    # a whole rotation of this indoor capture: ~0.1 s, and it starts after the first packet's stamp
    t0 = scans[0].packets[0].stamp.sec + 1e-9 * scans[0].packets[0].stamp.nanosec
    assert frames[0].timestamp >= t0 - 1.0


@pytest.mark.parametrize(
    "name, make, match",
    [
        ("truncated_header.pcap", lambda real: real[:10], "global header cut"),
        ("garbage_records.pcap", lambda real: real[:24] + np.random.default_rng(0).bytes(5000), "corrupt"),
        ("garbage.pcapng", lambda real: b"\x0a\x0d\x0d\x0a" + np.random.default_rng(1).bytes(300), "pcapng"),
    ],
)
def test_pcap_with_broken_header_or_garbage_is_a_format_error(tmp_path, name, make, match):
    p = tmp_path / name
    p.write_bytes(make(data_path(*SMALL).read_bytes()))
    with pytest.raises(glassrs.FormatError, match=match):
        list(glassrs.open(p))


def test_cut_capture_yields_what_is_readable_and_counts_the_rest(tmp_path):
    real = data_path(*SMALL).read_bytes()
    p = tmp_path / "cut.pcap"
    p.write_bytes(real[: 24 + 16 + 500])  # the first record is cut short
    it = glassrs.open(p)
    assert list(it) == [] and it.stats["truncated"] == 1


def test_live_udp_gives_the_same_frames_as_the_capture():
    path = data_path(*SMALL)
    from_file = list(glassrs.open(path))
    pkts = udp_payloads(path)
    rx = _core.UdpReceiver("127.0.0.1:0")
    send_paced(pkts, rx.local_addr)  # queued by the receiver's thread until read
    out = list(glassrs.io.udp.read_udp("127.0.0.1:0", receiver=rx, idle_timeout=0.3))
    assert rx.stats["dropped"] == 0 and rx.stats["received"] == len(pkts)
    assert len(out) == len(from_file)
    for a, b in zip(from_file, out, strict=True):
        np.testing.assert_array_equal(a.range, b.range)
        np.testing.assert_array_equal(a.intensity, b.intensity)


def test_open_udp_url_stops_on_idle():
    frames = list(glassrs.open("udp://127.0.0.1:0", idle_timeout=0.2))
    assert frames == []


def test_info_on_a_real_capture(capsys):
    assert main(["info", str(data_path(*VELOVIEW)), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "frames           52 (2 partial)" in out
    assert "min 274" in out and "16 rings" in out
    assert "skipped packets" in out


def test_velodynescan_bag_written_from_a_capture_matches_the_capture(tmp_path):
    """Real packets of a pcap packed into VelodyneScan messages (a ROS 2 mcap bag written with
    rosbags); the frames from the bag equal the frames from the capture."""
    from glassrs.io.bag import _typestore
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = data_path(*SMALL)
    pkts = udp_payloads(path)
    store = _typestore()
    T = store.types
    Time = T["builtin_interfaces/msg/Time"]
    Packet = T["velodyne_msgs/msg/VelodynePacket"]
    packets = [
        Packet(stamp=Time(sec=100, nanosec=1000 * i), data=np.frombuffer(p, np.uint8))
        for i, p in enumerate(pkts)
    ]
    bag = tmp_path / "vscan"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/velodyne_packets", "velodyne_msgs/msg/VelodyneScan", typestore=store)
        for k in range(0, len(packets), 30):  # three messages
            msg = T["velodyne_msgs/msg/VelodyneScan"](
                header=T["std_msgs/msg/Header"](stamp=Time(sec=100, nanosec=0), frame_id="velodyne"),
                packets=packets[k : k + 30],
            )
            w.write(c, k + 1, store.serialize_cdr(msg, "velodyne_msgs/msg/VelodyneScan"))
    it = glassrs.open(bag)
    from_bag = list(it)
    from_pcap = list(glassrs.open(path))
    assert it.stats["messages"] == 3 and it.stats["packets"] == len(pkts)
    assert len(from_bag) == len(from_pcap)
    for a, b in zip(from_pcap, from_bag, strict=True):
        np.testing.assert_array_equal(a.range, b.range)
        np.testing.assert_array_equal(a.azimuth_deg, b.azimuth_deg)


def test_real_frame_as_an_unordered_cloud_is_organised_back():
    """VeloView's frame 16 (13,860 points) flattened to a shuffled cloud with VLP-16 laser ids as
    rings, and without rings: every point comes back, rows bottom-up at the sensor's elevations."""
    from glassrs.io import pointcloud as pc

    f = list(glassrs.open(data_path(*VELOVIEW)))[16]
    cloud = pc.frame_to_cloud(f)
    laser_id = np.array([list(_core.elevation_table("VLP-16")).index(e) for e in f.elevation_deg])
    cloud["ring"] = laser_id[cloud["ring"]]  # interleaved ids, as the sensor numbers its lasers
    np.random.default_rng(0).shuffle(cloud)
    for pts, kw in ((cloud, {}), (cloud[["x", "y", "z", "intensity"]], {"sensor": "VLP-16"})):
        g, rep = pc.organize(pts, **kw)
        assert rep["placed"] == 13860 and rep["duplicates"] == rep["unmatched"] == 0  # VeloView: 13,860
        assert rep["reordered"]
        np.testing.assert_allclose(g.elevation_deg, np.arange(-15, 16, 2), atol=1e-3)
        for row in range(16):  # the same ranges on each ring
            a = np.sort(f.range[row][np.isfinite(f.range[row])])
            b = np.sort(g.range[row][np.isfinite(g.range[row])])
            np.testing.assert_allclose(a, b, rtol=1e-6)
