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

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import _core
from . import Detection, MethodConfig
from . import load_config as _load_config
from . import save_config as _save_config

__all__ = [
    "Config",
    "Detector",
    "RingVarianceConfig",
    "RingVarianceDetector",
    "calibrate",
    "load_config",
    "save_config",
]

_EXTRA = ("sigma_m", "spans", "edge", "used_intensity")


class RingVarianceConfig(MethodConfig):
    """Parameters of the filter: the core's names and defaults (``ring_variance_defaults``)."""

    method = "ring"


Config = RingVarianceConfig


def save_config(
    path: str | Path, config: RingVarianceConfig, calibration: dict[str, Any] | None = None
) -> None:
    """Write the config (and the calibration figures it came from) as JSON."""
    _save_config(path, config, calibration)


def load_config(path: str | Path) -> RingVarianceConfig:
    """Read a config written by :func:`save_config` (``.json``) or a flat ``.toml`` of the same keys."""
    cfg = _load_config(path, method="ring")
    assert isinstance(cfg, RingVarianceConfig)
    return cfg


def calibrate(
    frames: Sequence[Any], labels: Sequence[np.ndarray], config: RingVarianceConfig | None = None
) -> tuple[RingVarianceConfig, dict[str, Any]]:
    """Calibrate Trh (Eq. 1–3) on frames and their (R, C) label arrays: σ_PCoG is the median
    rolling σ of BEHIND_GLASS returns, σ_PCoO that of OPAQUE and GLASS returns, and
    Trh = (σ_PCoG + σ_PCoO) / 2. Returns the config with the new threshold and the figures."""
    cfg = config or RingVarianceConfig()
    cal = _core.ring_variance_calibrate(list(frames), [np.asarray(x, np.uint8) for x in labels], dict(cfg))
    return cfg.replace(threshold_m=float(cal["threshold_m"])), cal


class RingVarianceDetector:
    """The filter with one config: ``detect(frame)`` or ``detect_many(frames)`` (parallel). It keeps
    no state across frames and does not use poses."""

    name = "ring"

    def __init__(self, config: RingVarianceConfig | dict[str, Any] | None = None, **overrides: Any) -> None:
        base = dict(config) if config is not None else {}
        sensor = getattr(config, "sensor", "VLP-16")
        self.config = RingVarianceConfig({**base, **overrides}, sensor=sensor)
        self._core_cfg = dict(self.config)

    def detect(self, frame: Any, pose: np.ndarray | None = None) -> Detection:
        return Detection.from_core(frame, _core.ring_variance_detect(frame, self._core_cfg), pose, _EXTRA)

    def detect_many(
        self, frames: Iterable[Any], poses: Sequence[np.ndarray | None] | None = None
    ) -> list[Detection]:
        fl = list(frames)
        ps = list(poses) if poses is not None else [None] * len(fl)
        dets = _core.ring_variance_detect_many(fl, self._core_cfg)
        return [Detection.from_core(f, d, p, _EXTRA) for f, d, p in zip(fl, dets, ps, strict=True)]

    def reset(self) -> None:
        """Nothing to forget: the filter works frame by frame."""


Detector = RingVarianceDetector
