"""SICK laser scans from CoLa-B ``LMDscandata`` telegrams (e.g. a capture of a TiM / LMS scanner's
TCP stream), with their RSSI intensities, as :class:`Scans`.

A telegram is ``02 02 02 02``, a big-endian u32 length, the payload, and a checksum byte (XOR of
the payload). The payload ``sSN LMDscandata `` carries (big-endian): version u16, device number u16,
serial u32, status 2×u8, telegram and scan counters u16, time since start-up and of transmission u32
(µs), input and output status 2×u8 each, a reserved u16, scan and measurement frequency u32, the
encoders (u16 count, then u32 + u16 each), then the 16-bit channels (u16 count) and the 8-bit
channels (u16 count), each: a 5-character name (``DIST1``, ``RSSI1``, …), scale f32, offset f32,
start angle i32 (1/10000°), angular step u16 (1/10000°), count u16, values."""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np

from ..errors import FormatError, SourceError
from .scans import Scans

__all__ = ["parse_lmd_scandata", "read_sick_json", "telegrams"]

_CMD = b"sSN LMDscandata "


def telegrams(stream: bytes) -> list[bytes]:
    """The payloads of the CoLa-B telegrams in a byte stream whose checksum is right."""
    out, k = [], 0
    while True:
        k = stream.find(b"\x02\x02\x02\x02", k)
        if k < 0 or k + 8 > len(stream):
            return out
        (n,) = struct.unpack(">I", stream[k + 4 : k + 8])
        end = k + 8 + n
        if n == 0 or end + 1 > len(stream):
            k += 1
            continue
        payload = stream[k + 8 : end]
        cs = 0
        for b in payload:
            cs ^= b
        if cs == stream[end]:
            out.append(payload)
            k = end + 1
        else:
            k += 1


def parse_lmd_scandata(p: bytes) -> dict[str, object]:
    """One ``LMDscandata`` payload: ``channels`` {name: (values float64 (n,), start_deg, step_deg)}
    (scale and offset applied), ``scan_counter``, ``time_us``, ``scan_hz``."""
    if not p.startswith(_CMD):
        raise FormatError("not an LMDscandata telegram")
    pos = len(_CMD)

    def take(fmt: str) -> tuple:
        nonlocal pos
        size = struct.calcsize(fmt)
        if pos + size > len(p):
            raise FormatError(f"LMDscandata telegram cut short at byte {pos} of {len(p)}")
        v = struct.unpack(fmt, p[pos : pos + size])
        pos += size
        return v

    _ver, _dev, _serial, _s0, _s1, _tel, scan, t_start, _t_tx = take(">HHIBBHHII")
    take(">BBBBH")
    scan_hz, _meas_hz = take(">II")
    (n_enc,) = take(">H")
    if n_enc > 16:
        raise FormatError(f"LMDscandata: {n_enc} encoders")
    for _ in range(n_enc):
        take(">IH")
    channels: dict[str, tuple[np.ndarray, float, float]] = {}
    for width in (2, 1):
        (n_ch,) = take(">H")
        if n_ch > 16:
            raise FormatError(f"LMDscandata: {n_ch} channels")
        for _ in range(n_ch):
            (name,) = take(">5s")
            scale, offset, start, step, n = take(">ffiHH")
            if pos + width * n > len(p):
                raise FormatError("LMDscandata channel data cut short")
            dt = ">u2" if width == 2 else "u1"
            v = np.frombuffer(p, dtype=dt, count=n, offset=pos).astype(np.float64)
            pos += width * n
            channels[name.decode("ascii", "replace")] = (v * scale + offset, start / 1e4, step / 1e4)
    return {"channels": channels, "scan_counter": scan, "time_us": t_start, "scan_hz": scan_hz / 100.0}


def read_sick_json(path: str | os.PathLike[str]) -> Scans:
    """Scans of a JSON-wrapped packet capture (a list of ``_source.layers.tcp`` records with a
    ``tcp.payload`` of colon-separated hex bytes): the TCP payloads joined, the telegrams found,
    every ``LMDscandata`` with a ``DIST1`` channel kept (ranges in m; ``RSSI1`` as intensity, NaN
    when absent; 0 = no return → NaN)."""
    p = Path(path)
    try:
        records = json.loads(p.read_text())
    except OSError as e:
        raise SourceError(f"reading {p}: {e}") from e
    except json.JSONDecodeError as e:
        raise FormatError(f"{p}: not JSON ({e})") from e
    chunks, times = [], []
    for r in records if isinstance(records, list) else []:
        tcp = r.get("_source", {}).get("layers", {}).get("tcp", {}) if isinstance(r, dict) else {}
        hexs = tcp.get("tcp.payload")
        if isinstance(hexs, str) and hexs:
            try:
                chunks.append(bytes.fromhex(hexs.replace(":", "")))
            except ValueError as e:
                raise FormatError(f"{p}: tcp.payload is not hex ({e})") from e
            times.append(float(tcp.get("Timestamps", {}).get("tcp.time_relative", "nan")))
    rows, ints, ts, geom = [], [], [], None
    for t in telegrams(b"".join(chunks)):
        if not t.startswith(_CMD):
            continue
        d = parse_lmd_scandata(t)
        ch = d["channels"]
        if "DIST1" not in ch:  # type: ignore[operator]
            continue
        dist, start, step = ch["DIST1"]  # type: ignore[index]
        g = (len(dist), start, step)
        if geom is None:
            geom = g
        elif g != geom:
            continue  # another field of view (a different echo or layer): keep the first
        r = np.where(dist > 0, dist / 1000.0, np.nan).astype(np.float32)
        rs = ch.get("RSSI1")  # type: ignore[attr-defined]
        inten = (
            rs[0].astype(np.float32)
            if rs is not None and len(rs[0]) == len(r)
            else np.full(len(r), np.nan, np.float32)
        )
        rows.append(r)
        ints.append(inten)
        ts.append(d["time_us"] * 1e-6)  # type: ignore[operator]
    if not rows or geom is None:
        raise FormatError(f"{p}: no LMDscandata telegrams with a DIST1 channel")
    n, start, step = geom
    return Scans(np.stack(rows), np.stack(ints), np.deg2rad(start), np.deg2rad(step), np.asarray(ts))
