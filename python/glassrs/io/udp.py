"""Live frames from a sensor's UDP stream (``udp://HOST:PORT``; VLP-16 data port 2368, RS-16 6699).

A Rust thread reads datagrams into a bounded queue (:class:`glassrs._core.UdpReceiver`); this
generator feeds them to the packet decoder and yields each frame as it completes. If the consumer
falls behind, the oldest datagrams are dropped and counted (``receiver.stats["dropped"]``).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlsplit

from .._core import Frame, UdpReceiver
from ..errors import InputError

__all__ = ["PACKET_SIZES", "parse_udp_url", "read_udp"]

#: Data packet length (UDP payload) → sensor.
PACKET_SIZES = {1206: "VLP-16", 1248: "RS-16"}


def parse_udp_url(url: str) -> str:
    """``udp://HOST:PORT`` (or ``udp://:PORT`` = all interfaces) → ``"HOST:PORT"``."""
    u = urlsplit(url)
    if u.scheme != "udp":
        raise InputError(f"source {url!r}: expected udp://HOST:PORT")
    try:
        port = u.port
    except ValueError:
        port = None
    if port is None:
        raise InputError(f"source {url!r}: expected udp://HOST:PORT with a port number")
    host = u.hostname or "0.0.0.0"
    if ":" in host:
        host = f"[{host}]"
    return f"{host}:{port}"


def read_udp(
    address: str,
    *,
    sensor: str = "auto",
    calibration: Any = None,
    idle_timeout: float | None = None,
    max_frames: int | None = None,
    capacity: int = 1024,
    receiver: UdpReceiver | None = None,
) -> Iterator[Frame]:
    """Frames from a live UDP stream, lazily, until ``max_frames`` frames were yielded or no
    datagram came for ``idle_timeout`` seconds (None: run until the generator is closed).

    ``address``: ``"HOST:PORT"`` or ``"udp://HOST:PORT"``. ``sensor="auto"`` picks the sensor by the
    first datagram whose length is a known data packet (:data:`PACKET_SIZES`); datagrams of other
    lengths (position packets, DIFOP) are skipped. Pass an open ``receiver`` to read its stats; it is
    closed when the generator ends either way.
    """
    from .._core import PacketDecoder

    if address.startswith("udp:"):
        address = parse_udp_url(address)
    rx = receiver if receiver is not None else UdpReceiver(address, capacity=capacity)
    dec = None
    expected = None
    yielded = 0
    last = time.monotonic()
    try:
        while max_frames is None or yielded < max_frames:
            wait = (
                0.1 if idle_timeout is None else max(0.0, min(0.1, idle_timeout - (time.monotonic() - last)))
            )
            got = rx.recv(wait)
            if got is None:
                if idle_timeout is not None and time.monotonic() - last >= idle_timeout:
                    break
                continue
            last = time.monotonic()
            payload, stamp = got
            if dec is None:
                name = sensor if sensor != "auto" else PACKET_SIZES.get(len(payload))
                if name is None:
                    continue
                dec = PacketDecoder(sensor=name, calibration=calibration)
                expected = next((n for n, s in PACKET_SIZES.items() if s == name), None)
            if expected is not None and len(payload) != expected:
                continue
            for f in dec.push(payload, stamp):
                yield f
                yielded += 1
                if max_frames is not None and yielded >= max_frames:
                    return
        if dec is not None:
            for f in dec.finish():
                if max_frames is not None and yielded >= max_frames:
                    return
                yield f
                yielded += 1
    finally:
        rx.close()
