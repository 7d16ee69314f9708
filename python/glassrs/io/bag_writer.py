"""Detections, maps and poses → a ROS 2 bag that RViz, ``ros2 bag play`` and Foxglove open, written
with the ``rosbags`` library (no ROS install needed).

What goes in (each topic appears once something is written to it; names and frame ids are options):

* ``/glassrs/cloud`` — ``sensor_msgs/msg/PointCloud2`` in frame ``velodyne``, one per detection: the
  corrected points with fields x, y, z, intensity (FLOAT32), ring (UINT16, 0 = lowest beam), label
  (UINT8, :class:`glassrs.Label` ids), time (FLOAT32, seconds from the header stamp, as the velodyne
  driver writes it); points without a return are left out (``height`` 1, ``is_dense`` true). The
  points come in firing order: column by column, ring 0 first in each column.
* ``/glassrs/pose`` — ``geometry_msgs/msg/PoseStamped`` in frame ``map``: the sensor pose the detector
  used, and ``/tf`` — ``tf2_msgs/msg/TFMessage`` with the transform ``map`` → ``velodyne`` at the
  same stamp (so that the cloud shows in the map frame).
* ``/glassrs/map`` — ``nav_msgs/msg/OccupancyGrid`` in frame ``map`` with the map_server conventions:
  0 free … 100 occupied, −1 unknown, row-major from the bottom-left cell, ``info.origin`` the pose of
  that cell's corner. Offered with the durability ``transient_local`` (a latched map), which is what
  RViz's Map display and nav2 subscribe with.

Bags are written in rosbag2 metadata version 8 by default (read by ``ros2 bag`` from Humble on;
version 9 is Jazzy's) with the MCAP storage (Foxglove opens the ``.mcap`` file directly; Humble needs
``ros-humble-rosbag2-storage-mcap``) or ``sqlite3`` (``.db3``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np

from ..detect import Detection
from ..errors import InputError, SourceError
from ..sim import _quat_xyzw

__all__ = [
    "CLOUD_DTYPE",
    "CLOUD_FIELDS",
    "RosbagWriter",
    "cloud_points",
    "grid_parts",
    "write_bag",
]

#: The point layout of the written PointCloud2 (24 bytes, every field aligned to its size).
CLOUD_DTYPE = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "ring", "label", "time"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "u1", "<f4"],
        "offsets": [0, 4, 8, 12, 16, 18, 20],
        "itemsize": 24,
    }
)
_POINTFIELD_CODE = {"<f4": 7, "<u2": 4, "|u1": 2}
#: ``(name, offset, sensor_msgs/PointField datatype, count)`` of each field of :data:`CLOUD_DTYPE`.
CLOUD_FIELDS: tuple[tuple[str, int, int, int], ...] = tuple(
    (n, int(CLOUD_DTYPE.fields[n][1]), _POINTFIELD_CODE[CLOUD_DTYPE[n].str], 1)  # type: ignore[index]
    for n in CLOUD_DTYPE.names or ()
)

_STORAGES = {"mcap": "MCAP", "sqlite3": "SQLITE3", "db3": "SQLITE3"}


def _per_point(name: str, a: Any, shape: tuple[int, int]) -> np.ndarray:
    v = np.asarray(a, np.float32)
    if v.shape != shape:
        raise InputError(f"{name}: expected shape {shape} like the detection, got {v.shape}")
    return v


def cloud_points(
    d: Detection,
    *,
    frame: Any = None,
    intensity: Any = None,
    time_offset: Any = None,
) -> np.ndarray:
    """The points of a detection with a return, as a (N,) array of :data:`CLOUD_DTYPE`, in firing
    order (column by column, ring 0 first). ``intensity`` and ``time_offset`` ((R, C), as the
    detection) default to the ``frame``'s (the frame the detection was made from), else to 0."""
    shape = d.shape
    if frame is not None:
        if tuple(frame.shape) != shape:
            raise InputError(f"frame: expected shape {shape} like the detection, got {tuple(frame.shape)}")
        intensity = frame.intensity if intensity is None else intensity
        time_offset = frame.time_offset if time_offset is None else time_offset
    x, y, z = (_per_point(k, getattr(d, k), shape) for k in ("x", "y", "z"))
    ok = (np.isfinite(x) & np.isfinite(y) & np.isfinite(z)).T  # column-major: firing order
    out = np.zeros(int(ok.sum()), CLOUD_DTYPE)
    out["x"], out["y"], out["z"] = x.T[ok], y.T[ok], z.T[ok]
    if intensity is not None:
        out["intensity"] = _per_point("intensity", intensity, shape).T[ok]
    if time_offset is not None:
        out["time"] = _per_point("time_offset", time_offset, shape).T[ok]
    out["ring"] = np.broadcast_to(np.arange(shape[0], dtype=np.uint16)[None, :], ok.shape)[ok]
    labels = np.asarray(d.labels)
    if labels.shape != shape:
        raise InputError(f"labels: expected shape {shape}, got {labels.shape}")
    out["label"] = labels.T[ok]
    return out


def grid_parts(grid: Any) -> tuple[np.ndarray, float, tuple[float, float, float]]:
    """``(data int8 (H, W), resolution m, origin (x, y, yaw))`` of an occupancy grid given as a
    :class:`glassrs.maps.OccupancyMap` (what :meth:`glassrs.pipeline.Pipeline.occupancy` returns), a
    :class:`glassrs.maps.OccupancyGrid` (log-odds; its ``occupancy()`` is taken) or a tuple
    ``(data, resolution, origin)`` with origin (x, y) or (x, y, yaw). Row 0 is the lowest y."""
    if isinstance(grid, tuple):
        if len(grid) != 3:
            raise InputError(f"grid: expected (data, resolution, origin), got a tuple of {len(grid)}")
        data, res, origin = grid
    elif hasattr(grid, "occupancy") and callable(grid.occupancy):
        data, res, origin = grid.occupancy(), grid.resolution, grid.origin
    elif hasattr(grid, "data") and hasattr(grid, "resolution") and hasattr(grid, "origin"):
        data, res, origin = grid.data, grid.resolution, grid.origin
    else:
        raise InputError(
            f"grid: expected an OccupancyMap, an OccupancyGrid or (data, resolution, origin), "
            f"got {type(grid).__name__}"
        )
    a = np.asarray(data)
    if a.ndim != 2 or a.size == 0:
        raise InputError(f"grid data: expected a non-empty 2-D array, got shape {a.shape}")
    if not np.issubdtype(a.dtype, np.integer) or not ((a >= -1) & (a <= 100)).all():
        raise InputError(f"grid data: expected integers in −1 … 100, got dtype {a.dtype}")
    res = float(res)
    if not (math.isfinite(res) and res > 0):
        raise InputError(f"grid resolution: expected a finite value > 0 m, got {res}")
    o = [float(v) for v in origin]
    if len(o) == 2:
        o.append(0.0)
    if len(o) != 3 or not all(math.isfinite(v) for v in o):
        raise InputError(f"grid origin: expected finite (x, y) or (x, y, yaw), got {tuple(origin)}")
    return a.astype(np.int8), res, (o[0], o[1], o[2])


def _stamp_ns(t: float) -> int:
    if not math.isfinite(t) or t < 0:
        raise InputError(f"stamp: expected a finite time ≥ 0 s, got {t}")
    return round(t * 1e9)


class RosbagWriter:
    """A ROS 2 bag of glassrs results (see the module's doc for the topics and fields); a context
    manager. ``path`` is the bag directory to create (it must not exist). ``storage``: "mcap" or
    "sqlite3" ("db3"); ``version``: rosbag2 metadata version, 8 or 9; ``tf``: also publish the pose
    on ``tf_topic``; ``frame_id`` / ``map_frame_id``: the sensor and the map frame."""

    def __init__(
        self,
        path: str | Path,
        *,
        storage: str = "mcap",
        version: Literal[8, 9] = 8,
        cloud_topic: str = "/glassrs/cloud",
        map_topic: str = "/glassrs/map",
        pose_topic: str = "/glassrs/pose",
        tf: bool = True,
        tf_topic: str = "/tf",
        frame_id: str = "velodyne",
        map_frame_id: str = "map",
    ) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        if storage not in _STORAGES:
            raise InputError(f"storage: expected one of {sorted(_STORAGES)}, got {storage!r}")
        if version not in (8, 9):
            raise InputError(f"version: expected 8 or 9, got {version}")
        topics = [cloud_topic, map_topic, pose_topic] + ([tf_topic] if tf else [])
        for t in topics:
            if not isinstance(t, str) or not t.startswith("/") or len(t) < 2:
                raise InputError(f"topic: expected an absolute ROS name like '/glassrs/cloud', got {t!r}")
        if len(set(topics)) != len(topics):
            raise InputError(f"topics: expected distinct names, got {topics}")
        for name, f in (("frame_id", frame_id), ("map_frame_id", map_frame_id)):
            if not isinstance(f, str) or not f:
                raise InputError(f"{name}: expected a non-empty frame name, got {f!r}")
        self.path = Path(path)
        if self.path.exists():
            raise InputError(f"{self.path}: exists already (a bag is written to a new directory)")
        self.cloud_topic, self.map_topic, self.pose_topic, self.tf_topic = (
            cloud_topic,
            map_topic,
            pose_topic,
            tf_topic if tf else None,
        )
        self.frame_id, self.map_frame_id = frame_id, map_frame_id
        self._store = get_typestore(Stores.ROS2_HUMBLE)
        self._writer = Writer(
            self.path, version=version, storage_plugin=getattr(StoragePlugin, _STORAGES[storage])
        )
        self._conns: dict[str, Any] = {}
        self._last_ns = 0
        #: messages written per topic
        self.counts: dict[str, int] = {}
        self._open = False

    # -- life cycle -------------------------------------------------------------------------------

    def open(self) -> RosbagWriter:
        if not self._open:
            try:
                self._writer.open()
            except Exception as e:  # rosbags' WriterError, or the OSError of the directory
                raise SourceError(f"{self.path}: cannot create the bag: {e}") from None
            self._open = True
        return self

    def close(self) -> None:
        """Finish the bag (writes ``metadata.yaml``)."""
        if self._open:
            self._open = False
            self._writer.close()

    def __enter__(self) -> RosbagWriter:
        return self.open()

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # -- messages ---------------------------------------------------------------------------------

    def _put(self, topic: str, msgtype: str, msg: Any, ns: int, latched: bool = False) -> None:
        if not self._open:
            raise InputError(f"{self.path}: the bag is not open (use it as a context manager)")
        conn = self._conns.get(topic)
        if conn is None:
            qos = [_latched_qos()] if latched else []
            conn = self._writer.add_connection(
                topic, msgtype, typestore=self._store, offered_qos_profiles=qos
            )
            self._conns[topic] = conn
        self._writer.write(conn, ns, self._store.serialize_cdr(msg, msgtype))
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self._last_ns = max(self._last_ns, ns)

    def _header(self, ns: int, frame_id: str) -> Any:
        T = self._store.types
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
            frame_id=frame_id,
        )

    def write_cloud(
        self,
        d: Detection,
        *,
        frame: Any = None,
        intensity: Any = None,
        time_offset: Any = None,
        stamp: float | None = None,
    ) -> int:
        """The detection's corrected cloud as a PointCloud2 (see :func:`cloud_points` for
        ``frame``, ``intensity``, ``time_offset``) stamped ``stamp`` (default: the detection's
        timestamp); returns the number of points written."""
        ns = _stamp_ns(d.timestamp_s if stamp is None else stamp)
        pts = cloud_points(d, frame=frame, intensity=intensity, time_offset=time_offset)
        T = self._store.types
        fields = [
            T["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=c, count=k)
            for n, o, c, k in CLOUD_FIELDS
        ]
        msg = T["sensor_msgs/msg/PointCloud2"](
            header=self._header(ns, self.frame_id),
            height=1,
            width=len(pts),
            fields=fields,
            is_bigendian=False,
            point_step=CLOUD_DTYPE.itemsize,
            row_step=CLOUD_DTYPE.itemsize * len(pts),
            data=pts.view(np.uint8).reshape(-1),
            is_dense=True,
        )
        self._put(self.cloud_topic, "sensor_msgs/msg/PointCloud2", msg, ns)
        return len(pts)

    def write_pose(self, pose: Any, stamp: float) -> None:
        """A sensor → map pose (4×4) as PoseStamped on the pose topic and, with ``tf``, as the
        transform map_frame_id → frame_id on the tf topic."""
        m = np.asarray(pose, np.float64)
        if m.shape != (4, 4) or not np.isfinite(m).all():
            raise InputError(f"pose: expected a finite 4×4 matrix, got shape {m.shape}")
        rot = m[:3, :3]
        if np.abs(rot.T @ rot - np.eye(3)).max() > 1e-5:
            raise InputError("pose: the rotation part is not orthonormal")
        ns = _stamp_ns(stamp)
        qx, qy, qz, qw = _quat_xyzw(rot)
        tx, ty, tz = (float(v) for v in m[:3, 3])
        T = self._store.types
        quat = T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)
        msg = T["geometry_msgs/msg/PoseStamped"](
            header=self._header(ns, self.map_frame_id),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=tx, y=ty, z=tz), orientation=quat
            ),
        )
        self._put(self.pose_topic, "geometry_msgs/msg/PoseStamped", msg, ns)
        if self.tf_topic is not None:
            tr = T["geometry_msgs/msg/TransformStamped"](
                header=self._header(ns, self.map_frame_id),
                child_frame_id=self.frame_id,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=tx, y=ty, z=tz), rotation=quat
                ),
            )
            self._put(
                self.tf_topic, "tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=[tr]), ns
            )

    def write_grid(self, grid: Any, stamp: float | None = None) -> None:
        """An occupancy grid (see :func:`grid_parts`) as OccupancyGrid on the map topic, stamped
        ``stamp`` (default: the latest stamp written so far)."""
        data, res, (ox, oy, yaw) = grid_parts(grid)
        ns = self._last_ns if stamp is None else _stamp_ns(stamp)
        h, w = data.shape
        T = self._store.types
        header = self._header(ns, self.map_frame_id)
        origin = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=ox, y=oy, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](
                x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
            ),
        )
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=header.stamp, resolution=res, width=w, height=h, origin=origin
        )
        msg = T["nav_msgs/msg/OccupancyGrid"](
            header=header, info=info, data=np.ascontiguousarray(data).reshape(-1)
        )
        self._put(self.map_topic, "nav_msgs/msg/OccupancyGrid", msg, ns, latched=True)

    def write(
        self, d: Detection, *, frame: Any = None, intensity: Any = None, time_offset: Any = None
    ) -> int:
        """One frame's results: its cloud and, when the detection has a pose, the pose; returns the
        number of points written."""
        n = self.write_cloud(d, frame=frame, intensity=intensity, time_offset=time_offset)
        if d.pose is not None and np.isfinite(np.asarray(d.pose, np.float64)).all():
            self.write_pose(d.pose, d.timestamp_s)
        return n


def _latched_qos() -> Any:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)
    return Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        zero,
        zero,
        QosLiveliness.AUTOMATIC,
        zero,
        False,
    )


def write_bag(
    path: str | Path,
    detections: Iterable[Detection],
    grid: Any = None,
    *,
    frames: Iterable[Any] | None = None,
    intensities: Iterable[Any] | None = None,
    grid_stamp: float | None = None,
    **options: Any,
) -> dict[str, int]:
    """Write detections (one cloud, and pose where known, each) and optionally one occupancy grid
    (after the clouds, stamped ``grid_stamp`` or the last detection's time) to a new ROS 2 bag.
    ``frames`` (the frames the detections came from, in order) give each cloud its intensity and
    time; ``intensities`` (one (R, C) array per detection) override the intensity. Items are taken
    one at a time: memory stays that of one frame. ``options`` go to :class:`RosbagWriter`.
    Returns the message count per topic."""
    fr = iter(frames) if frames is not None else None
    it = iter(intensities) if intensities is not None else None
    with RosbagWriter(path, **options) as w:
        for k, d in enumerate(detections):
            f = _next(fr, "frames", k)
            i = _next(it, "intensities", k)
            w.write(d, frame=f, intensity=i)
        for name, rest in (("frames", fr), ("intensities", it)):
            if rest is not None and next(rest, None) is not None:
                raise InputError(f"{name}: more items than detections")
        if grid is not None:
            w.write_grid(grid, grid_stamp)
        return dict(w.counts)


def _next(it: Any, name: str, k: int) -> Any:
    if it is None:
        return None
    try:
        return next(it)
    except StopIteration:
        raise InputError(f"{name}: expected one item per detection, ran out at detection {k}") from None
