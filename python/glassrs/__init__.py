"""glassrs: find glass in 16-line LiDAR, laser-scanner and depth-camera data and repair the data
and the maps.

The compiled core (:mod:`glassrs._core`) holds every algorithm; this package composes it.
"""

from __future__ import annotations

from . import sensors, sim
from ._core import Frame, PacketDecoder, PcapFrames, __version__
from .errors import FormatError, GlassrsError, InputError, SourceError
from .io import open
from .labels import Label, ReturnType
from .sensors import decode_scan, encode_packets, read_pcap, write_pcap

__all__ = [
    "Frame",
    "FormatError",
    "GlassrsError",
    "InputError",
    "Label",
    "PacketDecoder",
    "PcapFrames",
    "ReturnType",
    "SourceError",
    "open",
    "__version__",
    "decode_scan",
    "encode_packets",
    "read_pcap",
    "sensors",
    "sim",
    "write_pcap",
]
