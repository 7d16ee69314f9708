"""Glass detectors and the output contract they share.

Every detector returns, per frame, a :class:`Detection`: ``labels`` uint8 (R, C) in the
:class:`glassrs.Label` taxonomy, ``glass_prob`` float32 (R, C), corrected ``range_m`` float32 (R, C),
``raw_range_m`` float32 (R, C) and ``reconstructed`` bool (R, C), with the frame's ``azimuth_deg``
(C), ``elevation_deg`` (R) and ``timestamp_s``. :func:`write_npz` stacks detections of F frames into
one ``.npz`` (see :data:`NPZ_FIELDS`); frames whose column counts differ are padded at the end of
each ring to the largest C with NaN ranges / probabilities / azimuths, label NONE and
``reconstructed`` False.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["Detection", "METHODS", "NPZ_FIELDS", "get_detector", "stack", "write_npz"]

#: Fields of the npz written by :func:`write_npz` (F frames, R rings, C columns).
NPZ_FIELDS: dict[str, str] = {
    "labels": "uint8 (F, R, C): Label ids (NONE, OPAQUE, GLASS, BEHIND_GLASS, REFLECTION)",
    "glass_prob": "float32 (F, R, C): probability that the beam met glass",
    "range_m": "float32 (F, R, C): corrected range (on the pane for reconstructed beams)",
    "raw_range_m": "float32 (F, R, C): range as measured",
    "reconstructed": "bool (F, R, C): range moved onto the pane",
    "azimuth_deg": "float32 (F, C): column azimuths",
    "elevation_deg": "float32 (R,): ring elevations, ring 0 lowest",
    "timestamp_s": "float64 (F,): frame timestamps",
}


@dataclass
class Detection:
    """Per-frame result of a detector (arrays are rings × columns, ring 0 lowest)."""

    labels: np.ndarray
    glass_prob: np.ndarray
    range_m: np.ndarray
    raw_range_m: np.ndarray
    reconstructed: np.ndarray
    azimuth_deg: np.ndarray
    elevation_deg: np.ndarray
    timestamp_s: float
    #: detector-specific extras (e.g. ring variance: ``sigma_m``, ``x``/``y``/``z``, ``spans``)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.labels.shape[0]), int(self.labels.shape[1]))


def stack(detections: Sequence[Detection]) -> dict[str, np.ndarray]:
    """Stack detections of F frames into the npz arrays, padding columns to the largest C."""
    if not detections:
        raise InputError("detections: expected at least one frame, got none")
    rings = {d.shape[0] for d in detections}
    if len(rings) != 1:
        raise InputError(f"detections: expected one ring count, got {sorted(rings)}")
    (r,) = rings
    f = len(detections)
    c = max(d.shape[1] for d in detections)
    out = {
        "labels": np.zeros((f, r, c), np.uint8),
        "glass_prob": np.full((f, r, c), np.nan, np.float32),
        "range_m": np.full((f, r, c), np.nan, np.float32),
        "raw_range_m": np.full((f, r, c), np.nan, np.float32),
        "reconstructed": np.zeros((f, r, c), bool),
        "azimuth_deg": np.full((f, c), np.nan, np.float32),
        "elevation_deg": np.asarray(detections[0].elevation_deg, np.float32),
        "timestamp_s": np.array([d.timestamp_s for d in detections], np.float64),
    }
    for i, d in enumerate(detections):
        n = d.shape[1]
        for k in ("labels", "glass_prob", "range_m", "raw_range_m", "reconstructed"):
            out[k][i, :, :n] = getattr(d, k)
        out["azimuth_deg"][i, :n] = d.azimuth_deg
    return out


def write_npz(
    path: str | Path, detections: Sequence[Detection], **extra: np.ndarray
) -> dict[str, np.ndarray]:
    """Write the stacked detections (and any extra arrays) to ``path`` (compressed npz)."""
    arrays = stack(detections)
    arrays.update(extra)
    np.savez_compressed(Path(path), **arrays)  # type: ignore[arg-type]
    return arrays


def _ring(**kw: Any) -> Callable[[Iterable[Any]], list[Detection]]:
    from .ring_variance import RingVarianceDetector

    return RingVarianceDetector(**kw).detect_many


#: Implemented detection methods: name → factory of ``detect_many(frames) -> list[Detection]``.
METHODS: dict[str, Callable[..., Callable[[Iterable[Any]], list[Detection]]]] = {"ring": _ring}


def get_detector(method: str, **kw: Any) -> Callable[[Iterable[Any]], list[Detection]]:
    """``detect_many`` of the named method."""
    try:
        factory = METHODS[method]
    except KeyError:
        raise InputError(f"method: expected one of {sorted(METHODS)}, got {method!r}") from None
    return factory(**kw)
