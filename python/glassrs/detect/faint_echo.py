"""The faint glass echo cue: returns fainter than any diffuse surface (``max_intensity``, 0.5 on
the VLP-16's calibrated reflectivity: the pane's own weak backscatter reads 0), clustered with
other faint returns, are labelled GLASS. Off the normal a pane scatters back a small share of the
pulse, and where the echo from behind it is weaker still the sensor reports that faint echo, on the
pane. The cue marks where the pane is; the glass map of the fused pipeline learns from it and
labels the beams that cross the pane. See ``docs/stream.md``.
"""

from __future__ import annotations

from . import CoreDetector, MethodConfig

__all__ = ["Config", "Detector", "FaintEchoDetector"]


class Config(MethodConfig):
    """Parameters of the cue: ``max_intensity``, ``min_range_m``, ``max_range_m``, ``window``,
    ``min_support``, ``probability`` (the core's)."""

    method = "faint"


class FaintEchoDetector(CoreDetector):
    """The cue with one config (single-frame: no state, no pose)."""

    name = "faint"
    Config = Config


Detector = FaintEchoDetector
