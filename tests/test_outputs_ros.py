"""The ROS 2 bag, PCD and PLY outputs read back by readers that share no code with the writers:
rosbags' AnyReader and, for MCAP, Foxglove's mcap-ros2 decoder; pypcd4 for PCD; plyfile for PLY.
The truth is the simulated frames and the detections made from them."""

from __future__ import annotations

import math

import glassrs
import numpy as np
import pytest
from glassrs import Label, detect, sim
from glassrs.errors import InputError
from glassrs.io.bag_writer import RosbagWriter, write_bag
from glassrs.io.pcd import write_pcd
from glassrs.maps import OccupancyMap, grid_from_frames
from glassrs.outputs import write_ply
from glassrs.trajectory import quat_to_matrix

# a walk down the glass corridor, turning: a few beams find nothing (no return), some meet glass
YAWS = (0.0, 0.4, -0.7)


@pytest.fixture(scope="module")
def run():
    scene = sim.scene("glass_corridor")
    _, poses = scene.default_trajectory(len(YAWS))
    for p, yaw in zip(poses, YAWS, strict=True):
        c, s = math.cos(yaw), math.sin(yaw)
        p[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ p[:3, :3]
    frames, truth = scene.simulate("VLP-16", poses=poses, timestamps=[10.0, 10.1, 10.2], seed=7)
    det = detect.get("ring")
    dets = [det.detect(f, p) for f, p in zip(frames, truth.poses, strict=True)]
    grid = grid_from_frames(frames, list(truth.poses), points=[d.points for d in dets], resolution=0.1)
    return frames, dets, grid


def test_the_scene_has_what_the_checks_need(run):
    frames, dets, _ = run
    for f, d in zip(frames, dets, strict=True):
        assert 0 < f.valid_points < f.rings * f.columns  # some beams without a return
        assert (d.labels == Label.GLASS).any() or (d.labels == Label.BEHIND_GLASS).any()
    assert all(np.abs(d.pose[:3, :3] - np.eye(3)).max() > 0.1 for d in dets[1:])  # turned poses


def _points(msg):
    """The cloud of a PointCloud2 by its own fields (the reader's view, not the writer's dtype)."""
    codes = {2: "u1", 4: "<u2", 7: "<f4"}
    dt = np.dtype(
        {
            "names": [f.name for f in msg.fields],
            "formats": [codes[f.datatype] for f in msg.fields],
            "offsets": [f.offset for f in msg.fields],
            "itemsize": msg.point_step,
        }
    )
    assert msg.height == 1 and msg.row_step == msg.point_step * msg.width
    return np.frombuffer(bytes(msg.data), dt, count=msg.width)


def _check_cloud(pts, frame, d):
    """Every ring's points are the detection's points with a return of that ring, in column order,
    with the frame's intensity and time offset and the detection's label."""
    assert len(pts) == frame.valid_points
    for r in range(frame.rings):
        mine = pts[pts["ring"] == r]
        ok = np.isfinite(frame.range[r])
        assert len(mine) == ok.sum()
        np.testing.assert_array_equal(mine["x"], d.x[r][ok])
        np.testing.assert_array_equal(mine["y"], d.y[r][ok])
        np.testing.assert_array_equal(mine["z"], d.z[r][ok])
        np.testing.assert_array_equal(mine["label"], d.labels[r][ok])
        np.testing.assert_array_equal(mine["intensity"], frame.intensity[r][ok])
        np.testing.assert_array_equal(mine["time"], frame.time_offset[r][ok])


def _stamp(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _check_pose(pose_msg, d):
    p, q = pose_msg.position, pose_msg.orientation
    m = quat_to_matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
    np.testing.assert_allclose(m, d.pose, atol=1e-12)


def _read_all(bag):
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        for conn, ts, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ts, reader.deserialize(raw, conn.msgtype)))
    return out, types, qos


def test_bag_read_back_by_rosbags(run, tmp_path):
    frames, dets, grid = run
    bag = tmp_path / "run"
    counts = write_bag(bag, dets, grid, frames=frames)
    assert counts == {"/glassrs/cloud": 3, "/glassrs/pose": 3, "/tf": 3, "/glassrs/map": 1}
    msgs, types, qos = _read_all(bag)
    assert types == {
        "/glassrs/cloud": "sensor_msgs/msg/PointCloud2",
        "/glassrs/pose": "geometry_msgs/msg/PoseStamped",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/glassrs/map": "nav_msgs/msg/OccupancyGrid",
    }
    for (ts, cloud), f, d in zip(msgs["/glassrs/cloud"], frames, dets, strict=True):
        assert cloud.header.frame_id == "velodyne"
        assert ts == round(f.timestamp * 1e9) and _stamp(cloud.header) == pytest.approx(f.timestamp, abs=1e-9)
        assert cloud.is_bigendian is False and cloud.is_dense is True
        _check_cloud(_points(cloud), f, d)
    for (_, ps), (_, tf), d in zip(msgs["/glassrs/pose"], msgs["/tf"], dets, strict=True):
        assert ps.header.frame_id == "map" and _stamp(ps.header) == pytest.approx(d.timestamp_s, abs=1e-9)
        _check_pose(ps.pose, d)
        (t,) = tf.transforms
        assert t.header.frame_id == "map" and t.child_frame_id == "velodyne"
        tr, q = t.transform.translation, t.transform.rotation
        np.testing.assert_allclose(
            quat_to_matrix((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)), d.pose, atol=1e-12
        )
    ((ts, og),) = msgs["/glassrs/map"]
    occ = grid.occupancy()
    assert (og.info.height, og.info.width) == occ.shape
    np.testing.assert_array_equal(np.asarray(og.data, np.int8).reshape(occ.shape), occ)
    assert og.info.resolution == pytest.approx(0.1, rel=1e-7)
    assert (og.info.origin.position.x, og.info.origin.position.y) == pytest.approx(grid.origin, abs=1e-12)
    assert og.info.origin.orientation.w == 1.0 and og.header.frame_id == "map"
    assert ts == round(frames[-1].timestamp * 1e9)
    # the map is offered latched (transient local durability), the other topics with the defaults
    (map_qos,) = qos["/glassrs/map"]
    assert map_qos.durability.name == "TRANSIENT_LOCAL" and map_qos.depth == 1
    assert qos["/glassrs/cloud"] == []
    # and glassrs's own bag reader takes the cloud topic as frames again
    back = list(glassrs.open(bag, topic="/glassrs/cloud"))
    assert [b.timestamp for b in back] == pytest.approx([f.timestamp for f in frames], abs=1e-9)
    assert [b.rings for b in back] == [16, 16, 16]


def test_mcap_read_back_by_the_mcap_ros2_decoder(run, tmp_path):
    mcap_ros2 = pytest.importorskip("mcap_ros2.reader")
    frames, dets, grid = run
    bag = tmp_path / "run"
    write_bag(bag, dets, grid, frames=frames)
    (f,) = bag.glob("*.mcap")
    seen: dict[str, list] = {}
    for m in mcap_ros2.read_ros2_messages(str(f)):
        seen.setdefault(m.channel.topic, []).append(m)
    assert [m.schema.name for m in seen["/glassrs/cloud"]] == ["sensor_msgs/msg/PointCloud2"] * 3
    for m, fr, d in zip(seen["/glassrs/cloud"], frames, dets, strict=True):
        _check_cloud(_points(m.ros_msg), fr, d)
        assert m.log_time_ns == round(fr.timestamp * 1e9)
    for m, d in zip(seen["/glassrs/pose"], dets, strict=True):
        _check_pose(m.ros_msg.pose, d)
    (og,) = [m.ros_msg for m in seen["/glassrs/map"]]
    occ = grid.occupancy()
    np.testing.assert_array_equal(np.asarray(og.data, np.int8).reshape(og.info.height, og.info.width), occ)


def test_sqlite3_bag_with_own_names_a_rotated_map_and_no_tf(run, tmp_path):
    frames, dets, grid = run
    occ = grid.occupancy()
    omap = OccupancyMap(occ, 0.1, (1.5, -2.0, 0.5))
    bag = tmp_path / "named"
    with RosbagWriter(
        bag,
        storage="sqlite3",
        version=9,
        cloud_topic="/points",
        map_topic="/map",
        pose_topic="/robot_pose",
        tf=False,
        frame_id="lidar",
        map_frame_id="odom",
    ) as w:
        for f, d in zip(frames, dets, strict=True):
            assert w.write(d, frame=f) == f.valid_points
        w.write_grid(omap, stamp=3.5)
    assert list(bag.glob("*.db3"))
    msgs, types, _ = _read_all(bag)
    assert sorted(types) == ["/map", "/points", "/robot_pose"]
    for (_, cloud), f, d in zip(msgs["/points"], frames, dets, strict=True):
        assert cloud.header.frame_id == "lidar"
        _check_cloud(_points(cloud), f, d)
    for (_, ps), d in zip(msgs["/robot_pose"], dets, strict=True):
        assert ps.header.frame_id == "odom"
        _check_pose(ps.pose, d)
    ((ts, og),) = msgs["/map"]
    assert ts == 3_500_000_000 and og.header.frame_id == "odom"
    np.testing.assert_array_equal(np.asarray(og.data, np.int8).reshape(occ.shape), occ)
    q = og.info.origin.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(0.5, abs=1e-12) and q.x == q.y == 0
    assert (og.info.origin.position.x, og.info.origin.position.y) == (1.5, -2.0)


def test_intensity_given_alone_and_no_frame(run, tmp_path):
    frames, dets, _ = run
    f, d = frames[0], dets[0]
    inten = np.arange(f.rings * f.columns, dtype=np.float32).reshape(f.shape)
    bag = tmp_path / "b"
    assert write_bag(bag, [d], intensities=[inten]) == {"/glassrs/cloud": 1, "/glassrs/pose": 1, "/tf": 1}
    msgs, _, _ = _read_all(bag)
    pts = _points(msgs["/glassrs/cloud"][0][1])
    for r in range(f.rings):
        ok = np.isfinite(f.range[r])
        np.testing.assert_array_equal(pts[pts["ring"] == r]["intensity"], inten[r][ok])
    # no frame, no time offsets: every point at the header stamp
    assert (pts["time"] == 0).all()


def test_bad_arguments_are_input_errors(run, tmp_path):
    frames, dets, grid = run
    (tmp_path / "there").mkdir()
    with pytest.raises(InputError, match="exists already"):
        RosbagWriter(tmp_path / "there")
    with pytest.raises(InputError, match="storage"):
        RosbagWriter(tmp_path / "x", storage="bag")
    with pytest.raises(InputError, match="version"):
        RosbagWriter(tmp_path / "x", version=5)
    with pytest.raises(InputError, match="topic"):
        RosbagWriter(tmp_path / "x", cloud_topic="points")
    with pytest.raises(InputError, match="distinct"):
        RosbagWriter(tmp_path / "x", map_topic="/glassrs/cloud")
    with pytest.raises(InputError, match="frames"):
        write_bag(tmp_path / "y", dets, frames=frames[:2])
    with RosbagWriter(tmp_path / "z") as w:
        with pytest.raises(InputError, match="grid data"):
            w.write_grid((np.full((3, 3), 101), 0.1, (0.0, 0.0)))
        with pytest.raises(InputError, match="resolution"):
            w.write_grid((np.zeros((3, 3), np.int8), 0.0, (0.0, 0.0)))
        with pytest.raises(InputError, match="intensity"):
            w.write_cloud(dets[0], intensity=np.zeros(5))
        with pytest.raises(InputError, match="pose"):
            w.write_pose(np.eye(3), 0.0)
        with pytest.raises(InputError, match="stamp"):
            w.write_pose(np.eye(4), -1.0)


@pytest.mark.parametrize("binary", [True, False])
def test_pcd_read_back_by_pypcd4(run, tmp_path, binary):
    pypcd4 = pytest.importorskip("pypcd4")
    f, d = run[0][1], run[1][1]
    path = tmp_path / "cloud.pcd"
    assert write_pcd(path, d, binary=binary, frame=f) == f.valid_points
    pc = pypcd4.PointCloud.from_path(path)
    assert pc.points == f.valid_points
    assert set(pc.fields) == {"x", "y", "z", "intensity", "ring", "time", "label"}
    arr = {name: pc.pc_data[name] for name in pc.fields}
    assert arr["ring"].dtype == np.uint16 and arr["label"].dtype == np.uint8 and arr["x"].dtype == np.float32
    pts = np.zeros(pc.points, [(k, arr[k].dtype) for k in pc.fields])
    for k in pc.fields:
        pts[k] = arr[k]
    _check_cloud(pts, f, d)


def test_pcd_intensity_argument_and_empty_cloud(run, tmp_path):
    pypcd4 = pytest.importorskip("pypcd4")
    f, d = run[0][0], run[1][0]
    inten = np.full(f.shape, 7.5, np.float32)
    write_pcd(tmp_path / "i.pcd", d, inten)
    pc = pypcd4.PointCloud.from_path(tmp_path / "i.pcd")
    assert (pc.pc_data["intensity"] == 7.5).all() and (pc.pc_data["time"] == 0).all()
    nothing = detect.Detection(
        **{k: getattr(d, k) for k in ("labels", "glass_prob", "range_m", "raw_range_m", "reconstructed")},
        x=np.full(f.shape, np.nan, np.float32),
        y=np.full(f.shape, np.nan, np.float32),
        z=np.full(f.shape, np.nan, np.float32),
        azimuth_deg=d.azimuth_deg,
        elevation_deg=d.elevation_deg,
        timestamp_s=0.0,
    )
    for binary in (True, False):
        assert write_pcd(tmp_path / "e.pcd", nothing, binary=binary) == 0
        assert pypcd4.PointCloud.from_path(tmp_path / "e.pcd").points == 0


def test_ply_read_back_by_plyfile(run, tmp_path):
    plyfile = pytest.importorskip("plyfile")
    f, d = run[0][2], run[1][2]
    write_ply(tmp_path / "c.ply", d, f.intensity)
    v = plyfile.PlyData.read(str(tmp_path / "c.ply"))["vertex"]
    ok = np.isfinite(f.range)
    assert v.count == ok.sum() == f.valid_points
    # write_ply keeps the points row by row (ring 0 first)
    np.testing.assert_array_equal(v["x"], d.x[ok])
    np.testing.assert_array_equal(v["y"], d.y[ok])
    np.testing.assert_array_equal(v["z"], d.z[ok])
    np.testing.assert_array_equal(v["intensity"], f.intensity[ok])
    np.testing.assert_array_equal(v["label"], d.labels[ok])
    np.testing.assert_array_equal(v["reconstructed"], d.reconstructed[ok].astype(np.uint8))
