"""The fused pipeline as a detector: every cue, their fusion and the persistent glass map (see
``docs/stream.md``). Multi-frame: the glass map lives in the detector object; pass each frame's
pose (sensor → world) for the map to learn and label; ``reset()`` forgets it.

For the whole job — maps, outputs, rerun, pacing — use :class:`glassrs.pipeline.Pipeline` and
``glassrs stream``; this class is the same pipeline behind the common detector interface, for
``glassrs detect --method fused`` and ``glassrs eval --method fused``.
"""

from __future__ import annotations

from . import CoreDetector, MethodConfig

__all__ = ["Config", "Detector", "FusedDetector"]


class Config(MethodConfig):
    """Parameters of the pipeline: ``cues``, ``glass_map``, ``fusion``, ``map``, ``grid``."""

    method = "fused"


class FusedDetector(CoreDetector):
    """The fused pipeline with one config."""

    name = "fused"
    Config = Config


Detector = FusedDetector
