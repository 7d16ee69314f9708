"""Glass confidence maps (Jiang et al.): a classifier of 2-D laser returns on (intensity, incidence
angle, range) and the grid map of glass probabilities built from it, scan by scan.

Train on your own sensor: extract labelled samples from a capture with a map and a glass map
(:func:`extract_samples`), train (:func:`train`, torch), then build maps anywhere with the core's
inference (:func:`build_confidence`, :class:`ConfidenceBuilder`; no torch needed). For a 16-line
LiDAR, :func:`family_samples` draws the samples from the simulator's scene families and the
``confmap`` detector (``glassrs.detect.get("confmap", model=...)``) runs the classifier per point."""

from .build import (
    Capture,
    ConfidenceBuilder,
    build_confidence,
    extract_samples,
    glass_classes,
    score,
    simulate_capture,
)
from .lidar import family_samples, frame_samples
from .model import FEATURES, TrainResult, load_model, train
from .scans import Scans, load_scans, nearest_scans, poses_2d

__all__ = [
    "FEATURES",
    "Capture",
    "ConfidenceBuilder",
    "Scans",
    "TrainResult",
    "build_confidence",
    "extract_samples",
    "family_samples",
    "frame_samples",
    "glass_classes",
    "load_model",
    "load_scans",
    "nearest_scans",
    "poses_2d",
    "score",
    "simulate_capture",
    "train",
]
