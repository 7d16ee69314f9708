"""Intensity + local-structure glass detector with reconstruction (Ye et al. 2023), for VLP-16 and
RS-16 frames.

Near normal incidence glass returns a bright specular peak that falls off within a few degrees.
Per frame the core (``glassrs._core.IntensityStructure``) finds the bright returns nearer than
DistanceThreshold, keeps the strongest of each RangeThreshold cone, tests the divergence of the
intensity gradient on the beam-aligned plane G (Algorithm 1) and four local-structure features
(Algorithm 2), finds the pane's boundaries on G and moves the beams that passed through it onto
G. With poses, frameless planes are kept in the world and joined across frames by quadratic
Bézier curves. See ``docs/intensity_structure.md`` for every parameter and the outputs.

The parameters are the core's (``intensity_structure_defaults``): :class:`IntensityStructureConfig`
holds them; :func:`calibrate` sets IntensityThreshold and DivThreshold from labelled frames.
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
    "IntensityStructureConfig",
    "IntensityStructureDetector",
    "calibrate",
    "load_config",
    "save_config",
]

_EXTRA = ("candidates", "peaks", "planes", "curve_reconstructed")


class IntensityStructureConfig(MethodConfig):
    """Parameters of the detector: the core's names and defaults (``intensity_structure_defaults``)."""

    method = "structure"

    @classmethod
    def for_sensor(cls, sensor: str, **overrides: Any) -> IntensityStructureConfig:
        """The defaults with IntensityThreshold set for a sensor's intensity scale: the paper's 80
        for the RS-16 (0–255 intensity); 120 for the VLP-16, whose calibrated reflectivity puts
        every diffuse surface in 0–100 (a white wall head-on reads 100) and specular returns
        in 101–255 — the threshold must lie above the diffuse band."""
        if sensor not in ("VLP-16", "RS-16"):
            from ..errors import InputError

            raise InputError(f"sensor: expected 'VLP-16' or 'RS-16', got {sensor!r}")
        base = {"intensity_threshold": 120.0} if sensor == "VLP-16" else {}
        return cls({**base, **overrides}, sensor=sensor)


Config = IntensityStructureConfig


def save_config(
    path: str | Path, config: IntensityStructureConfig, calibration: dict[str, Any] | None = None
) -> None:
    """Write the config (and the calibration figures it came from) as JSON."""
    _save_config(path, config, calibration)


def load_config(path: str | Path) -> IntensityStructureConfig:
    """Read a config written by :func:`save_config` (``.json``) or a flat ``.toml`` of the same keys."""
    cfg = _load_config(path, method="structure")
    assert isinstance(cfg, IntensityStructureConfig)
    return cfg


def calibrate(
    frames: Sequence[Any],
    labels: Sequence[np.ndarray],
    config: IntensityStructureConfig | None = None,
    sensor: str | None = None,
) -> tuple[IntensityStructureConfig, dict[str, Any]]:
    """Set IntensityThreshold and DivThreshold from frames and their (R, C) label arrays (GLASS
    marks returns from the pane itself).

    IntensityThreshold: 1 below the 5th percentile of the frames' glass peaks (the brightest GLASS
    return nearer than DistanceThreshold in each frame that has one), so 95 % of the peaks stay
    candidates. DivThreshold: the split of the surviving candidates' divergences (glass vs other)
    that maximises TPR − FPR. Returns the new config and the figures (``glass_peaks``,
    ``glass_div``, ``other_div``, ``other_near``)."""
    cfg = config or IntensityStructureConfig()
    cal = _core.intensity_structure_calibrate(
        list(frames), [np.asarray(x, np.uint8) for x in labels], dict(cfg)
    )
    new = cal.pop("config")
    out = IntensityStructureConfig(
        dict(cfg),
        sensor=sensor or cfg.sensor,
        intensity_threshold=float(new["intensity_threshold"]),
        div_threshold=float(new["div_threshold"]),
    )
    return out, cal


class IntensityStructureDetector:
    """The detector with one config: ``detect(frame, pose=None)``; with poses it keeps frameless
    glass planes in the world and the Bézier curves that join them (``store()``; ``reset()``
    forgets them). ``Detection.extra`` holds ``candidates`` (returns past both thresholds),
    ``peaks`` (the candidates after the cone suppression, with divergence, features and the
    ``stage`` reached: 0 divergence failed, 1 structure failed, 2 glass, 3 region not a pane),
    ``planes`` (the accepted planes of the frame, sensor frame) and ``curve_reconstructed``."""

    name = "structure"

    def __init__(
        self, config: IntensityStructureConfig | dict[str, Any] | None = None, **overrides: Any
    ) -> None:
        base = dict(config) if config is not None else {}
        sensor = getattr(config, "sensor", "VLP-16")
        self.config = IntensityStructureConfig({**base, **overrides}, sensor=sensor)
        self._core = _core.IntensityStructure(dict(self.config))
        self._planes: list[dict[str, np.ndarray]] = []

    def detect(self, frame: Any, pose: np.ndarray | None = None) -> Detection:
        p = None if pose is None else np.asarray(pose, np.float64)
        d = self._core.detect(frame, p)
        self._planes.append(d["planes"])
        return Detection.from_core(frame, d, p, _EXTRA)

    def detect_many(
        self, frames: Iterable[Any], poses: Sequence[np.ndarray | None] | None = None
    ) -> list[Detection]:
        fl = list(frames)
        ps = list(poses) if poses is not None else [None] * len(fl)
        if len(ps) != len(fl):
            from ..errors import InputError

            raise InputError(f"poses: expected {len(fl)} (one per frame), got {len(ps)}")
        return [self.detect(f, p) for f, p in zip(fl, ps, strict=True)]

    def reset(self) -> None:
        """Forget the planes and curves kept across frames."""
        self._core.reset()
        self._planes.clear()

    def store(self) -> dict[str, np.ndarray]:
        """The world planes kept across frames and the curves joining them (see the core's
        ``IntensityStructure.store``)."""
        return dict(self._core.store())

    def npz_extra(self, detections: Sequence[Detection]) -> dict[str, np.ndarray]:
        """The arrays ``glassrs detect`` adds to its npz: every frame's planes (``plane_frame``
        (P,) frame index, ``plane_origin`` / ``plane_normal`` / ``plane_x_axis`` (P, 3) sensor
        frame, ``plane_extent`` (P, 4) x′ min/max, y′ min/max on the plane, m, ``plane_framed``
        (P,)), ``candidates`` (F,), and with poses the stored world planes and curves
        (``world_plane_*``, ``curve_points`` (K, 3, 2), ``curve_z`` (K, 2), ``curve_ends`` (K, 2))."""
        idx, org, nrm, xax, ext, fr = [], [], [], [], [], []
        for k, d in enumerate(detections):
            pl = d.extra.get("planes")
            if pl is None:
                continue
            n = len(pl["ring"])
            idx.append(np.full(n, k, np.int64))
            org.append(pl["origin"])
            nrm.append(pl["normal"])
            xax.append(pl["x_axis"])
            ext.append(pl["extent"])
            fr.append(pl["framed"])

        def cat(v: list[np.ndarray], shape: tuple[int, ...], dtype: Any) -> np.ndarray:
            return np.concatenate(v).astype(dtype) if v else np.zeros(shape, dtype)

        out = {
            "plane_frame": cat(idx, (0,), np.int64),
            "plane_origin": cat(org, (0, 3), np.float64),
            "plane_normal": cat(nrm, (0, 3), np.float64),
            "plane_x_axis": cat(xax, (0, 3), np.float64),
            "plane_extent": cat(ext, (0, 4), np.float64),
            "plane_framed": cat(fr, (0,), bool),
            "candidates": np.array([int(d.extra.get("candidates", 0)) for d in detections], np.int64),
        }
        if any(d.pose is not None for d in detections):
            s = self.store()
            out.update(
                {
                    "world_plane_origin": s["plane_origin"],
                    "world_plane_normal": s["plane_normal"],
                    "world_plane_x_axis": s["plane_x_axis"],
                    "world_plane_z": s["plane_z"],
                    "world_plane_frame": s["plane_frame"],
                    "world_plane_parent": s["plane_parent"],
                    "curve_points": s["curve_points"],
                    "curve_z": s["curve_z"],
                    "curve_ends": s["curve_ends"],
                }
            )
        return out


Detector = IntensityStructureDetector
