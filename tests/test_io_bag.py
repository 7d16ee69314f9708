"""ROS 1 / ROS 2 (sqlite3, mcap) bags written with rosbags' own writer, read back through
glassrs.open: PointCloud2 and LaserScan topics, topic choice, errors naming what is there."""

import math

import glassrs
import numpy as np
import pytest
from glassrs.io import laserscan as ls
from glassrs.io import pointcloud as pc
from test_io_pointcloud import VLP16_IDS_EL, known_frame

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

N_CLOUDS = 3


def messages(store, frames):
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"]
    hdr = T["std_msgs/msg/Header"]
    kw = {"seq": 0} if "seq" in hdr.__dataclass_fields__ else {}

    def header(t):
        return hdr(stamp=stamp(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id="velodyne", **kw)

    clouds = []
    for f in frames:
        cloud = pc.frame_to_cloud(f)
        # rings as VLP-16 laser ids (interleaved by elevation), like a raw driver would publish
        id_of_row = np.array([int(np.where(VLP16_IDS_EL == e)[0][0]) for e in f.elevation_deg])
        cloud["ring"] = id_of_row[cloud["ring"]]
        p = pc.frame_to_pointcloud2(glassrs.Frame(f.range, f.azimuth_deg, f.elevation_deg), organized=False)
        fields = [
            T["sensor_msgs/msg/PointField"](name=x.name, offset=x.offset, datatype=x.datatype, count=x.count)
            for x in p["fields"]
        ]
        msg = T["sensor_msgs/msg/PointCloud2"](
            header=header(f.timestamp),
            height=1,
            width=cloud.size,
            fields=fields,
            is_bigendian=False,
            point_step=cloud.dtype.itemsize,
            row_step=cloud.dtype.itemsize * cloud.size,
            data=np.frombuffer(cloud.tobytes(), np.uint8),
            is_dense=True,
        )
        clouds.append(msg)
    scans = []
    for k in range(4):
        r = np.linspace(0.5, 4.0, 181, dtype=np.float32) + k
        r[::17] = np.inf
        scans.append(
            T["sensor_msgs/msg/LaserScan"](
                header=header(100.0 + 0.1 * k),
                angle_min=-math.pi / 2,
                angle_max=math.pi / 2,
                angle_increment=math.pi / 180,
                time_increment=1e-4,
                scan_time=0.1,
                range_min=0.1,
                range_max=30.0,
                ranges=r,
                intensities=np.zeros(0, np.float32),
            )
        )
    return clouds, scans


def write_bag(path, kind, topics=("cloud", "scan", "string")):
    frames = [known_frame(columns=90, seed=s) for s in range(N_CLOUDS)]
    store = get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)
    clouds, scans = messages(store, frames)
    ser = store.serialize_ros1 if kind == "ros1" else store.serialize_cdr
    if kind == "ros1":
        writer = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        t = 1
        if "cloud" in topics:
            c = writer.add_connection("/velodyne_points", "sensor_msgs/msg/PointCloud2", typestore=store)
            for m in clouds:
                writer.write(c, t, ser(m, "sensor_msgs/msg/PointCloud2"))
                t += 1
        if "scan" in topics:
            c = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
            for m in scans:
                writer.write(c, t, ser(m, "sensor_msgs/msg/LaserScan"))
                t += 1
        if "string" in topics:
            c = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            writer.write(c, t, ser(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    return frames, scans


@pytest.mark.parametrize("kind", ["ros1", "sqlite3", "mcap"])
def test_pointcloud2_and_laserscan_topics(tmp_path, kind):
    path = tmp_path / ("b.bag" if kind == "ros1" else "b")
    frames, scans = write_bag(path, kind)
    with pytest.raises(glassrs.SourceError, match="several suitable topics.*/scan.*/velodyne_points"):
        glassrs.open(path)
    got = list(glassrs.open(path, topic="/velodyne_points", columns=90))
    assert len(got) == N_CLOUDS
    for f, g in zip(frames, got, strict=True):
        np.testing.assert_array_equal(np.isnan(f.range), np.isnan(g.range))
        np.testing.assert_allclose(g.range, f.range, rtol=1e-6)
        np.testing.assert_allclose(g.elevation_deg, np.arange(-15, 16, 2), atol=1e-3)
        assert g.timestamp == pytest.approx(f.timestamp, abs=1e-6)
    got = list(glassrs.open(path, topic="/scan"))
    assert len(got) == len(scans)
    for m, g in zip(scans, got, strict=True):
        ok = ls.beam_status(m.ranges, m.range_min, m.range_max) == ls.VALID
        np.testing.assert_array_equal(g.range[0][ok], m.ranges[ok])
        assert np.isnan(g.range[0][~ok]).all()
    with pytest.raises(glassrs.SourceError, match=r"no topic '/points'; topics present: /chatter"):
        glassrs.open(path, topic="/points")
    with pytest.raises(glassrs.SourceError, match="holds std_msgs/msg/String"):
        glassrs.open(path, topic="/chatter")
    assert glassrs.io.bag.bag_topics(path)["/scan"] == ("sensor_msgs/msg/LaserScan", 4)


def test_single_suitable_topic_is_chosen_and_storage_file_opens(tmp_path):
    path = tmp_path / "m"
    write_bag(path, "mcap", topics=("scan", "string"))
    assert len(list(glassrs.open(path))) == 4
    (mcap,) = path.glob("*.mcap")
    assert len(list(glassrs.open(mcap))) == 4


def test_bag_without_a_suitable_topic(tmp_path):
    path = tmp_path / "s.bag"
    write_bag(path, "ros1", topics=("string",))
    with pytest.raises(glassrs.SourceError, match=r"no topic of a supported type.*topics present: /chatter"):
        glassrs.open(path)


def test_ros1_pointcloud_without_ring_field_needs_the_sensor(tmp_path):
    store = get_typestore(Stores.ROS1_NOETIC)
    f = known_frame(columns=90)
    dt = np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3, "offsets": [0, 4, 8], "itemsize": 16})
    cloud = pc.frame_to_cloud(f, dtype=dt)
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    field = T["sensor_msgs/msg/PointField"]
    msg = T["sensor_msgs/msg/PointCloud2"](
        header=T["std_msgs/msg/Header"](seq=1, stamp=stamp, frame_id=""),
        height=1,
        width=cloud.size,
        fields=[field(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")],
        is_bigendian=False,
        point_step=16,
        row_step=16 * cloud.size,
        data=np.frombuffer(cloud.tobytes(), np.uint8),
        is_dense=True,
    )
    path = tmp_path / "nr.bag"
    with Writer1(path) as w:
        c = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=store)
        w.write(c, 1, store.serialize_ros1(msg, "sensor_msgs/msg/PointCloud2"))
    with pytest.raises(glassrs.InputError, match="elevation table"):
        list(glassrs.open(path))
    (g,) = glassrs.open(path, sensor="VLP-16", columns=90)
    np.testing.assert_allclose(g.range, f.range, rtol=1e-6)


@pytest.mark.parametrize(
    "name, content, match",
    [
        ("empty.bag", b"", "empty file"),
        ("garbage.bag", b"\x01\x02 not a bag at all" * 10, "unknown kind"),
        ("fake.bag", b"#ROSBAG V2.0\n" + b"\xff" * 40, "cannot read as a ROS bag"),
        ("fake.db3", b"SQLite format 3\x00" + b"\0" * 100, "cannot read as a ROS bag"),
        ("fake.mcap", b"\x89MCAP0\r\n" + b"\0" * 10, "cannot read as a ROS bag"),
    ],
)
def test_broken_bags_are_source_errors(tmp_path, name, content, match):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(glassrs.SourceError, match=match) as e:
        list(glassrs.open(p))
    assert name in str(e.value)


def test_missing_and_unknown_sources(tmp_path):
    with pytest.raises(glassrs.SourceError, match="no such file"):
        glassrs.open(tmp_path / "nope.pcap")
    (tmp_path / "d").mkdir()
    with pytest.raises(glassrs.SourceError, match="not a ROS 2 bag"):
        glassrs.open(tmp_path / "d")
    assert isinstance(glassrs.SourceError("x"), OSError)
