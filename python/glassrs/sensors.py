"""Sensor decoding and encoding: VLP-16 and RS-16 packets, pcap / pcapng captures.

Everything runs in the compiled core; this module composes it:

- :func:`read_pcap` yields :class:`glassrs.Frame` objects lazily from a capture.
- :class:`PacketDecoder` turns UDP payloads (from a socket, a bag) into frames.
- :func:`decode_scan` turns the packets of one ROS ``VelodyneScan`` into one frame.
- :func:`encode_packets` / :func:`write_pcap` are the inverse (frames back to packets).
- :func:`load_calibration` reads a VLP-16 calibration file (ROS ``velodyne_pointcloud`` YAML or
  VeloView XML) into the calibration dict every decoder accepts.

Frames use ROS axes (x forward, y left, z up); ``azimuth_deg`` is counter-clockwise from +x. The
Velodyne manual's frame (printed by VeloView) has ``x_manual = -y``, ``y_manual = x``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from os import PathLike
from pathlib import Path
from typing import Any

import yaml
from defusedxml import DefusedXmlException
from defusedxml import ElementTree as SafeET

from ._core import (
    Frame,
    PacketDecoder,
    PcapFrames,
    decode_scan,
    default_calibration,
    encode_packets,
)
from ._core import write_pcap as _write_pcap
from .errors import FormatError, SourceError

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


#: Lasers of the sensors glassrs decodes.
_LASERS = 16
#: VLP-16 distance unit: metres (ROS YAML ``distance_resolution``) and centimetres (VeloView ``distLSB_``).
_DISTANCE_UNIT_M = 0.002
# Corrections glassrs does not apply: a calibration file must have them 0 (the VLP-16 tables do).
_YAML_UNSUPPORTED = (
    "dist_correction",
    "dist_correction_x",
    "dist_correction_y",
    "vert_offset_correction",
    "horiz_offset_correction",
    "focal_slope",
)
_XML_UNSUPPORTED = (
    "distCorrection_",
    "distCorrectionX_",
    "distCorrectionY_",
    "vertOffsetCorrection_",
    "horizOffsetCorrection_",
    "focalSlope_",
)


def load_calibration(path: str | PathLike[str]) -> dict[str, list[float]]:
    """Read a VLP-16 calibration file into ``{"elevation_deg": [...], "azimuth_offset_deg": [...]}``
    by laser id, the form :class:`PacketDecoder`, :func:`read_pcap` and :func:`decode_scan` take.

    Two formats are read, told apart by their content:

    - the ROS ``velodyne_pointcloud`` YAML (``lasers:`` with ``laser_id``, ``vert_correction`` and
      ``rot_correction`` in radians, ``num_lasers``, ``distance_resolution`` in metres);
    - VeloView's XML (a boost-serialisation ``<DB>`` whose ``<points_>`` items hold ``<px>`` with
      ``<id_>``, ``<vertCorrection_>`` and ``<rotCorrection_>`` in degrees). Hostile XML (entity
      declarations, external references) is refused.

    glassrs applies the elevation and the azimuth offset of each laser; the distance and
    position corrections must be 0 (as in the VLP-16 tables). Raises :class:`glassrs.FormatError`
    naming the file and the field for anything else (a missing or non-numeric field, not 16
    lasers, an angle outside its range, another distance unit), :class:`glassrs.SourceError` when
    the file cannot be read.
    """
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as e:
        raise SourceError(f"calibration file {p}: {e.strerror or e}") from e
    if text.lstrip()[:1] == b"<":
        return _calibration_xml(text, p)
    return _calibration_yaml(text, p)


def _number(value: Any, where: str) -> float:
    """A finite number from a parsed field (YAML number or XML text)."""
    if isinstance(value, bool):
        raise FormatError(f"{where}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):  # (OverflowError: an integer beyond float range)
        raise FormatError(f"{where}: expected a number, got {_short(value)}") from None
    if not math.isfinite(v):
        raise FormatError(f"{where}: expected a finite number, got {value!r}")
    return v


def _short(value: Any) -> str:
    """`repr(value)`, cut to 60 characters (a 400-digit number from a hostile file)."""
    r = repr(value)
    return r if len(r) <= 60 else r[:57] + "..."


def _laser_table(
    lasers: list[tuple[Any, float, float]], where: str, unit: str, limit: float
) -> dict[str, list[float]]:
    """Order (laser id, elevation, azimuth offset) rows by id, in degrees; check ids 0..15 once each
    and the angles against ``limit`` (in the file's ``unit``)."""
    if len(lasers) != _LASERS:
        raise FormatError(f"{where}: {len(lasers)} lasers, expected {_LASERS} (VLP-16)")
    el: list[float | None] = [None] * _LASERS
    off: list[float] = [0.0] * _LASERS
    for i, (laser_id, vert, rot) in enumerate(lasers):
        k = _number(laser_id, f"{where}: laser {i} id")
        if k != int(k) or not 0 <= k < _LASERS:
            raise FormatError(f"{where}: laser {i} id is {laser_id!r}, expected an integer 0..{_LASERS - 1}")
        k = int(k)
        if el[k] is not None:
            raise FormatError(f"{where}: laser id {k} appears twice")
        for name, v, lim in (("vertical", vert, limit / 2), ("rotational", rot, limit)):
            if abs(v) > lim:
                raise FormatError(
                    f"{where}: laser {k} {name} correction {v} is outside ±{lim:g} {unit} "
                    f"(is the angle in the wrong unit?)"
                )
        scale = 1.0 if unit == "degrees" else 180.0 / math.pi
        el[k], off[k] = vert * scale, rot * scale
    return {"elevation_deg": [float(e) for e in el if e is not None], "azimuth_offset_deg": off}


def _calibration_yaml(text: bytes, path: Path) -> dict[str, list[float]]:
    where = f"calibration file {path}"
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise FormatError(f"{where}: not valid YAML ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("lasers"), list):
        raise FormatError(
            f"{where}: expected a YAML mapping with a 'lasers' list (velodyne_pointcloud format)"
        )
    if "num_lasers" in doc and _number(doc["num_lasers"], f"{where}: num_lasers") != len(doc["lasers"]):
        raise FormatError(
            f"{where}: num_lasers is {doc['num_lasers']!r} but 'lasers' has {len(doc['lasers'])} entries"
        )
    if "distance_resolution" in doc:
        res = _number(doc["distance_resolution"], f"{where}: distance_resolution")
        if abs(res - _DISTANCE_UNIT_M) > 1e-9:
            raise FormatError(
                f"{where}: distance_resolution is {res} m, the VLP-16 unit is {_DISTANCE_UNIT_M} m"
            )
    rows = []
    for i, laser in enumerate(doc["lasers"]):
        if not isinstance(laser, dict):
            raise FormatError(f"{where}: lasers[{i}] is not a mapping")
        for key in ("laser_id", "vert_correction", "rot_correction"):
            if key not in laser:
                raise FormatError(f"{where}: lasers[{i}] has no '{key}'")
        for key in _YAML_UNSUPPORTED:
            if key in laser and _number(laser[key], f"{where}: lasers[{i}] {key}") != 0.0:
                raise FormatError(
                    f"{where}: lasers[{i}] {key} is {laser[key]}; glassrs applies only vert_correction "
                    f"and rot_correction (this correction must be 0)"
                )
        rows.append(
            (
                laser["laser_id"],
                _number(laser["vert_correction"], f"{where}: lasers[{i}] vert_correction"),
                _number(laser["rot_correction"], f"{where}: lasers[{i}] rot_correction"),
            )
        )
    return _laser_table(rows, where, "radians", math.pi)


def _calibration_xml(text: bytes, path: Path) -> dict[str, list[float]]:
    where = f"calibration file {path}"
    try:
        root = SafeET.fromstring(text)
    except DefusedXmlException as e:
        raise FormatError(f"{where}: refused XML ({type(e).__name__}: {e})") from None
    except SafeET.ParseError as e:
        raise FormatError(f"{where}: not valid XML ({e})") from None
    db = root if root.tag == "DB" else root.find("DB")
    points = db.find("points_") if db is not None else None
    if points is None:
        raise FormatError(f"{where}: expected a VeloView calibration (<DB> with <points_>)")
    lsb = db.findtext("distLSB_") if db is not None else None
    if lsb is not None and abs(_number(lsb, f"{where}: distLSB_") - _DISTANCE_UNIT_M * 100) > 1e-9:
        raise FormatError(
            f"{where}: distLSB_ is {lsb.strip()} cm, the VLP-16 unit is {_DISTANCE_UNIT_M * 100:g} cm"
        )
    rows = []
    for i, px in enumerate(points.iter("px")):

        def field(name: str, px: Any = px, i: int = i) -> float:
            t = px.findtext(name)
            if t is None:
                raise FormatError(f"{where}: laser {i} (<px> {i}) has no <{name}>")
            return _number(t.strip(), f"{where}: laser {i} <{name}>")

        for name in _XML_UNSUPPORTED:
            if px.find(name) is not None and field(name) != 0.0:
                raise FormatError(
                    f"{where}: laser {i} <{name}> is {field(name)}; glassrs applies only "
                    f"vertCorrection_ and rotCorrection_ (this correction must be 0)"
                )
        rows.append((field("id_"), field("vertCorrection_"), field("rotCorrection_")))
    return _laser_table(rows, where, "degrees", 180.0)


__all__ = [
    "PORTS",
    "SENSORS",
    "PacketDecoder",
    "PcapFrames",
    "decode_scan",
    "default_calibration",
    "encode_packets",
    "load_calibration",
    "open_pcap",
    "read_pcap",
    "write_pcap",
]
