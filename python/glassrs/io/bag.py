"""ROS 1 (``.bag``) and ROS 2 (directory with ``metadata.yaml``, ``.db3``, ``.mcap``) bags → frames,
read with the ``rosbags`` library (no ROS install needed).

Message types: ``velodyne_msgs/VelodyneScan`` (each packet's ``data`` goes through the packet
decoder, frames are cut where the azimuth wraps, not per message), ``sensor_msgs/PointCloud2`` and
``sensor_msgs/LaserScan``. Messages are read one at a time: memory stays constant.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .._core import Frame
from ..errors import FormatError, InputError, SourceError

__all__ = ["SUPPORTED_TYPES", "BagFrames", "bag_topics", "read_bag"]

_VELODYNE_SCAN = "velodyne_msgs/msg/VelodyneScan"
_POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
_LASERSCAN = "sensor_msgs/msg/LaserScan"
#: Message types glassrs turns into frames.
SUPPORTED_TYPES = (_VELODYNE_SCAN, _POINTCLOUD2, _LASERSCAN)

# velodyne_msgs is not in rosbags' built-in stores; its definitions (ros-drivers/velodyne).
_VELODYNE_MSGS = {
    "velodyne_msgs/msg/VelodynePacket": "builtin_interfaces/Time stamp\nuint8[1206] data\n",
    "velodyne_msgs/msg/VelodyneScan": "std_msgs/Header header\nvelodyne_msgs/VelodynePacket[] packets\n",
}


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in _VELODYNE_MSGS.items():
        store.register(get_types_from_msg(text, name))
    return store


def _bag_paths(path: Path) -> list[Path]:
    """What AnyReader wants: the .bag file, or the ROS 2 bag directory."""
    if path.is_dir():
        if not (path / "metadata.yaml").exists():
            raise SourceError(f"{path}: a directory but not a ROS 2 bag (no metadata.yaml)")
        return [path]
    if path.suffix == ".bag":
        return [path]
    if path.suffix in (".db3", ".mcap"):
        # a storage file: use its bag directory when it has metadata, else the file itself
        return [path.parent] if (path.parent / "metadata.yaml").exists() else [path]
    raise SourceError(f"{path}: not a ROS bag (.bag, .db3, .mcap or a directory with metadata.yaml)")


class _Bag:
    def __init__(self, path: str | Path) -> None:
        from rosbags.highlevel import AnyReader

        p = Path(path)
        if not p.exists():
            raise SourceError(f"{p}: no such file or directory")
        try:
            self.reader = AnyReader(_bag_paths(p), default_typestore=_typestore())
            self.reader.open()
        except SourceError:
            raise
        except Exception as e:  # rosbags raises its own ReaderError / AnyReaderError / KeyError
            raise SourceError(f"{p}: cannot read as a ROS bag: {type(e).__name__}: {e}") from None
        self.path = p

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:
            pass


def bag_topics(path: str | Path) -> dict[str, tuple[str | None, int]]:
    """Topics of a bag: ``{topic: (message type, message count)}``."""
    b = _Bag(path)
    try:
        return {t: (i.msgtype, i.msgcount) for t, i in b.reader.topics.items()}
    finally:
        b.close()


def _pick_topic(b: _Bag, topic: str | None) -> tuple[str, str]:
    topics = {t: i.msgtype for t, i in b.reader.topics.items()}
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none"
    if topic is not None:
        if topic not in topics:
            raise SourceError(f"{b.path}: no topic {topic!r}; topics present: {listing}")
        if topics[topic] not in SUPPORTED_TYPES:
            raise SourceError(
                f"{b.path}: topic {topic!r} holds {topics[topic]}, not one of {', '.join(SUPPORTED_TYPES)}"
            )
        return topic, str(topics[topic])
    ok = [t for t, m in topics.items() if m in SUPPORTED_TYPES]
    if len(ok) == 1:
        return ok[0], str(topics[ok[0]])
    if not ok:
        raise SourceError(
            f"{b.path}: no topic of a supported type ({', '.join(SUPPORTED_TYPES)}); "
            f"topics present: {listing}"
        )
    raise SourceError(f"{b.path}: several suitable topics, pick one with topic=: {', '.join(sorted(ok))}")


def _time(st: Any) -> float:
    sec = getattr(st, "sec", None)
    if sec is None:
        return float(getattr(st, "secs", 0)) + 1e-9 * float(getattr(st, "nsecs", 0))
    return float(sec) + 1e-9 * float(getattr(st, "nanosec", 0))


def read_bag(
    path: str | Path,
    *,
    topic: str | None = None,
    sensor: str = "auto",
    calibration: Any = None,
    **organize_kw: Any,
) -> BagFrames:
    """Frames from one topic of a bag, lazily.

    ``topic`` may be left out when the bag has exactly one topic of a supported type. ``sensor``:
    for VelodyneScan the packet decoder's sensor ("auto" = "VLP-16"); for PointCloud2 the sensor whose
    elevation table organises clouds without a ring field. Extra keyword arguments go to
    :func:`glassrs.io.pointcloud.organize` (PointCloud2 only).
    Raises :class:`glassrs.SourceError` at the call for a missing topic (listing those present) or an
    unreadable bag.
    """
    b = _Bag(path)
    try:
        name, msgtype = _pick_topic(b, topic)
    except BaseException:
        b.close()
        raise
    return BagFrames(b, name, msgtype, sensor, calibration, organize_kw)


class BagFrames(Iterator[Frame]):
    """The lazy iterator :func:`read_bag` returns; ``stats`` counts messages, ``bad_messages``
    (messages that could not be deserialised or converted: skipped, as a capture skips a corrupt
    packet; ``first_error`` says what was wrong with the first) and, for VelodyneScan, the packet
    decoder's counters (packets, skips). ``close()`` closes the bag early."""

    def __init__(
        self, b: _Bag, topic: str, msgtype: str, sensor: str, calibration: Any, organize_kw: dict[str, Any]
    ) -> None:
        self.topic, self.msgtype, self.messages, self.bad_messages = topic, msgtype, 0, 0
        self.first_error: str | None = None
        self._bag = b
        self._decoder: Any = None
        self._gen = self._frames(sensor, calibration, organize_kw)

    def __next__(self) -> Frame:
        return next(self._gen)

    def close(self) -> None:
        self._gen.close()
        self._bag.close()

    @property
    def sensor(self) -> str | None:
        return None if self._decoder is None else str(self._decoder.sensor)

    @property
    def stats(self) -> dict[str, int]:
        out = {"messages": self.messages, "bad_messages": self.bad_messages}
        if self._decoder is not None:
            out.update(self._decoder.stats)
        return out

    def _frames(self, sensor: str, calibration: Any, organize_kw: dict[str, Any]) -> Iterator[Frame]:
        b = self._bag
        try:
            conns = [c for c in b.reader.connections if c.topic == self.topic]
            messages = b.reader.messages(connections=conns)
            while True:
                try:
                    conn, stamp_ns, raw = next(messages)
                except StopIteration:
                    break
                except Exception as e:  # the storage itself is damaged: nothing after it can be read
                    raise SourceError(
                        f"{b.path}: reading {self.topic} stopped after message {self.messages}: "
                        f"{type(e).__name__}: {e}"
                    ) from None
                self.messages += 1
                where = f"{b.path}: message {self.messages} on {self.topic} (t = {stamp_ns * 1e-9:.6f} s)"
                try:
                    msg = b.reader.deserialize(raw, conn.msgtype)
                    frames = list(self._convert(msg, sensor, calibration, organize_kw))
                except InputError as e:  # the options do not fit the data: every message would fail
                    raise InputError(f"{where}: {e}") from None
                except Exception as e:  # one corrupt message is skipped and counted, as a bad packet is
                    self.bad_messages += 1
                    if self.first_error is None:
                        self.first_error = f"{where}: {type(e).__name__}: {e}"
                    continue
                yield from frames
            if self._decoder is not None:
                yield from self._decoder.finish()
        finally:
            b.close()

    def _convert(
        self, msg: Any, sensor: str, calibration: Any, organize_kw: dict[str, Any]
    ) -> Iterator[Frame]:
        if self.msgtype == _VELODYNE_SCAN:
            if self._decoder is None:
                from .._core import PacketDecoder

                name = "VLP-16" if sensor == "auto" else sensor
                self._decoder = PacketDecoder(sensor=name, calibration=calibration)
            for pkt in msg.packets:
                try:
                    frames = self._decoder.push(bytes(pkt.data), _time(pkt.stamp))
                except FormatError:  # counted by the decoder (bad_packets, wrong_size) and skipped
                    continue
                yield from frames
        elif self.msgtype == _POINTCLOUD2:
            from .pointcloud import frame_from_pointcloud2

            kw = dict(organize_kw)
            if sensor != "auto":
                kw.setdefault("sensor", sensor)
            yield frame_from_pointcloud2(msg, **kw)
        else:
            from .laserscan import frame_from_laserscan

            yield frame_from_laserscan(msg)
