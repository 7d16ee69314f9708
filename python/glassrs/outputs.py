"""Files a stream run leaves behind: the detection file (written with bounded memory), corrected
clouds as PLY with a label field, the glass-aware map, the nav2 keepout mask, the glass map, the
trajectory and pictures of the maps."""

from __future__ import annotations

import json
import shutil
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from .detect import Detection
from .errors import InputError

__all__ = ["DetectionWriter", "map_picture", "write_glass_map", "write_ply", "write_png"]

_FIELDS = {
    "labels": (np.uint8, 0),
    "glass_prob": (np.float32, np.nan),
    "range_m": (np.float32, np.nan),
    "raw_range_m": (np.float32, np.nan),
    "reconstructed": (np.bool_, False),
}


class DetectionWriter:
    """Writes the detection file (see ``glassrs.detect.NPZ_FIELDS``, plus ``poses``) of a run of
    any length with bounded memory: each frame is appended to scratch files as it comes, and
    :meth:`close` pads them to the largest column count and packs them into one npz, a few MiB at
    a time."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._dir = Path(tempfile.mkdtemp(prefix="glassrs-det-", dir=self.path.parent))
        self._files = {k: open(self._dir / k, "wb") for k in _FIELDS}  # noqa: SIM115 - closed in close()
        self._az = open(self._dir / "azimuth", "wb")  # noqa: SIM115
        self._cols: list[int] = []
        self._times: list[float] = []
        self._poses: list[np.ndarray] = []
        self._rings: int | None = None
        self._elev: np.ndarray | None = None

    def add(self, d: Detection) -> None:
        r, c = d.shape
        if self._rings is None:
            self._rings, self._elev = r, np.asarray(d.elevation_deg, np.float32)
        elif r != self._rings:
            raise InputError(f"detection: expected {self._rings} rings like the first frame, got {r}")
        for k, (dt, _) in _FIELDS.items():
            self._files[k].write(np.ascontiguousarray(getattr(d, k), dt).tobytes())
        self._az.write(np.asarray(d.azimuth_deg, np.float32).tobytes())
        self._cols.append(c)
        self._times.append(d.timestamp_s)
        self._poses.append(np.full((4, 4), np.nan) if d.pose is None else np.asarray(d.pose, np.float64))

    def close(self) -> Path | None:
        """Pack the npz; returns its path (None when no frame was added)."""
        for fh in (*self._files.values(), self._az):
            fh.close()
        try:
            if not self._cols:
                return None
            f, r, cmax = len(self._cols), int(self._rings or 0), max(self._cols)
            arrays: dict[str, Any] = {}
            for k, (dt, fill) in _FIELDS.items():
                out = np.lib.format.open_memmap(self._dir / f"{k}.npy", "w+", dt, (f, r, cmax))
                src = np.memmap(self._dir / k, dt, "r")
                o = 0
                for i, c in enumerate(self._cols):
                    out[i, :, :c] = src[o : o + r * c].reshape(r, c)
                    out[i, :, c:] = fill
                    o += r * c
                arrays[k] = out
            az = np.full((f, cmax), np.nan, np.float32)
            src = np.memmap(self._dir / "azimuth", np.float32, "r")
            o = 0
            for i, c in enumerate(self._cols):
                az[i, :c] = src[o : o + c]
                o += c
            arrays["azimuth_deg"] = az
            arrays["elevation_deg"] = self._elev
            arrays["timestamp_s"] = np.asarray(self._times, np.float64)
            if any(np.isfinite(p).all() for p in self._poses):
                arrays["poses"] = np.stack(self._poses)
            np.savez_compressed(self.path, **arrays)
            return self.path
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)


def write_ply(path: str | Path, d: Detection, intensity: np.ndarray | None = None) -> None:
    """The corrected cloud of one detection as a binary little-endian PLY with fields x y z
    intensity (float32) label (uint8) reconstructed (uint8); points without a return are left out."""
    ok = np.isfinite(d.x) & np.isfinite(d.y) & np.isfinite(d.z)
    n = int(ok.sum())
    rec = np.empty(
        n, [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("label", "u1"), ("rec", "u1")]
    )
    rec["x"], rec["y"], rec["z"] = d.x[ok], d.y[ok], d.z[ok]
    rec["intensity"] = 0.0 if intensity is None else np.asarray(intensity, np.float32)[ok]
    rec["label"] = d.labels[ok]
    rec["rec"] = d.reconstructed[ok]
    head = (
        "ply\nformat binary_little_endian 1.0\ncomment glassrs corrected cloud; label: glassrs.Label ids\n"
        f"element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float intensity\nproperty uchar label\nproperty uchar reconstructed\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(head.encode())
        f.write(rec.tobytes())


def write_glass_map(path: str | Path, glass_map: Any) -> None:
    """The glass map as an npz: ``probability`` (H, W), ``resolution``, ``origin`` and the panes as
    arrays ``pane_a`` / ``pane_b`` (P, 2), ``pane_z`` (P, 2), ``pane_cells``, ``pane_confidence``;
    and the panes as JSON beside it (``.json``)."""
    panes = glass_map.panes
    np.savez_compressed(
        path,
        probability=glass_map.probability,
        resolution=np.float64(glass_map.resolution),
        origin=np.asarray(glass_map.origin, np.float64),
        pane_a=np.asarray([p["a"] for p in panes], np.float64).reshape(-1, 2),
        pane_b=np.asarray([p["b"] for p in panes], np.float64).reshape(-1, 2),
        pane_z=np.asarray([(p["z_min"], p["z_max"]) for p in panes], np.float64).reshape(-1, 2),
        pane_cells=np.asarray([p["cells"] for p in panes], np.int64),
        pane_confidence=np.asarray([p["confidence"] for p in panes], np.float32),
    )
    Path(path).with_suffix(".json").write_text(json.dumps({"panes": panes}, indent=1) + "\n")


def map_picture(
    occupancy: np.ndarray, glass: np.ndarray | None = None, path: str | Path | None = None
) -> np.ndarray:
    """An RGB picture (first row = top) of an OccupancyGrid-style int8 map (−1 unknown, 0…100),
    glass cells (bool, same shape, row 0 = bottom) in blue; written as PNG when ``path`` is given."""
    occ = np.asarray(occupancy)
    img = np.full(occ.shape + (3,), 205, np.uint8)
    img[(occ >= 0) & (occ < 35)] = 254
    img[occ >= 65] = 0
    if glass is not None:
        img[np.asarray(glass, bool)] = (30, 110, 255)
    img = img[::-1]
    if path is not None:
        write_png(path, img)
    return img


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    """An 8-bit RGB (H, W, 3) or grey (H, W) image as PNG (no dependency beyond zlib)."""
    a = np.ascontiguousarray(rgb, np.uint8)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in (1, 3):
        raise InputError(f"image: expected (H, W) or (H, W, 3) uint8, got shape {a.shape}")
    h, w, ch = a.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * ch)], 1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    head = struct.pack(">IIBBBBB", w, h, 8, 2 if ch == 3 else 0, 0, 0, 0)
    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", head)
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
    Path(path).write_bytes(png)
