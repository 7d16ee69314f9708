"""The (intensity, incidence, range) glass classifier of Jiang et al. on every return of a 16-line
frame (the ``confmap`` method).

The incidence of each beam is taken from the frame itself (the surface normal from the neighbours
along and across the rings, ``glassrs._core.frame_incidence``); returns whose glass probability
exceeds ``threshold`` are labelled GLASS — the pane's own returns: the classifier moves nothing.
It needs a model trained for the sensor: ``glassrs confmap lidar-samples`` draws labelled samples
of the simulator's scene families and ``glassrs confmap train`` fits the classifier (see
``docs/confidence.md``).
"""

from __future__ import annotations

from . import CoreDetector, MethodConfig

__all__ = ["Config", "ConfidenceDetector", "Detector"]


class Config(MethodConfig):
    """Parameters: ``model`` (the safetensors file, required), ``threshold``, ``max_neighbour_m``."""

    method = "confmap"


class ConfidenceDetector(CoreDetector):
    """The classifier with one model (single-frame: no state, no pose)."""

    name = "confmap"
    Config = Config


Detector = ConfidenceDetector
