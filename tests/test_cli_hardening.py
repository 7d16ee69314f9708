"""Bad input, tried as a hostile user would: every case gets a clear one-line answer that names what
was wrong, never a traceback, a silently wrong result or lost work. Captures are built here (sensor
packets from the simulator, wrapped in Ethernet / IPv4 / UDP records) so that no data is needed."""

from __future__ import annotations

import json
import socket
import struct
import threading
import time

import glassrs
import numpy as np
import pytest
from glassrs import _core, sim
from glassrs.cli import main
from glassrs.io.bag import _typestore

# --- captures made here ---


def udp_record(dst: int, payload: bytes) -> bytes:
    udp = struct.pack(">HHHH", 2368, dst, 8 + len(payload), 0) + payload
    ip = struct.pack(
        ">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0, 0, 64, 17, 0, b"\xc0\xa8\x01\xc9", b"\xff" * 4
    )
    return b"\xff" * 6 + b"\x00\x11\x22\x33\x44\x55" + b"\x08\x00" + ip + udp


def pcap(records: list[bytes], linktype: int = 1, times: list[float] | None = None) -> bytes:
    out = [struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, linktype)]
    for i, rec in enumerate(records):
        t = times[i] if times is not None else 100.0 + 0.001 * i
        out.append(struct.pack("<IIII", int(t), int(round((t % 1) * 1e6)), len(rec), len(rec)) + rec)
    return b"".join(out)


def pcapng(records: list[bytes], torn: bool = False) -> bytes:
    def block(btype: int, body: bytes, trailing_extra: int = 0) -> bytes:
        n = 12 + len(body)
        return struct.pack("<II", btype, n) + body + struct.pack("<I", n + trailing_extra)

    out = [
        block(0x0A0D0D0A, struct.pack("<IHHq", 0x1A2B3C4D, 1, 0, -1)),
        block(1, struct.pack("<HHI", 1, 0, 65535)),
    ]
    for i, rec in enumerate(records):
        body = struct.pack("<IIIII", 0, 0, i, len(rec), len(rec)) + rec + b"\0" * ((-len(rec)) % 4)
        out.append(block(6, body, 4 if (torn and i == 1) else 0))
    return b"".join(out)


@pytest.fixture(scope="module")
def walk():
    """Three simulated VLP-16 rotations at 10 Hz and their data packets (one per 24 columns)."""
    frames, _ = sim.scene("two_panes").simulate("VLP-16", frames=3, seed=1)
    packets = [p for f in frames for p in _core.encode_packets(f, "VLP-16")]
    return frames, packets


@pytest.fixture
def capture(tmp_path, walk):
    frames, _ = walk
    p = tmp_path / "walk.pcap"
    glassrs.sensors.write_pcap(p, frames, "VLP-16")
    return p


def err_of(capsys) -> str:
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return cap.err


# --- 1. a capture with no decodable frame says why ---


@pytest.mark.parametrize(
    "make, why",
    [
        (
            lambda pk: pcap([udp_record(2368, b"x" * 500)] * 20),
            "20 datagrams on the data port have the wrong size",
        ),
        (lambda pk: pcap([udp_record(2368, p) for p in pk[:20]], linktype=147), "20 records are not UDP"),
        (lambda pk: pcapng([udp_record(2368, p) for p in pk[:5]], torn=True), "trailing length"),
        (lambda pk: pcap([udp_record(8308, b"\0" * 512)] * 7), "7 UDP datagrams went to other ports"),
    ],
    ids=["other-protocol-on-2368", "unknown-link-type", "torn-pcapng-block", "position-packets-only"],
)
def test_info_on_a_capture_without_frames_says_why(tmp_path, capsys, walk, make, why):
    p = tmp_path / "c.pcap"
    p.write_bytes(make(walk[1]))
    assert main(["info", str(p), "--no-progress"]) == 1
    assert why in err_of(capsys)


def test_a_wrong_sensor_names_the_port_it_expected(capture, capsys):
    assert main(["info", str(capture), "--sensor", "RS-16", "--no-progress"]) == 1
    err = err_of(capsys)
    assert "no frame decoded" in err and "RS-16 data is expected on port 6699" in err


# --- 2, 3. bad option values are usage errors naming the option ---


@pytest.mark.parametrize(
    "extra, option",
    [
        (["--port", "99999"], "--port"),
        (["--port", "-1"], "--port"),
        (["--frames", "0"], "--frames"),
        (["--frames", "-3"], "--frames"),
        (["--idle", "nan"], "--idle"),
        (["--idle", "-1"], "--idle"),
    ],
)
def test_bad_option_values_are_usage_errors(capture, capsys, extra, option):
    with pytest.raises(SystemExit) as e:
        main(["info", str(capture), *extra])
    assert e.value.code == 2 and f"argument {option}" in err_of(capsys)


def test_api_port_out_of_range_names_the_argument(capture):
    with pytest.raises(glassrs.InputError, match="port"):
        glassrs.open(capture, port=99999)


# --- 4. one corrupt packet or message in a bag is a counted skip, as in a capture ---


def test_corrupt_packet_and_message_in_a_ros2_bag_are_counted_skips(tmp_path, walk):
    from rosbags.rosbag2 import StoragePlugin, Writer

    frames, packets = walk
    store = _typestore()
    T = store.types
    Time = T["builtin_interfaces/msg/Time"]
    Packet = T["velodyne_msgs/msg/VelodynePacket"]
    raw = [bytearray(p) for p in packets]
    raw[30][0:2] = b"\x00\x00"  # a block flag that is not FF EE
    pk = [
        Packet(stamp=Time(sec=100, nanosec=1000 * i), data=np.frombuffer(bytes(p), np.uint8))
        for i, p in enumerate(raw)
    ]
    bag = tmp_path / "scan"
    per = len(pk) // 3
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/velodyne_packets", "velodyne_msgs/msg/VelodyneScan", typestore=store)
        for k in range(3):
            msg = T["velodyne_msgs/msg/VelodyneScan"](
                header=T["std_msgs/msg/Header"](stamp=Time(sec=100, nanosec=0), frame_id="velodyne"),
                packets=pk[k * per : (k + 1) * per],
            )
            w.write(c, k + 1, store.serialize_cdr(msg, "velodyne_msgs/msg/VelodyneScan"))
        w.write(c, 10, b"\x00\x01\x00\x00 garbage, not CDR")
    it = glassrs.open(bag)
    out = list(it)
    assert it.stats["messages"] == 4 and it.stats["bad_messages"] == 1
    assert it.stats["bad_packets"] == 1 and it.stats["packets"] == 3 * per - 1
    assert "message 4 on /velodyne_packets" in it.first_error and str(bag) in it.first_error
    assert sum(f.valid_points for f in out) > 0.9 * sum(f.valid_points for f in frames)


# --- 5. a bad datagram in a live stream is counted, and the stream goes on ---


def test_udp_stream_counts_bad_datagrams_and_goes_on(walk):
    frames, packets = walk
    rx = _core.UdpReceiver("127.0.0.1:0")
    bad = bytearray(packets[10])
    bad[0:2] = b"\x00\x00"
    stream = packets[:10] + [bytes(bad), b"short"] + packets[10:]
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for k, p in enumerate(stream):
        tx.sendto(p, rx.local_addr)
        time.sleep(0.002 if k < 12 else 0.0005)  # paced, so that a loaded machine's kernel keeps them
    tx.close()
    it = glassrs.io.udp.read_udp("127.0.0.1:0", receiver=rx, idle_timeout=0.5)
    out = list(it)
    s = it.stats
    assert s["dropped"] == 0 and s["datagrams"] == rx.stats["received"] >= len(stream) - 20
    assert s["bad_packets"] == 1 and s["wrong_size"] == 1 and s["packets"] == s["datagrams"] - 2
    assert len(out) >= len(frames) - 1 and sum(f.valid_points for f in out) > 0


# --- 6, 7, 8, 9. detect: output paths checked before the work, the path written is the path said ---


def test_detect_output_folder_missing_is_refused_before_the_work(capture, capsys, tmp_path):
    assert main(["detect", str(capture), "--out", str(tmp_path / "missing" / "o.npz"), "--quiet"]) == 1
    assert "does not exist" in err_of(capsys)


def test_detect_out_without_suffix_writes_and_reports_npz(capture, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["detect", str(capture), "--out", "noext"]) == 0
    err = err_of(capsys)
    assert (tmp_path / "noext.npz").is_file() and "wrote noext.npz" in err
    (tmp_path / "adir").mkdir()
    assert main(["detect", str(capture), "--out", "adir", "--quiet"]) == 0  # adir.npz beside the folder
    assert (tmp_path / "adir.npz").is_file()
    (tmp_path / "d.npz").mkdir()
    assert main(["detect", str(capture), "--out", "d.npz", "--quiet"]) == 1
    assert "a folder" in err_of(capsys)


def test_detect_npz_sources_that_are_not_frames(tmp_path, capsys):
    text = tmp_path / "notes.npz"
    text.write_text("not an archive at all\n")
    assert main(["detect", str(text), "--out", str(tmp_path / "o.npz"), "--quiet"]) == 1
    assert "not an npz archive" in err_of(capsys)
    partial = tmp_path / "partial.npz"
    np.savez(partial, range=np.ones((1, 16, 10)), elevation_deg=np.linspace(-15, 15, 16))
    assert main(["detect", str(partial), "--out", str(tmp_path / "o.npz"), "--quiet"]) == 1
    assert "missing azimuth_deg" in err_of(capsys)


# --- 10. poses that do not cover the frames are refused, with both time ranges ---


def test_poses_outside_the_frames_time_are_refused(capture, tmp_path, capsys, walk):
    frames, _ = walk
    tum = tmp_path / "early.tum"
    tum.write_text("1000.0 0 0 0 0 0 0 1\n1001.0 1 0 0 0 0 0 1\n")  # another clock than the frames'

    out = tmp_path / "o.npz"
    assert main(["detect", str(capture), "--poses", str(tum), "--out", str(out), "--quiet"]) == 1
    err = err_of(capsys)
    assert "outside the trajectory's 1000.000–1001.000 s" in err and "--pose-offset" in err
    assert not out.exists()
    # the same trajectory on the frames' clock, through --pose-offset
    t0 = float(frames[0].timestamp)
    off = 1000.0 - t0
    rc = main(
        ["detect", str(capture), "--poses", str(tum), "--pose-offset", f"{off}", "--out", str(out), "--quiet"]
    )
    assert rc == 0
    poses = np.load(out)["poses"]
    assert poses.shape[1:] == (4, 4) and np.isfinite(poses).all()


# --- 11. Ctrl-C keeps what was detected so far ---


def test_ctrl_c_writes_what_was_detected(tmp_path, capsys, monkeypatch, walk):
    from glassrs.cli import detect

    frames, _ = walk

    def interrupted(_args):
        yield from frames[:2]
        raise KeyboardInterrupt

    monkeypatch.setattr(detect, "_frames", interrupted)
    out = tmp_path / "live.npz"
    assert main(["detect", "udp://127.0.0.1:0", "--out", str(out)]) == 0  # a live stream ends so
    assert "interrupted" in err_of(capsys)
    assert np.load(out)["labels"].shape[0] == 2


# --- 12, 13. sim --truth and demo --out checked before the work ---


def test_sim_truth_in_a_missing_folder(tmp_path, capsys):
    assert main(["sim", "two_panes", "--truth", str(tmp_path / "no" / "t.npz")]) == 1
    assert "does not exist" in err_of(capsys)


def test_demo_out_is_an_existing_file(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("mine")
    assert main(["demo", "--out", str(f)]) == 1
    assert "an existing file" in err_of(capsys) and f.read_text() == "mine"


# --- 14. negative integers are InputErrors naming the argument ---


def test_negative_integers_name_the_argument(walk):
    f = walk[0][0]
    with pytest.raises(glassrs.InputError, match="index"):
        f.layer(-1)
    for kw in ("min_count", "ddof"):
        with pytest.raises(glassrs.InputError, match=kw):
            _core.rolling_stats(np.ones(5), 1, 1, **{kw: -2})
    with pytest.raises(glassrs.InputError, match="capacity"):
        _core.UdpReceiver("127.0.0.1:0", capacity=-5)
    with pytest.raises(glassrs.InputError, match="seed"):
        _core.SimScene.random(-1)


# --- 15. the rate of a capture of partial frames comes from the packets ---


def test_rate_of_partial_frames_comes_from_the_packets(tmp_path, capsys, walk):
    frames, packets = walk
    # a capture that starts and ends mid-rotation, at the simulator's 10 Hz and packet rate
    cut = packets[40:-40]
    dt = 0.1 / (len(packets) / 3)
    p = tmp_path / "cut.pcap"
    p.write_bytes(pcap([udp_record(2368, x) for x in cut], times=[100.0 + dt * i for i in range(len(cut))]))
    assert main(["info", str(p), "--no-progress"]) == 0
    out = capsys.readouterr().out
    (line,) = [x for x in out.splitlines() if x.startswith("rate ")]
    rate = float(line.split()[1])
    assert rate == pytest.approx(10.0, abs=0.05)


# --- the lax cases, decided: refused with a clear message ---


def test_values_a_frame_cannot_hold_are_refused():
    az = np.linspace(0, 359, 8)
    el = np.linspace(-15, 15, 16)
    with pytest.raises(glassrs.InputError, match="complex"):
        glassrs.Frame(np.ones((16, 8)) + 1j, az, el)
    r = np.ones((16, 8))
    r[3, 4] = 1e300
    with pytest.raises(glassrs.InputError, match="range"):
        glassrs.Frame(r, az, el)
    with pytest.raises(glassrs.InputError, match=r"elevation_deg\[15\]"):
        glassrs.Frame(np.ones((16, 8)), az, np.r_[el[:-1], 1000.0])


def test_a_ring_id_beyond_any_lidar_is_refused():
    from glassrs.io import pointcloud as pc

    cloud = np.zeros(3, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "u2")])
    cloud["x"] = [1, 2, 3]
    cloud["ring"] = [0, 1, 1000]
    with pytest.raises(glassrs.InputError, match="ring: id 1000"):
        pc.organize(cloud)


def test_threads_sharing_one_capture_iterator_each_get_frames(capture):
    n_alone = len(list(glassrs.open(capture)))
    it = glassrs.open(capture)
    got: list[int] = []
    errors: list[BaseException] = []

    def reader():
        try:
            for f in it:
                got.append(f.columns)
        except BaseException as e:  # noqa: BLE001 - the test reports it
            errors.append(e)

    threads = [threading.Thread(target=reader) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(got) == n_alone


def test_tum_poses_give_the_nearest_pose_and_refuse_times_outside(tmp_path):
    from glassrs.trajectory import TumPoses, pose_at

    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(10, 20, 50))
    lines = [f"{x:.9f} {i} 0 0 0 0 0 1" for i, x in enumerate(rng.permutation(t))]  # any order
    p = tmp_path / "t.tum"
    p.write_text("\n".join(lines) + "\n")
    look = TumPoses(p)
    times, poses = glassrs.trajectory.read_tum(p)
    for q in rng.uniform(9.6, 20.4, 200):
        np.testing.assert_array_equal(look(q), pose_at(times, poses, q))
    with pytest.raises(glassrs.InputError, match="outside the trajectory"):
        look(21.0)
    assert TumPoses(p, offset_s=10.0)(5.0)[0, 3] == pose_at(times, poses, 15.0)[0, 3]


def test_ctrl_c_ends_a_stream_and_keeps_its_outputs(tmp_path, capsys, monkeypatch, walk):
    from glassrs.cli import _common

    frames, _ = walk

    def live(_args):
        yield from frames[:2]
        raise KeyboardInterrupt

    monkeypatch.setattr(_common, "open_source", live)
    out = tmp_path / "live"
    assert main(["stream", "udp://127.0.0.1:0", "--out", str(out)]) == 0
    assert "stopped by Ctrl-C" in err_of(capsys)
    assert np.load(out / "detections.npz")["labels"].shape[0] == 2
    assert json.loads((out / "stats.json").read_text())["interrupted"] is True
