"""Mutated files through every reader glassrs parses in Python (or hands to the core from Python):
ROS 1 / ROS 2 bags (rosbags), pcap captures, npz scan and truth files, TUM trajectories,
calibration files (velodyne_pointcloud YAML, VeloView XML), map_server yaml + PGM. Each starts
from a small valid file written here, is mutated by hypothesis (bytes overwritten, inserted,
cut; values replaced by hostile ones) and read: the reader returns sane content or raises a
:class:`glassrs.GlassrsError` — never a bare ``KeyError`` / ``UnicodeDecodeError`` /
``OverflowError`` / ``zipfile.BadZipFile`` from inside, never a hang or a crash.
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path
from typing import Any

import glassrs
import numpy as np
import pytest
from glassrs import _core
from glassrs.errors import GlassrsError
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SETTINGS = settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@st.composite
def mutations(draw: st.DrawFn, data: bytes, max_edits: int = 4) -> bytes:
    """`data` with a few edits: bytes overwritten (often in the first 256, where the headers are),
    a run inserted or deleted, or the tail cut off."""
    b = bytearray(data)
    for _ in range(draw(st.integers(1, max_edits))):
        if not b:
            break
        kind = draw(st.sampled_from(["set", "set_head", "insert", "delete", "cut", "ff"]))
        i = draw(st.integers(0, len(b) - 1))
        if kind == "set_head":
            i = draw(st.integers(0, min(255, len(b) - 1)))
        if kind in ("set", "set_head"):
            b[i] = draw(st.integers(0, 255))
        elif kind == "ff":
            n = draw(st.integers(1, 8))
            b[i : i + n] = b"\xff" * len(b[i : i + n])
        elif kind == "insert":
            b[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif kind == "delete":
            del b[i : i + draw(st.integers(1, 64))]
        else:
            del b[i:]
    return bytes(b)


def read_all(fn: Any, *args: Any, limit: int = 1000, **kw: Any) -> list[Any] | None:
    """Every item of `fn(*args, **kw)` (an iterable), or None when it raised a GlassrsError."""
    out: list[Any] = []
    try:
        for k, item in enumerate(fn(*args, **kw)):
            out.append(item)
            assert k < limit, "reader does not end"
    except GlassrsError as e:
        assert str(e).strip()
        return None
    return out


def check_frames(frames: list[Any]) -> None:
    for f in frames:
        assert isinstance(f, glassrs.Frame)
        r = f.range
        assert r.shape == (f.rings, f.columns)
        assert not (r < 0).any()
        assert np.isfinite(f.elevation_deg).all() and np.isfinite(f.azimuth_deg).all()


# ---------------------------------------------------------------------------------------------------
# ROS bags

rosbags = pytest.importorskip("rosbags")


VLP16_RANGES = (2.0 + (np.arange(16 * 48) % 50) * 0.1).astype(np.float32).reshape(16, 48)


def _vlp16_packets() -> list[bytes]:
    """Two rotations of a 48-column frame with ranges VLP16_RANGES, as VLP-16 data packets."""
    el = np.sort(np.asarray(_core.elevation_table("VLP-16"), np.float32))
    az = (360.0 - 7.5 * np.arange(48)).astype(np.float32) % 360
    f = _core.Frame(VLP16_RANGES, az, el, intensity=np.full((16, 48), 20, np.float32))
    return _core.encode_packets(f) * 2


def _write_bag(path: Path, kind: str) -> None:
    from glassrs.io.bag import _typestore
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    store = _typestore()
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"]
    header = T["std_msgs/msg/Header"](stamp=stamp(sec=100, nanosec=0), frame_id="velodyne")
    pk = T["velodyne_msgs/msg/VelodynePacket"]
    packets = [
        pk(stamp=stamp(sec=100, nanosec=1000 * k), data=np.frombuffer(p, np.uint8))
        for k, p in enumerate(_vlp16_packets())
    ]
    scan = T["velodyne_msgs/msg/VelodyneScan"](header=header, packets=packets)
    laser = T["sensor_msgs/msg/LaserScan"](
        header=header,
        angle_min=-1.0,
        angle_max=1.0,
        angle_increment=0.1,
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.1,
        range_max=30.0,
        ranges=np.linspace(0.5, 5, 21).astype(np.float32),
        intensities=np.zeros(0, np.float32),
    )
    if kind == "ros1":
        writer: Any = Writer1(path)
        ser = store.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
        ser = store.serialize_cdr
    with writer:
        c = writer.add_connection("/velodyne_packets", "velodyne_msgs/msg/VelodyneScan", typestore=store)
        writer.write(c, 1, ser(scan, "velodyne_msgs/msg/VelodyneScan"))
        c = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        for t in range(2, 5):
            writer.write(c, t, ser(laser, "sensor_msgs/msg/LaserScan"))


@pytest.fixture(scope="module")
def bags(tmp_path_factory: Any) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bags")
    out = {}
    for kind in ("ros1", "sqlite3", "mcap"):
        p = d / ("b.bag" if kind == "ros1" else kind)
        _write_bag(p, kind)
        out[kind] = p
    return out


def _storage_file(p: Path) -> Path:
    return p if p.is_file() else next(f for f in p.iterdir() if f.suffix in (".db3", ".mcap"))


def test_the_bags_read_back(bags: dict[str, Path]) -> None:
    # (the starting point of the mutations: what the unmutated bags hold)
    for p in bags.values():
        frames = list(glassrs.open(p, topic="/velodyne_packets"))
        assert [f.columns for f in frames] == [48, 48]
        for f in frames:
            np.testing.assert_allclose(f.range, VLP16_RANGES, atol=0.002)  # the 2 mm distance unit
        scans = list(glassrs.open(p, topic="/scan"))
        assert len(scans) == 3
        np.testing.assert_allclose(scans[0].range[0], np.linspace(0.5, 5, 21), rtol=1e-6)


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
@SETTINGS
@given(data=st.data(), topic=st.sampled_from(["/velodyne_packets", "/scan", None]))
def test_mutated_bags(
    bags: dict[str, Path], tmp_path: Path, kind: str, data: st.DataObject, topic: Any
) -> None:
    src = bags[kind]
    dst = tmp_path / src.name
    if src.is_dir():
        import shutil

        if dst.exists():
            shutil.rmtree(dst)
        shutil.copytree(src, dst)
        target = _storage_file(dst)
        # the metadata is mutated too, now and then
        if data.draw(st.booleans()):
            target = dst / "metadata.yaml"
    else:
        target = dst
        import shutil

        shutil.copy(src, dst)
    target.write_bytes(data.draw(mutations(target.read_bytes())))
    frames = read_all(glassrs.open, dst, topic=topic)
    if frames is not None:
        check_frames(frames)


# ---------------------------------------------------------------------------------------------------
# pcap captures (Python entry: glassrs.open → the core reader)


@pytest.fixture(scope="module")
def pcap_bytes(tmp_path_factory: Any) -> bytes:
    p = tmp_path_factory.mktemp("pcap") / "c.pcap"
    el = np.sort(np.asarray(_core.elevation_table("VLP-16"), np.float32))
    az = (360.0 - 7.5 * np.arange(48)).astype(np.float32) % 360
    f = _core.Frame(np.full((16, 48), 3.0, np.float32), az, el)
    glassrs.sensors.write_pcap(p, [f, f])
    return p.read_bytes()


@SETTINGS
@given(data=st.data(), sensor=st.sampled_from(["auto", "VLP-16", "RS-16"]))
def test_mutated_pcap(pcap_bytes: bytes, tmp_path: Path, data: st.DataObject, sensor: str) -> None:
    p = tmp_path / "m.pcap"
    p.write_bytes(data.draw(mutations(pcap_bytes, 6)))
    frames = read_all(glassrs.open, p, sensor=sensor)
    if frames is not None:
        check_frames(frames)


# ---------------------------------------------------------------------------------------------------
# npz files: confmap scans and simulator truth

HOSTILE_ARRAYS = st.sampled_from(
    [
        np.zeros((2, 5), np.float32),
        np.zeros((0, 0)),
        np.array(3.0),
        np.array([1.0, 2.0]),
        np.array(["a", "b"]),
        np.zeros((2, 5), np.complex64),
        np.array([1e300]),
        np.array([math.nan]),
        np.zeros((2, 5, 1), np.uint8),
        np.array(2**62, np.int64),
        np.array(True),
    ]
)


@SETTINGS
@given(
    arrays=st.dictionaries(
        st.sampled_from(["ranges", "intensities", "angle_min", "angle_increment", "timestamp_s", "x"]),
        HOSTILE_ARRAYS,
    )
)
def test_scan_npz_with_arbitrary_arrays(tmp_path: Path, arrays: dict[str, np.ndarray]) -> None:
    from glassrs.confmap.scans import load_scans

    p = tmp_path / "s.npz"
    np.savez(p, **arrays)
    try:
        s = load_scans(p)
    except GlassrsError as e:
        assert str(e).strip()
        return
    assert s.ranges.ndim == 2 and s.timestamp_s.shape == (s.ranges.shape[0],)
    assert math.isfinite(s.angle_min) and math.isfinite(s.angle_increment)


def _scan_npz() -> bytes:
    buf = io.BytesIO()
    np.savez(
        buf,
        ranges=np.ones((3, 8), np.float32),
        intensities=np.zeros((3, 8), np.float32),
        angle_min=np.float64(-1.0),
        angle_increment=np.float64(0.25),
        timestamp_s=np.arange(3.0),
    )
    return buf.getvalue()


@SETTINGS
@given(data=st.data())
def test_mutated_scan_npz(tmp_path: Path, data: st.DataObject) -> None:
    from glassrs.confmap.scans import load_scans

    p = tmp_path / "s.npz"
    p.write_bytes(data.draw(mutations(_scan_npz())))
    try:
        s = load_scans(p)
    except GlassrsError:
        return
    assert s.ranges.shape[0] == s.timestamp_s.shape[0]


def _truth_npz() -> bytes:
    import tempfile

    scene = glassrs.sim.scene(glassrs.sim.list_scenes()[0])
    _, truth = scene.simulate(frames=1)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "t.npz"
        truth.save_npz(p)
        return p.read_bytes()


TRUTH_NPZ = _truth_npz()


@SETTINGS
@given(data=st.data())
def test_mutated_truth_npz(tmp_path: Path, data: st.DataObject) -> None:
    from glassrs.sim import Truth

    p = tmp_path / "t.npz"
    p.write_bytes(data.draw(mutations(TRUTH_NPZ)))
    try:
        t = Truth.load_npz(p)
    except GlassrsError:
        return
    assert t.labels.ndim >= 2


# ---------------------------------------------------------------------------------------------------
# TUM trajectories

TUM = (
    "# t tx ty tz qx qy qz qw\n0.0 1 2 3 0 0 0 1\n0.1 1.5 2 3 0 0 0.7071 0.7071\n0.2 2 2 3 0.5 0.5 0.5 0.5\n"
)
HOSTILE_TOKENS = ["nan", "inf", "-inf", "1e400", "1" + "0" * 400, "0x10", "1_000", "", "\x00", "é", "1e-400"]


@SETTINGS
@given(data=st.data())
def test_mutated_tum(tmp_path: Path, data: st.DataObject) -> None:
    text = TUM
    if data.draw(st.booleans()):
        toks = text.split(" ")
        for _ in range(data.draw(st.integers(1, 3))):
            toks[data.draw(st.integers(0, len(toks) - 1))] = data.draw(st.sampled_from(HOSTILE_TOKENS))
        raw = " ".join(toks).encode("utf-8", "surrogatepass")
    else:
        raw = data.draw(mutations(text.encode()))
    p = tmp_path / "t.tum"
    p.write_bytes(raw)
    try:
        t, m = glassrs.trajectory.read_tum(p)
    except GlassrsError:
        return
    assert t.shape == (m.shape[0],) and m.shape[1:] == (4, 4)
    assert np.isfinite(t).all() and np.isfinite(m).all()
    np.testing.assert_allclose(
        m[:, :3, :3] @ m[:, :3, :3].transpose(0, 2, 1), np.broadcast_to(np.eye(3), (len(t), 3, 3)), atol=1e-9
    )


# ---------------------------------------------------------------------------------------------------
# calibration files

_EL = [-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15]


def _yaml_calibration() -> str:
    rows = "".join(
        f"  - {{laser_id: {k}, rot_correction: 0.0, vert_correction: {math.radians(e)!r}, "
        f"dist_correction: 0.0, vert_offset_correction: 0.0}}\n"
        for k, e in enumerate(_EL)
    )
    return f"lasers:\n{rows}num_lasers: 16\ndistance_resolution: 0.002\n"


def _xml_calibration() -> str:
    items = "".join(
        f"<item><px><id_>{k}</id_><rotCorrection_>0</rotCorrection_><vertCorrection_>{e}</vertCorrection_>"
        f"<distCorrection_>0</distCorrection_></px></item>"
        for k, e in enumerate(_EL)
    )
    return (
        '<?xml version="1.0"?><boost_serialization><DB><distLSB_>0.2</distLSB_>'
        f"<points_><count>16</count>{items}</points_></DB></boost_serialization>"
    )


HOSTILE_VALUES = [
    "1" + "0" * 400,  # an int too large for a float
    "-1" + "0" * 400,
    "1e400",
    ".nan",
    ".inf",
    "nan",
    "[1, 2]",
    "{a: 1}",
    "null",
    "true",
    "'x'",
    "!!binary aGk=",
    "&a [*a]",
    "0x7fffffffffffffffffffffff",
]


def _check_calibration(c: dict[str, list[float]]) -> None:
    assert len(c["elevation_deg"]) == 16 and len(c["azimuth_offset_deg"]) == 16
    assert all(math.isfinite(v) and abs(v) <= 90 for v in c["elevation_deg"])
    assert all(math.isfinite(v) and abs(v) <= 180 for v in c["azimuth_offset_deg"])
    # and the decoder takes it
    glassrs.sensors.PacketDecoder("VLP-16", calibration=c)


@SETTINGS
@given(data=st.data(), xml=st.booleans())
def test_mutated_calibration(tmp_path: Path, data: st.DataObject, xml: bool) -> None:
    text = _xml_calibration() if xml else _yaml_calibration()
    if data.draw(st.booleans()):
        # a value replaced by a hostile one
        spans = [m.span(1) for m in re.finditer(r"(?:: |>)(-?[0-9.e-]+)", text)]
        a, b = data.draw(st.sampled_from(spans))
        v = data.draw(st.sampled_from(HOSTILE_VALUES))
        raw = (text[:a] + v + text[b:]).encode()
    else:
        raw = data.draw(mutations(text.encode(), 6))
    p = tmp_path / ("c.xml" if xml else "c.yaml")
    p.write_bytes(raw)
    try:
        c = glassrs.sensors.load_calibration(p)
    except GlassrsError as e:
        assert str(p) in str(e)
        return
    _check_calibration(c)


# ---------------------------------------------------------------------------------------------------
# map_server yaml + PGM

_MAP_YAML = (
    "image: map.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
)
MAP_VALUES = [*HOSTILE_VALUES, "[.nan, 0, 0]", "[1e400, 0, 0]", "[1" + "0" * 400 + ", 0, 0]", "map.png", "''"]


def _pgm() -> bytes:
    px = np.array([[0, 254, 205], [100, 0, 254]], np.uint8)
    return b"P5\n# glassrs\n3 2\n255\n" + px.tobytes()


@SETTINGS
@given(data=st.data())
def test_mutated_map(tmp_path: Path, data: st.DataObject) -> None:
    from glassrs.maps.map_server import load_map

    y, img = _MAP_YAML.encode(), _pgm()
    what = data.draw(st.sampled_from(["yaml", "pgm", "value"]))
    if what == "yaml":
        y = data.draw(mutations(y))
    elif what == "pgm":
        img = data.draw(mutations(img))
    else:
        lines = _MAP_YAML.splitlines()
        k = data.draw(st.integers(0, len(lines) - 1))
        key = lines[k].split(":")[0]
        lines[k] = f"{key}: {data.draw(st.sampled_from(MAP_VALUES))}"
        y = "\n".join(lines).encode()
    (tmp_path / "map.yaml").write_bytes(y)
    (tmp_path / "map.pgm").write_bytes(img)
    try:
        m = load_map(tmp_path / "map.yaml")
    except GlassrsError as e:
        assert str(e).strip()
        return
    assert m.data.dtype == np.int8 and m.data.ndim == 2
    assert ((m.data == -1) | ((m.data >= 0) & (m.data <= 100))).all()
    assert math.isfinite(m.resolution) and m.resolution > 0
    assert all(math.isfinite(v) for v in m.origin)


def test_shared_data_bag_truncated(shared_data: Any, tmp_path: Path) -> None:
    """A real capture cut at a few places still reads to frames or a GlassrsError."""
    src = shared_data("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap")
    raw = src.read_bytes()
    for frac in (0.1, 0.5, 0.9):
        p = tmp_path / f"cut{frac}.pcap"
        p.write_bytes(raw[: int(len(raw) * frac)])
        frames = read_all(glassrs.open, p)
        if frames is not None:
            check_frames(frames)


# ---------------------------------------------------------------------------------------------------
# regressions found by the tests above (issue 21)


def test_broken_npz_files_are_format_errors(tmp_path: Path) -> None:
    from glassrs.confmap.scans import load_scans
    from glassrs.sim import Truth

    good = _scan_npz()
    cases = {
        "cut.npz": good[: len(good) // 2],  # was zipfile.BadZipFile / EOFError
        "text.npz": b"not an archive at all",  # was ValueError (pickled data refused)
        "empty.npz": b"",
    }
    for name, raw in cases.items():
        (tmp_path / name).write_bytes(raw)
        with pytest.raises(glassrs.FormatError, match=name):
            load_scans(tmp_path / name)
        with pytest.raises(glassrs.FormatError, match=name):
            Truth.load_npz(tmp_path / name)
    # a non-scalar angle was a TypeError from float()
    p = tmp_path / "s.npz"
    np.savez(p, ranges=np.ones((2, 3)), angle_min=np.zeros(2), angle_increment=0.1, timestamp_s=np.zeros(2))
    with pytest.raises(glassrs.FormatError, match="angle_min"):
        load_scans(p)
    with pytest.raises(glassrs.SourceError):
        load_scans(tmp_path / "missing.npz")


def test_a_400_digit_number_is_a_format_error(tmp_path: Path) -> None:
    from glassrs.maps.map_server import load_map

    big = "1" + "0" * 400  # YAML reads it as an int float() cannot convert: was OverflowError
    p = tmp_path / "c.yaml"
    p.write_text(
        re.sub(r"vert_correction: [-0-9.e]+", f"vert_correction: {big}", _yaml_calibration(), count=1)
    )
    with pytest.raises(glassrs.FormatError, match="vert_correction"):
        glassrs.sensors.load_calibration(p)
    (tmp_path / "map.pgm").write_bytes(_pgm())
    for line, key in ((f"resolution: {big}", "resolution"), (f"origin: [{big}, 0, 0]", "origin")):
        y = (
            _MAP_YAML.replace("resolution: 0.05", line)
            if key == "resolution"
            else _MAP_YAML.replace("origin: [-1.0, -2.0, 0.0]", line)
        )
        (tmp_path / "map.yaml").write_text(y)
        with pytest.raises(glassrs.FormatError, match=key):
            load_map(tmp_path / "map.yaml")


def test_map_yaml_not_utf8_or_non_finite_origin_is_a_format_error(tmp_path: Path) -> None:
    from glassrs.maps.map_server import load_map

    (tmp_path / "map.pgm").write_bytes(_pgm())
    (tmp_path / "map.yaml").write_bytes(b"\x80" + _MAP_YAML.encode())  # was UnicodeDecodeError
    with pytest.raises(glassrs.FormatError, match="map.yaml"):
        load_map(tmp_path / "map.yaml")
    (tmp_path / "map.yaml").write_text(_MAP_YAML.replace("[-1.0, -2.0, 0.0]", "[.nan, 0, 0]"))  # was accepted
    with pytest.raises(glassrs.FormatError, match="origin"):
        load_map(tmp_path / "map.yaml")
