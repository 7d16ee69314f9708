"""Live frames from a sensor's UDP stream (``udp://HOST:PORT``; VLP-16 data port 2368, RS-16 6699).

A Rust thread reads datagrams into a bounded queue (:class:`glassrs._core.UdpReceiver`); this
generator feeds them to the packet decoder and yields each frame as it completes. If the consumer
falls behind, the oldest datagrams are dropped and counted (``receiver.stats["dropped"]``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlsplit

from .._core import Frame, UdpReceiver
from ..errors import FormatError, InputError

__all__ = ["PACKET_SIZES", "UdpFrames", "parse_udp_url", "read_udp"]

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
) -> UdpFrames:
    """Frames from a live UDP stream, lazily, until ``max_frames`` frames were yielded or no
    datagram came for ``idle_timeout`` seconds (None: run until the iterator is closed).

    ``address``: ``"HOST:PORT"`` or ``"udp://HOST:PORT"``. ``sensor="auto"`` picks the sensor by the
    first datagram whose length is a known data packet (:data:`PACKET_SIZES`); datagrams of other
    lengths (position packets, DIFOP) and corrupt packets are counted in ``stats`` and skipped, as
    in a capture. Pass an open ``receiver`` to share it; it is closed when the iterator ends either
    way.
    """
    if idle_timeout is not None and not (math.isfinite(idle_timeout) and idle_timeout > 0):
        raise InputError(f"idle_timeout: expected a finite number of seconds > 0 or None, got {idle_timeout}")
    if max_frames is not None and max_frames < 1:
        raise InputError(f"max_frames: expected ≥ 1 or None, got {max_frames}")
    if address.startswith("udp:"):
        address = parse_udp_url(address)
    rx = receiver if receiver is not None else UdpReceiver(address, capacity=capacity)
    return UdpFrames(rx, sensor, calibration, idle_timeout, max_frames)


class UdpFrames(Iterator[Frame]):
    """The lazy iterator :func:`read_udp` returns. ``stats``: the decoder's counters (packets,
    frames, wrong_size, bad_packets), ``datagrams`` received, ``other_size`` (datagrams before the
    sensor was known that are no data packet) and the receiver's ``dropped``. ``close()`` stops it."""

    def __init__(
        self,
        rx: UdpReceiver,
        sensor: str,
        calibration: Any,
        idle_timeout: float | None,
        max_frames: int | None,
    ) -> None:
        self.receiver = rx
        self.sensor: str | None = None if sensor == "auto" else sensor
        self._calibration = calibration
        self._decoder: Any = None
        self._datagrams = 0
        self._other_size = 0
        self._gen = self._frames(idle_timeout, max_frames)

    def __next__(self) -> Frame:
        return next(self._gen)

    def close(self) -> None:
        self._gen.close()
        self.receiver.close()

    @property
    def stats(self) -> dict[str, int]:
        out = {"datagrams": self._datagrams, "other_size": self._other_size}
        if self._decoder is not None:
            out.update(self._decoder.stats)
        out["dropped"] = int(self.receiver.stats.get("dropped", 0))
        return out

    def _frames(self, idle_timeout: float | None, max_frames: int | None) -> Iterator[Frame]:
        from .._core import PacketDecoder

        rx = self.receiver
        yielded = 0
        last = time.monotonic()
        try:
            while max_frames is None or yielded < max_frames:
                left = None if idle_timeout is None else idle_timeout - (time.monotonic() - last)
                got = rx.recv(0.1 if left is None else max(0.0, min(0.1, left)))
                if got is None:
                    if left is not None and time.monotonic() - last >= idle_timeout:  # type: ignore[operator]
                        break
                    continue
                last = time.monotonic()
                self._datagrams += 1
                payload, stamp = got
                if self._decoder is None:
                    name = self.sensor or PACKET_SIZES.get(len(payload))
                    if name is None:
                        self._other_size += 1
                        continue
                    self._decoder = PacketDecoder(sensor=name, calibration=self._calibration)
                    self.sensor = name
                try:
                    frames = self._decoder.push(payload, stamp)
                except FormatError:  # counted by the decoder (wrong_size, bad_packets), as in a capture
                    continue
                for f in frames:
                    yield f
                    yielded += 1
                    if max_frames is not None and yielded >= max_frames:
                        return
            if self._decoder is not None:
                for f in self._decoder.finish():
                    if max_frames is not None and yielded >= max_frames:
                        return
                    yield f
                    yielded += 1
        finally:
            rx.close()
