"""The glass-aware simulator: scenes, LiDAR frames with per-point ground truth, trajectories.

Everything is computed in the compiled core (``glassrs._core``); this module gives it a Python
shape::

    import glassrs.sim as sim
    frames, truth = sim.scene("office_glass_wall").simulate("VLP-16", frames=3, seed=1)
    truth.labels.shape  # (3, 16, 1808): glassrs.Label ids per point

See ``docs/sim.md`` for the scene file format and the physics parameters.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import Frame
from ._npz import read_npz, real_array
from .errors import FormatError, InputError
from .trajectory import read_tum, write_tum

__all__ = [
    "DepthImage",
    "Scene",
    "SceneBuilder",
    "Truth",
    "default_depth_camera",
    "default_physics",
    "default_sensor",
    "Family",
    "family",
    "family_names",
    "flanked_families",
    "list_scenes",
    "load_scene",
    "random_scene",
    "read_tum",
    "scene",
    "write_tum",
]

SENSORS = ("VLP-16", "RS-16", "UTM-30LX")

_TRUTH_ARRAYS = (
    "labels",
    "range_m",
    "glass_range_m",
    "true_range_m",
    "pane_id",
    "azimuth_deg",
    "elevation_deg",
    "timestamp_s",
    "poses",
)


def list_scenes() -> list[str]:
    """Names of the built-in scenes."""
    return list(_core.sim_builtin_scenes())


def default_physics() -> dict[str, Any]:
    """Default glass/metal physics parameters (pass overrides as ``physics={...}``)."""
    return dict(_core.sim_default_physics())


def default_sensor(sensor: str = "VLP-16") -> dict[str, Any]:
    """Default receiver parameters of a sensor (pass overrides as ``sensor_params={...}``)."""
    return dict(_core.sim_default_sensor(sensor))


def default_depth_camera(camera: str = "640x480") -> dict[str, Any]:
    """Default depth-camera parameters of a preset ("640x480" or "1280x720")."""
    return dict(_core.sim_default_depth_camera(camera))


@dataclass
class DepthImage:
    """A simulated depth image and its truth, all (H, W): ``depth_m`` measured (0 = hole),
    ``true_depth_m`` of the first surface (glass included), ``background_depth_m`` of the first
    non-glass surface, ``glass_mask`` 1 where the ray meets glass first."""

    depth_m: npt.NDArray[np.float32]
    true_depth_m: npt.NDArray[np.float32]
    background_depth_m: npt.NDArray[np.float32]
    glass_mask: npt.NDArray[np.uint8]


@dataclass
class Truth:
    """Ground truth of a simulated run. Per-point arrays are (frames, rings, columns) for the
    primary return layer; in dual-return mode ``labels_second`` / ``range_second_m`` describe
    layer 1."""

    labels: npt.NDArray[np.uint8]
    range_m: npt.NDArray[np.float32]
    glass_range_m: npt.NDArray[np.float32]
    true_range_m: npt.NDArray[np.float32]
    pane_id: npt.NDArray[np.int16]
    azimuth_deg: npt.NDArray[np.float32]
    elevation_deg: npt.NDArray[np.float32]
    timestamp_s: npt.NDArray[np.float64]
    poses: npt.NDArray[np.float64]
    sensor: str = "VLP-16"
    return_mode: str = "strongest"
    seed: int = 0
    scene: str = ""
    labels_second: npt.NDArray[np.uint8] | None = None
    range_second_m: npt.NDArray[np.float32] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def _from_core(cls, d: dict[str, Any], scene: str) -> Truth:
        return cls(
            **{k: d[k] for k in _TRUTH_ARRAYS},
            sensor=str(d["sensor"]),
            return_mode=str(d["return_mode"]),
            seed=int(d["seed"]),
            scene=scene,
            labels_second=d.get("labels_second"),
            range_second_m=d.get("range_second_m"),
        )

    @property
    def frames(self) -> int:
        return int(self.labels.shape[0])

    def trajectory_tum(self) -> npt.NDArray[np.float64]:
        """The trajectory as (N, 8) rows ``t tx ty tz qx qy qz qw``."""
        rows = []
        for t, m in zip(self.timestamp_s, self.poses, strict=True):
            rows.append([t, *m[:3, 3], *_quat_xyzw(m[:3, :3])])
        return np.asarray(rows, dtype=np.float64).reshape(-1, 8)

    def save_npz(self, path: str | os.PathLike[str]) -> None:
        """Write the truth as an ``.npz``: the arrays above plus ``trajectory_tum`` (N, 8) and
        the metadata (sensor, return_mode, seed, scene) as 0-d string/int arrays."""
        arrays: dict[str, Any] = {k: getattr(self, k) for k in _TRUTH_ARRAYS}
        arrays["trajectory_tum"] = self.trajectory_tum()
        if self.labels_second is not None and self.range_second_m is not None:
            arrays["labels_second"] = self.labels_second
            arrays["range_second_m"] = self.range_second_m
        arrays["sensor"] = np.asarray(self.sensor)
        arrays["return_mode"] = np.asarray(self.return_mode)
        arrays["seed"] = np.asarray(self.seed, dtype=np.uint64)
        arrays["scene"] = np.asarray(self.scene)
        np.savez_compressed(path, **arrays)

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> Truth:
        """Read a truth file written by :meth:`save_npz`."""
        p = Path(path)
        z = read_npz(p, "glassrs truth file")
        missing = [k for k in _TRUTH_ARRAYS if k not in z]
        if missing:
            raise FormatError(f"{path}: not a glassrs truth file (missing {', '.join(missing)})")
        arrays = {k: real_array(z, k, p) for k in _TRUTH_ARRAYS}
        shape = arrays["labels"].shape
        if len(shape) != 3:
            raise FormatError(f"{p}: labels: expected (frames, rings, columns), got shape {shape}")
        f, r, c = shape
        want = {k: shape for k in ("range_m", "glass_range_m", "true_range_m", "pane_id")}
        want.update(azimuth_deg=(f, c), elevation_deg=(r,), timestamp_s=(f,), poses=(f, 4, 4))
        for k in ("labels_second", "range_second_m"):
            if k in z:
                arrays[k] = real_array(z, k, p)
                want[k] = shape
        for k, s in want.items():
            if arrays[k].shape != s:
                raise FormatError(f"{p}: {k}: expected shape {s} (as labels {shape}), got {arrays[k].shape}")

        def text(k: str) -> str:
            v = z.get(k)
            if v is None:
                return ""
            if v.dtype.kind != "U" or v.size != 1:
                raise FormatError(f"{p}: {k}: expected a string, got dtype {v.dtype} shape {v.shape}")
            return str(v.reshape(-1)[0])

        seed = z.get("seed")
        if seed is not None and (seed.dtype.kind not in "iu" or seed.size != 1 or seed.reshape(-1)[0] < 0):
            raise FormatError(f"{p}: seed: expected one non-negative integer, got {seed!r}")
        return cls(
            **{k: arrays[k] for k in _TRUTH_ARRAYS},
            sensor=text("sensor"),
            return_mode=text("return_mode"),
            seed=0 if seed is None else int(seed.reshape(-1)[0]),
            scene=text("scene"),
            labels_second=arrays.get("labels_second"),
            range_second_m=arrays.get("range_second_m"),
        )


def _quat_xyzw(r: npt.NDArray[np.float64]) -> list[float]:
    # Shepperd's method; r is orthonormal (checked by the core when poses go in)
    t = np.trace(r)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0, 0.0, 0.0, (r[k, j] - r[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
    return [float(v) for v in q]


class Scene:
    """A simulator scene. Get one with :func:`scene`, :func:`load_scene`, :func:`random_scene`
    or :meth:`SceneBuilder.build`."""

    def __init__(self, core: _core.SimScene):
        self._core = core

    @property
    def name(self) -> str:
        return self._core.name

    @property
    def pane_count(self) -> int:
        """Number of glass panes (pane ids 0 … pane_count − 1)."""
        return self._core.pane_count

    def to_toml(self) -> str:
        return self._core.to_toml()

    def to_json(self) -> str:
        return self._core.to_json()

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the scene as TOML (or JSON for a ``.json`` path)."""
        p = Path(path)
        p.write_text(self.to_json() if p.suffix.lower() == ".json" else self.to_toml())

    def default_trajectory(
        self, frames: int, rate_hz: float = 10.0, t0: float = 0.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(timestamps (N,), poses (N, 4, 4)) along the scene's path, or at its sensor mount."""
        return self._core.default_trajectory(int(frames), rate_hz, t0)

    def simulate(
        self,
        sensor: str = "VLP-16",
        poses: npt.ArrayLike | None = None,
        frames: int | None = None,
        seed: int = 0,
        *,
        timestamps: npt.ArrayLike | None = None,
        return_mode: str = "strongest",
        physics: dict[str, Any] | None = None,
        sensor_params: dict[str, Any] | None = None,
    ) -> tuple[list[Frame], Truth]:
        """Simulate LiDAR frames with ground truth.

        ``poses``: None (the scene's default trajectory, ``frames`` long, default 1), an
        (N, 4, 4) array of sensor → world matrices, (N, 7) rows ``tx ty tz qx qy qz qw`` or
        (N, 8) TUM rows ``t tx ty tz qx qy qz qw`` (their times become the timestamps).
        ``sensor``: "VLP-16", "RS-16" or "UTM-30LX" (a 2-D scanner: one-ring frames).
        ``timestamps`` (N,) default to i / the rotation rate. ``return_mode``: "strongest", "last" or "dual".
        The same ``seed`` gives the same frames, whatever the thread count.
        """
        if poses is None:
            n = 1 if frames is None else int(frames)
            if n < 0:
                raise InputError(f"frames: expected ≥ 0, got {frames}")
            ts, pz = self.default_trajectory(n)
            if timestamps is None:
                timestamps = ts
            poses = pz
        else:
            poses = np.asarray(poses, dtype=np.float64)
            if poses.ndim == 2 and poses.shape[1] == 8:  # TUM rows t tx ty tz qx qy qz qw
                if timestamps is None:
                    timestamps = poses[:, 0].copy()
                poses = poses[:, 1:]
            if frames is not None and poses.ndim >= 1 and int(frames) != poses.shape[0]:
                raise InputError(
                    f"frames: expected {poses.shape[0]} (the number of poses) or None, got {frames}"
                )
        if seed < 0 or seed >= 2**64:
            raise InputError(f"seed: expected an integer in [0, 2**64), got {seed}")
        fr, d = self._core.simulate_lidar(
            poses,
            sensor=sensor,
            timestamps=timestamps,
            seed=int(seed),
            return_mode=return_mode,
            physics=physics,
            sensor_params=sensor_params,
        )
        return list(fr), Truth._from_core(d, self.name)

    def simulate_depth(
        self,
        pose: npt.ArrayLike,
        camera: str = "640x480",
        seed: int = 0,
        *,
        camera_params: dict[str, Any] | None = None,
        frame: int = 0,
    ) -> DepthImage:
        """Render a D435-like depth image from ``pose`` ((4, 4) camera → world, ROS axes with x
        along the optical axis, or (7,) ``tx ty tz qx qy qz qw``)."""
        d = self._core.simulate_depth(
            pose, camera=camera, camera_params=camera_params, seed=int(seed), frame=int(frame)
        )
        return DepthImage(**d)

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, panes={self.pane_count})"


def scene(name: str | os.PathLike[str]) -> Scene:
    """A built-in scene by name (:func:`list_scenes`), or a scene file (.toml / .json)."""
    s = os.fspath(name)
    if s in list_scenes():
        return Scene(_core.SimScene.builtin(s))
    if s.endswith((".toml", ".json")) or os.sep in s or Path(s).exists():
        return load_scene(s)
    return Scene(_core.SimScene.builtin(s))  # raises InputError listing the names


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene file (TOML, or JSON for ``.json``)."""
    return Scene(_core.SimScene.load(Path(path)))


def random_scene(
    seed: int,
    objects: int = 20,
    glass_fraction: float = 0.3,
    room_min_m: float = 8.0,
    room_max_m: float = 25.0,
) -> Scene:
    """A random room with furniture, pillars and glass panes; the same for the same seed."""
    return Scene(_core.SimScene.random(seed, objects, glass_fraction, room_min_m, room_max_m))


def _xy(v: Sequence[float], what: str, n: int) -> list[float]:
    vals = [float(x) for x in v]
    if len(vals) != n:
        raise InputError(f"{what}: expected {n} numbers, got {len(vals)}")
    return vals


class SceneBuilder:
    """Build a scene in code; every method returns the builder. Values are checked by the core
    when :meth:`build` runs (errors name the object and the field)."""

    def __init__(self, name: str = "scene"):
        self._spec: dict[str, Any] = {"name": name, "object": []}

    def sensor(self, position: Sequence[float], yaw_deg: float = 0.0) -> SceneBuilder:
        """Default sensor mount (x, y, z) and heading."""
        self._spec["sensor"] = {"position": _xy(position, "position", 3), "yaw_deg": float(yaw_deg)}
        return self

    def path(self, to: Sequence[float], speed_mps: float) -> SceneBuilder:
        """Default trajectory: a straight line from the mount to ``to`` at ``speed_mps``."""
        self._spec["path"] = {"to": _xy(to, "to", 3), "speed_mps": float(speed_mps)}
        return self

    def _add(self, kind: str, **kw: Any) -> SceneBuilder:
        self._spec["object"].append({"kind": kind, **{k: v for k, v in kw.items() if v is not None}})
        return self

    def box(
        self,
        center: Sequence[float],
        size: Sequence[float],
        yaw_deg: float = 0.0,
        material: str = "opaque",
        reflectivity: float = 0.5,
    ) -> SceneBuilder:
        return self._add(
            "box",
            center=_xy(center, "center", 3),
            size=_xy(size, "size", 3),
            yaw_deg=yaw_deg,
            material=material,
            reflectivity=reflectivity,
        )

    def wall(
        self,
        start: Sequence[float],
        end: Sequence[float],
        height: float,
        thickness: float = 0.1,
        base: float = 0.0,
        material: str = "opaque",
        reflectivity: float = 0.5,
    ) -> SceneBuilder:
        return self._add(
            "wall",
            to=_xy(end, "end", 2),
            height=height,
            thickness=thickness,
            base=base,
            material=material,
            reflectivity=reflectivity,
            **{"from": _xy(start, "start", 2)},
        )

    def cylinder(
        self,
        center: Sequence[float],
        radius: float,
        height: float,
        base: float = 0.0,
        material: str = "metal",
        reflectivity: float = 0.3,
    ) -> SceneBuilder:
        return self._add(
            "cylinder",
            center=_xy(center, "center", 2),
            radius=radius,
            height=height,
            base=base,
            material=material,
            reflectivity=reflectivity,
        )

    def pane(
        self,
        start: Sequence[float],
        end: Sequence[float],
        height: float,
        base: float = 0.0,
        thickness: float = 0.006,
        glazing: int = 1,
        gap: float = 0.016,
        frame: float | None = None,
        frame_depth: float = 0.06,
        frame_reflectivity: float = 0.3,
    ) -> SceneBuilder:
        """A flat glass pane; ``glazing=2`` for double glazing, ``frame`` = metal bar width."""
        return self._add(
            "pane",
            to=_xy(end, "end", 2),
            height=height,
            base=base,
            thickness=thickness,
            glazing=glazing,
            gap=gap,
            frame=frame,
            frame_depth=frame_depth,
            frame_reflectivity=frame_reflectivity,
            **{"from": _xy(start, "start", 2)},
        )

    def curved_pane(
        self,
        center: Sequence[float],
        radius: float,
        start_deg: float,
        end_deg: float,
        height: float,
        base: float = 0.0,
        thickness: float = 0.006,
        segments: int = 24,
    ) -> SceneBuilder:
        """A curved frameless sheet: an arc of a vertical cylinder."""
        return self._add(
            "curved_pane",
            center=_xy(center, "center", 2),
            radius=radius,
            start_deg=start_deg,
            end_deg=end_deg,
            height=height,
            base=base,
            thickness=thickness,
            segments=segments,
        )

    def room(
        self, lo: Sequence[float], hi: Sequence[float], height: float, reflectivity: float = 0.6
    ) -> SceneBuilder:
        """Floor, ceiling and four walls around the rectangle ``lo``–``hi`` (x, y)."""
        (x0, y0), (x1, y1) = _xy(lo, "lo", 2), _xy(hi, "hi", 2)
        cx, cy, sx, sy = 0.5 * (x0 + x1), 0.5 * (y0 + y1), abs(x1 - x0) + 1.0, abs(y1 - y0) + 1.0
        self.box([cx, cy, -0.05], [sx, sy, 0.1], reflectivity=0.3)
        self.box([cx, cy, height + 0.05], [sx, sy, 0.1], reflectivity=0.7)
        for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
            self.wall(a, b, height, reflectivity=reflectivity)
        return self

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(self._spec))

    def build(self) -> Scene:
        _check_finite(self._spec, "")
        return Scene(_core.SimScene.from_json(json.dumps(self._spec, allow_nan=False)))


def _check_finite(v: Any, path: str) -> None:
    # JSON has no NaN / Inf: name the field here rather than fail on the text
    if isinstance(v, float) and not np.isfinite(v):
        raise InputError(f"{path.lstrip('.')}: expected a finite number, got {v}")
    if isinstance(v, dict):
        for k, x in v.items():
            _check_finite(x, f"{path}.{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_finite(x, f"{path}[{i}]")


# ---- scene families: parametric buildings for judging detectors (docs/eval.md) ----


def family_names() -> list[str]:
    """Names of the scene families (see docs/eval.md for what each one draws)."""
    return list(_core.sim_family_names()[0])


def flanked_families() -> list[str]:
    """The families whose glass is flanked by opaque surfaces along the scan line."""
    return list(_core.sim_family_names()[1])


@dataclass
class Family:
    """One building of a scene family, drawn by seed: the scene, the walk of the sensor through it,
    its mounting and the glass physics and receiver values of this draw."""

    name: str
    seed: int
    scene: Scene
    #: glass / metal physics of this draw (a ``physics=`` dict for :meth:`Scene.simulate`)
    physics: dict[str, Any]
    #: receiver values of this draw (range noise, jitter, detection threshold)
    sensor_params: dict[str, Any]
    #: ``height_m``, ``pitch_deg``, ``roll_deg``, ``speed_mps``
    mounting: dict[str, float]
    #: (K, 2) floor waypoints of the walk, walked back and forth
    waypoints: npt.NDArray[np.float64]
    flanked: bool
    path_length_m: float

    def trajectory(
        self, frames: int, rate_hz: float = 10.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(timestamps (N,), poses (N, 4, 4) sensor → world) of ``frames`` frames at ``rate_hz``."""
        if int(frames) < 0:
            raise InputError(f"frames: expected ≥ 0, got {frames}")
        return _core.sim_family_trajectory(self.name, self.seed, int(frames), float(rate_hz))

    def simulate(
        self, sensor: str = "VLP-16", frames: int = 40, return_mode: str = "strongest"
    ) -> tuple[list[Frame], Truth]:
        """Simulate ``frames`` frames along the walk with this draw's physics (seeded by the
        family's seed)."""
        ts, poses = self.trajectory(frames)
        return self.scene.simulate(
            sensor,
            poses,
            seed=self.seed,
            timestamps=ts,
            return_mode=return_mode,
            physics=self.physics,
            sensor_params=self.sensor_params,
        )


def family(name: str, seed: int) -> Family:
    """The building of family ``name`` (:func:`family_names`) drawn with ``seed``. Seeds 0–99 are
    for tuning, seeds ≥ 1000 for reporting."""
    if not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise InputError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
    d = _core.sim_family(str(name), int(seed))
    return Family(
        name=str(d["family"]),
        seed=int(d["seed"]),
        scene=Scene(d["scene"]),
        physics=dict(d["physics"]),
        sensor_params=dict(d["sensor_params"]),
        mounting={k: float(v) for k, v in d["mounting"].items()},
        waypoints=np.asarray(d["waypoints"], np.float64),
        flanked=bool(d["flanked"]),
        path_length_m=float(d["path_length_m"]),
    )
