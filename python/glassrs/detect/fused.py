"""The fused pipeline as a detector: every cue, their fusion and the persistent glass map (see
``docs/stream.md``). Multi-frame: the glass map lives in the detector object; pass each frame's
pose (sensor → world) for the map to learn and label; ``reset()`` forgets it.

For the whole job — maps, outputs, rerun, pacing — use :class:`glassrs.pipeline.Pipeline` and
``glassrs stream``; this class is the same pipeline behind the common detector interface, for
``glassrs detect --method fused`` and ``glassrs eval --method fused``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .. import _core
from . import Detection, MethodConfig

__all__ = ["Config", "Detector", "FusedDetector"]


class Config(MethodConfig):
    """Parameters of the pipeline: ``cues``, ``glass_map``, ``fusion``, ``map``, ``grid``."""

    method = "fused"


class FusedDetector:
    """The fused pipeline with one config."""

    name = "fused"

    def __init__(self, config: Config | dict[str, Any] | None = None, **overrides: Any) -> None:
        self.config = Config({**(dict(config) if config is not None else {}), **overrides})
        self._core = _core.Detector("fused", dict(self.config))

    def detect(self, frame: Any, pose: np.ndarray | None = None) -> Detection:
        return Detection.from_core(frame, self._core.detect(frame, pose), pose)

    def detect_many(
        self, frames: Iterable[Any], poses: Sequence[np.ndarray | None] | None = None
    ) -> list[Detection]:
        fl = list(frames)
        ps = list(poses) if poses is not None else [None] * len(fl)
        return [self.detect(f, p) for f, p in zip(fl, ps, strict=True)]

    def reset(self) -> None:
        """Forget the glass map."""
        self._core.reset()


Detector = FusedDetector
