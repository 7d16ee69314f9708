"""Sensor decoding and encoding: VLP-16 and RS-16 packets, pcap / pcapng captures.

Everything runs in the compiled core; this module composes it:

- :func:`read_pcap` yields :class:`glassrs.Frame` objects lazily from a capture.
- :class:`PacketDecoder` turns UDP payloads (from a socket, a bag) into frames.
- :func:`decode_scan` turns the packets of one ROS ``VelodyneScan`` into one frame.
- :func:`encode_packets` / :func:`write_pcap` are the inverse (frames back to packets).

Frames use ROS axes (x forward, y left, z up); ``azimuth_deg`` is counter-clockwise from +x. The
Velodyne manual's frame (printed by VeloView) has ``x_manual = -y``, ``y_manual = x``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from os import PathLike
from typing import Any

from ._core import (
    Frame,
    PacketDecoder,
    PcapFrames,
    decode_scan,
    default_calibration,
    encode_packets,
)
from ._core import write_pcap as _write_pcap

SENSORS = ("VLP-16", "RS-16")
#: Default UDP ports: data packets and (RS-16) device-info packets.
PORTS = {"VLP-16": 2368, "RS-16": 6699, "RS-16 DIFOP": 7788}


def read_pcap(
    path: str | PathLike[str],
    sensor: str = "auto",
    port: int | None = None,
    calibration: Any = None,
) -> Iterator[Frame]:
    """Frames of a pcap or pcapng capture, decoded lazily (constant memory).

    ``sensor`` is ``"auto"`` (detected from the first data packet: 1206 bytes → VLP-16, 1248 →
    RS-16), ``"VLP-16"`` or ``"RS-16"``. ``port`` is the UDP destination port of the data packets
    (default 2368 / 6699). The first and the last frame are flagged ``partial``. Raises
    :class:`glassrs.FormatError` for a file that is not a capture, :class:`glassrs.SourceError`
    when it cannot be read; packets that are not data packets are counted, not raised (see
    :func:`open_pcap` for the counters).
    """
    yield from PcapFrames(str(path), sensor, port, calibration)


def open_pcap(
    path: str | PathLike[str],
    sensor: str = "auto",
    port: int | None = None,
    calibration: Any = None,
) -> PcapFrames:
    """Like :func:`read_pcap`, but returns the iterator itself, whose ``stats`` dict counts the
    packets decoded and every skip (wrong_size, bad_packets, non_udp, other_port, truncated)."""
    return PcapFrames(str(path), sensor, port, calibration)


def write_pcap(
    path: str | PathLike[str],
    frames: Iterable[Frame],
    sensor: str = "VLP-16",
    calibration: Any = None,
) -> int:
    """Write frames as a pcap of ``sensor`` data packets; returns the number of packets.

    The frames must have 16 rings with the sensor's elevations and columns that follow the
    sensor's firing order (see docs/sensors.md); ranges are quantised to 2 mm (VLP-16) or 5 mm
    (RS-16)."""
    return _write_pcap(str(path), frames, sensor, calibration)


__all__ = [
    "PORTS",
    "SENSORS",
    "PacketDecoder",
    "PcapFrames",
    "decode_scan",
    "default_calibration",
    "encode_packets",
    "open_pcap",
    "read_pcap",
    "write_pcap",
]
