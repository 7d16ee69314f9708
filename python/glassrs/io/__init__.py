"""Every way a LiDAR or laser scan reaches a :class:`glassrs.Frame`: pcap/pcapng captures, ROS 1 and
ROS 2 bags (VelodyneScan, PointCloud2, LaserScan), live UDP, numpy structured arrays and
PointCloud2 / LaserScan messages. Start with :func:`open`."""

from __future__ import annotations

import builtins
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .._core import Frame
from ..errors import SourceError
from . import bag, laserscan, pointcloud, udp

__all__ = ["bag", "laserscan", "open", "pointcloud", "source_kind", "udp"]

_PCAP_MAGICS = {b"\xd4\xc3\xb2\xa1", b"\xa1\xb2\xc3\xd4", b"\x4d\x3c\xb2\xa1", b"\xa1\xb2\x3c\x4d"}
_PCAPNG_MAGIC = b"\x0a\x0d\x0d\x0a"
_ROSBAG1_MAGIC = b"#ROSBAG V2.0"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _single_bag_inside(p: Path) -> Path:
    """A folder that is not a bag but holds exactly one ROS 2 bag directory stands for that bag."""
    if p.is_dir() and not (p / "metadata.yaml").exists():
        inner = [d for d in p.iterdir() if d.is_dir() and (d / "metadata.yaml").exists()]
        if len(inner) == 1:
            return inner[0]
    return p


def source_kind(source: str | Path) -> str:
    """What a source is: "udp", "pcap", "pcapng", "rosbag1" or "rosbag2"; raises
    :class:`glassrs.SourceError` naming the source when it is missing, empty or of no known kind."""
    s = str(source)
    if s.startswith("udp://"):
        return "udp"
    p = _single_bag_inside(Path(source))
    if not p.exists():
        raise SourceError(f"{s}: no such file or directory")
    if p.is_dir():
        if (p / "metadata.yaml").exists():
            return "rosbag2"
        raise SourceError(f"{s}: a directory, but not a ROS 2 bag (no metadata.yaml)")
    if p.is_file() and p.suffix in (".db3", ".mcap") and p.stat().st_size == 0:
        raise SourceError(f"{s}: empty file")
    try:
        with builtins.open(p, "rb") as fh:
            head = fh.read(16)
    except OSError as e:
        raise SourceError(f"{s}: cannot read: {e}") from None
    if not head:
        raise SourceError(f"{s}: empty file")
    if head[:4] in _PCAP_MAGICS:
        return "pcap"
    if head[:4] == _PCAPNG_MAGIC:
        return "pcapng"
    if head.startswith(_ROSBAG1_MAGIC):
        return "rosbag1"
    if head.startswith(_SQLITE_MAGIC) or head.startswith(_MCAP_MAGIC):
        return "rosbag2"
    raise SourceError(
        f"{s}: unknown kind of source (first bytes {head[:8].hex(' ')}); expected a pcap/pcapng capture, "
        "a ROS bag (.bag, ROS 2 directory, .db3, .mcap) or udp://HOST:PORT"
    )


def open(  # noqa: A001 - the package's entry point, like builtins.open for files
    source: str | Path,
    *,
    sensor: str = "auto",
    topic: str | None = None,
    port: int | None = None,
    calibration: Any = None,
    **kw: Any,
) -> Iterator[Frame]:
    """Frames from any source, lazily: a pcap/pcapng file, a ROS bag (``.bag``; a ROS 2 directory
    with ``metadata.yaml``, ``.db3`` or ``.mcap``) or ``udp://HOST:PORT``.

    ``sensor``: "auto", "VLP-16" or "RS-16". ``topic``: the bag topic (needed only when a bag has
    several suitable ones). ``port``: the UDP port of the data packets inside a pcap (default: the
    sensor's). Other keywords go to the reader: :func:`glassrs.io.bag.read_bag` (organising options
    for PointCloud2) or :func:`glassrs.io.udp.read_udp` (``idle_timeout``, ``max_frames``,
    ``capacity``). Raises :class:`glassrs.SourceError` naming the source when it cannot be read.
    """
    kind = source_kind(source)
    if kind == "udp":
        from .udp import read_udp

        return read_udp(str(source), sensor=sensor, calibration=calibration, **kw)
    if kind in ("pcap", "pcapng"):
        from ..sensors import open_pcap

        if kw:
            raise SourceError(f"{source}: a capture takes no options {sorted(kw)}")
        # the iterator itself (not a generator) so that its `stats` stay readable
        return open_pcap(str(source), sensor=sensor, port=port, calibration=calibration)
    from .bag import read_bag

    return read_bag(
        _single_bag_inside(Path(source)), topic=topic, sensor=sensor, calibration=calibration, **kw
    )
