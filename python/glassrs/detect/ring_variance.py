"""Ring-variance glass filter with range correction (Tibebu et al. 2021).

Filter 1 flags a return as a glass candidate when the rolling standard deviation σ of range over
its window (``before + 1 + after``, paper 5 + 1 + 5) exceeds the threshold Trh; filter 2 keeps
candidates inside *spans* that start where range rises and intensity falls and end where range
falls and intensity rises, and accepts a span when at least ``min_candidate_fraction`` of its
interior returns are candidates. Through-glass returns are moved onto the pane between the span's
ends. See ``docs/ring_variance.md`` for every parameter, the labels and ``glass_prob``.

The threshold comes from :func:`calibrate` (paper Eq. 1–3) on labelled frames and is stored with the
sensor model in a small JSON (or TOML) file that :func:`load_config` reads.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from .. import _core
from ..errors import InputError, SourceError
from . import Detection

__all__ = [
    "RingVarianceConfig",
    "RingVarianceDetector",
    "calibrate",
    "load_config",
    "save_config",
]

_DEFAULTS = _core.ring_variance_defaults()


@dataclass
class RingVarianceConfig:
    """Parameters of the filter (defaults are the core's) plus the sensor model they belong to."""

    before: int = _DEFAULTS["before"]
    after: int = _DEFAULTS["after"]
    min_count: int = _DEFAULTS["min_count"]
    threshold_m: float = _DEFAULTS["threshold_m"]
    edge: str = _DEFAULTS["edge"]
    jump_abs_m: float = _DEFAULTS["jump_abs_m"]
    jump_rel: float = _DEFAULTS["jump_rel"]
    intensity_step: float = _DEFAULTS["intensity_step"]
    intensity_ratio: float = _DEFAULTS["intensity_ratio"]
    transmission_ratio: float = _DEFAULTS["transmission_ratio"]
    intensity: str = _DEFAULTS["intensity"]
    min_candidate_fraction: float = _DEFAULTS["min_candidate_fraction"]
    whole_span: bool = _DEFAULTS["whole_span"]
    correction: str = _DEFAULTS["correction"]
    column_margin_m: float = _DEFAULTS["column_margin_m"]
    #: sensor model the threshold was calibrated for (informative)
    sensor: str = "VLP-16"

    def core(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("sensor")
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RingVarianceConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known - {"method", "calibration"})
        if unknown:
            raise InputError(f"config: expected keys among {sorted(known)}, got unknown {unknown}")
        cfg = cls(**{k: v for k, v in d.items() if k in known})
        return cfg


def save_config(
    path: str | Path, config: RingVarianceConfig, calibration: dict[str, Any] | None = None
) -> None:
    """Write the config (and the calibration figures it came from) as JSON."""
    d: dict[str, Any] = {"method": "ring", **asdict(config)}
    if calibration is not None:
        d["calibration"] = {k: (float(v) if isinstance(v, float) else v) for k, v in calibration.items()}
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


def load_config(path: str | Path) -> RingVarianceConfig:
    """Read a config written by :func:`save_config` (``.json``) or a flat ``.toml`` of the same keys."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise SourceError(f"calibration config {p}: {e}") from e
    try:
        d = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (ValueError, tomllib.TOMLDecodeError) as e:
        raise InputError(f"calibration config {p}: expected JSON or TOML, got {e}") from e
    if not isinstance(d, dict):
        raise InputError(f"calibration config {p}: expected a mapping, got {type(d).__name__}")
    if d.get("method", "ring") != "ring":
        raise InputError(f"calibration config {p}: expected method 'ring', got {d.get('method')!r}")
    return RingVarianceConfig.from_dict(d)


def calibrate(
    frames: Sequence[Any], labels: Sequence[np.ndarray], config: RingVarianceConfig | None = None
) -> tuple[RingVarianceConfig, dict[str, Any]]:
    """Calibrate Trh (Eq. 1–3) on frames and their (R, C) label arrays: σ_PCoG is the median
    rolling σ of BEHIND_GLASS returns, σ_PCoO that of OPAQUE and GLASS returns, and
    Trh = (σ_PCoG + σ_PCoO) / 2. Returns the config with the new threshold and the figures."""
    cfg = config or RingVarianceConfig()
    cal = _core.ring_variance_calibrate(list(frames), [np.asarray(x, np.uint8) for x in labels], cfg.core())
    out = RingVarianceConfig(**{**asdict(cfg), "threshold_m": float(cal["threshold_m"])})
    return out, cal


def _detection(frame: Any, d: dict[str, Any]) -> Detection:
    return Detection(
        labels=d["labels"],
        glass_prob=d["glass_prob"],
        range_m=d["range_m"],
        raw_range_m=d["raw_range_m"],
        reconstructed=d["reconstructed"],
        azimuth_deg=np.asarray(frame.azimuth_deg),
        elevation_deg=np.asarray(frame.elevation_deg),
        timestamp_s=float(frame.timestamp),
        extra={k: d[k] for k in ("x", "y", "z", "sigma_m", "spans", "edge", "used_intensity")},
    )


class RingVarianceDetector:
    """The filter with one config: ``detect(frame)`` or ``detect_many(frames)`` (parallel)."""

    def __init__(self, config: RingVarianceConfig | None = None, **overrides: Any) -> None:
        cfg = config or RingVarianceConfig()
        if overrides:
            cfg = RingVarianceConfig.from_dict({**asdict(cfg), **overrides})
        self.config = cfg
        self._core_cfg = cfg.core()

    def detect(self, frame: Any) -> Detection:
        return _detection(frame, _core.ring_variance_detect(frame, self._core_cfg))

    def detect_many(self, frames: Iterable[Any]) -> list[Detection]:
        fl = list(frames)
        dets = _core.ring_variance_detect_many(fl, self._core_cfg)
        return [_detection(f, d) for f, d in zip(fl, dets, strict=True)]
