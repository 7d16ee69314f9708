"""The dual-return gap cue: where the two echoes of a pulse lie more than ``min_gap_m`` (5 cm)
apart, the nearer came from the glass surface and the farther from what lies behind it.

A dual-return frame (``frame.returns == 2``: layer 0 strongest, layer 1 last or second strongest)
is labelled on layer 0: GLASS where its echo is the nearer one, BEHIND_GLASS where it is the farther
one — then moved onto the pane (the nearer echo's range along the same beam) and flagged
reconstructed. Single-return frames give no evidence (every return OPAQUE, probability 0). See
``docs/stream.md``.
"""

from __future__ import annotations

from . import CoreDetector, MethodConfig

__all__ = ["Config", "Detector", "DualReturnDetector"]


class Config(MethodConfig):
    """Parameters of the cue: ``min_gap_m``, ``max_gap_m``, ``probability`` (the core's)."""

    method = "dual"


class DualReturnDetector(CoreDetector):
    """The cue with one config (single-frame: no state, no pose)."""

    name = "dual"
    Config = Config


Detector = DualReturnDetector
