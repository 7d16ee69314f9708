"""Glass detectors: one interface, one result type, one registry.

- :class:`Detection` — the per-point result of every detector on one frame: ``labels`` uint8 (R, C)
  in the :class:`glassrs.Label` taxonomy, ``glass_prob`` float32 (R, C), corrected ``range_m`` and
  raw ``raw_range_m`` float32 (R, C), ``reconstructed`` bool (R, C), corrected ``x`` / ``y`` / ``z``
  float32 (R, C) in the sensor frame, the frame's ``azimuth_deg`` (C), ``elevation_deg`` (R),
  ``timestamp_s``, the ``pose`` used (4×4, or None) and method-specific ``extra`` arrays.
- :class:`Detector` — ``detect(frame, pose=None) -> Detection``, ``detect_many(frames, poses=None)``,
  ``reset()``; a method that keeps state across frames keeps it in the detector object.
- The registry: :func:`methods` lists the methods of the compiled core (name, module, summary,
  defaults); :func:`get` builds the detector of a name from the module ``glassrs.detect.<module>``
  (its class ``Detector``). The CLI's ``--method`` reads it.
- :class:`MethodConfig` — a method's parameters as a dict with attribute access; the names, types,
  defaults and checks are the core's (one definition per method).

:func:`write_npz` stacks detections of F frames into one ``.npz`` (see :data:`NPZ_FIELDS`); frames
whose column counts differ are padded at the end of each ring to the largest C with NaN ranges /
probabilities / azimuths, label NONE and ``reconstructed`` False.
"""

from __future__ import annotations

import importlib
import json
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: tomllib's parser as the tomli package
    import tomli as tomllib

from .. import _core
from ..errors import InputError, SourceError

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = [
    "CoreDetector",
    "Detection",
    "Detector",
    "MethodConfig",
    "NPZ_FIELDS",
    "get",
    "load_config",
    "methods",
    "save_config",
    "stack",
    "write_npz",
]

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

_PER_POINT = ("labels", "glass_prob", "range_m", "raw_range_m", "reconstructed")


@dataclass
class Detection:
    """Per-frame result of a detector (arrays are rings × columns, ring 0 lowest)."""

    labels: np.ndarray
    glass_prob: np.ndarray
    range_m: np.ndarray
    raw_range_m: np.ndarray
    reconstructed: np.ndarray
    #: corrected coordinates in the sensor frame (x forward, y left, z up), m
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    azimuth_deg: np.ndarray
    elevation_deg: np.ndarray
    timestamp_s: float
    #: sensor → world (4×4) the detector used, if any
    pose: np.ndarray | None = None
    #: method-specific results (ring variance: ``sigma_m``, ``spans``, ``edge``, ``used_intensity``)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.labels.shape[0]), int(self.labels.shape[1]))

    @property
    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The corrected coordinates ``(x, y, z)``, as the maps take them."""
        return (self.x, self.y, self.z)

    @classmethod
    def from_core(
        cls, frame: Any, d: dict[str, Any], pose: np.ndarray | None = None, extra: Sequence[str] = ()
    ) -> Detection:
        """A detection from the dict a core binding returns for ``frame``."""
        return cls(
            labels=d["labels"],
            glass_prob=d["glass_prob"],
            range_m=d["range_m"],
            raw_range_m=d["raw_range_m"],
            reconstructed=d["reconstructed"],
            x=d["x"],
            y=d["y"],
            z=d["z"],
            azimuth_deg=np.asarray(frame.azimuth_deg),
            elevation_deg=np.asarray(frame.elevation_deg),
            timestamp_s=float(frame.timestamp),
            pose=pose,
            extra={k: d[k] for k in extra},
        )


@runtime_checkable
class Detector(Protocol):
    """The interface of every glass detector."""

    #: the registry name of the method
    name: str

    def detect(self, frame: Any, pose: np.ndarray | None = None) -> Detection: ...

    def detect_many(
        self, frames: Iterable[Any], poses: Sequence[np.ndarray | None] | None = None
    ) -> list[Detection]: ...

    def reset(self) -> None: ...


class CoreDetector:
    """A method of the compiled core behind the common interface, with its config: the Python
    module of a method that needs nothing beyond the core subclasses it with its ``name`` and
    ``Config`` (see ``glassrs.detect.dual_return``). Multi-frame state lives in the core detector."""

    name: str = ""
    Config: type[MethodConfig]

    def __init__(self, config: MethodConfig | dict[str, Any] | None = None, **overrides: Any) -> None:
        self.config = self.Config({**(dict(config) if config is not None else {}), **overrides})
        self._core = _core.Detector(self.name, dict(self.config))

    def detect(self, frame: Any, pose: np.ndarray | None = None) -> Detection:
        return Detection.from_core(frame, self._core.detect(frame, pose), pose)

    def detect_many(
        self, frames: Iterable[Any], poses: Sequence[np.ndarray | None] | None = None
    ) -> list[Detection]:
        fl = list(frames)
        ps = list(poses) if poses is not None else [None] * len(fl)
        return [self.detect(f, p) for f, p in zip(fl, ps, strict=True)]

    def reset(self) -> None:
        """Forget the state kept across frames."""
        self._core.reset()


def methods() -> dict[str, dict[str, Any]]:
    """The registry: method name → ``{"module", "summary", "defaults"}``."""
    return {m["name"]: m for m in _core.detect_methods()}


def _entry(method: str) -> dict[str, Any]:
    reg = methods()
    if method not in reg:
        raise InputError(f"method: expected one of {sorted(reg)}, got {method!r}")
    return reg[method]


def get(method: str, config: MethodConfig | dict[str, Any] | None = None, **overrides: Any) -> Detector:
    """The detector of the named method, with ``config`` and keyword overrides of its parameters."""
    module = importlib.import_module(f"{__name__}.{_entry(method)['module']}")
    det: Detector = module.Detector(config, **overrides)
    return det


class MethodConfig(dict[str, Any]):
    """Parameters of a method: the core's defaults with the given overrides (unknown names are an
    error). Values read as keys or attributes (``cfg.threshold_m``); ``sensor`` names the sensor
    model the values were calibrated for (informative, not a parameter)."""

    method: str = ""

    def __init__(self, values: dict[str, Any] | None = None, /, *, sensor: str = "VLP-16", **kw: Any):
        defaults = _entry(self.method)["defaults"]
        given = {**(values or {}), **kw}
        unknown = sorted(set(given) - set(defaults))
        if unknown:
            raise InputError(
                f"{self.method} config: expected keys among {sorted(defaults)}, got unknown {unknown}"
            )
        super().__init__({**defaults, **given})
        self.sensor = sensor

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None

    def replace(self, **kw: Any) -> Self:
        """A copy with some values changed."""
        return type(self)(dict(self), sensor=self.sensor, **kw)


def save_config(path: str | Path, config: MethodConfig, calibration: dict[str, Any] | None = None) -> None:
    """Write a method's config (and the calibration figures it came from) as JSON."""
    d: dict[str, Any] = {"method": config.method, "sensor": config.sensor, **config}
    if calibration is not None:
        d["calibration"] = {k: (float(v) if isinstance(v, float) else v) for k, v in calibration.items()}
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


def load_config(path: str | Path, method: str | None = None) -> MethodConfig:
    """Read a config written by :func:`save_config` (``.json``) or a flat ``.toml`` of the same keys.
    The file's ``method`` picks the method (``method`` checks it when given)."""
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
    name = d.pop("method", method or "ring")
    if method is not None and name != method:
        raise InputError(f"calibration config {p}: expected method {method!r}, got {name!r}")
    d.pop("calibration", None)
    sensor = str(d.pop("sensor", "VLP-16"))
    module = importlib.import_module(f"{__name__}.{_entry(name)['module']}")
    cfg: MethodConfig = module.Config(d, sensor=sensor)
    return cfg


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
    out: dict[str, np.ndarray] = {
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
        for k in _PER_POINT:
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
