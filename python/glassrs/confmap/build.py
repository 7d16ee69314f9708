"""Glass confidence maps: labelled samples from a capture, the map built scan by scan (batch or
online), its scores against a glass map, and simulated captures with their true maps."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _core
from ..errors import InputError
from ..maps import OccupancyMap
from .scans import Scans, nearest_scans, poses_2d

__all__ = [
    "Capture",
    "ConfidenceBuilder",
    "build_confidence",
    "extract_samples",
    "glass_classes",
    "score",
    "simulate_capture",
]


def glass_classes(map_: OccupancyMap, glass: OccupancyMap) -> npt.NDArray[np.int8]:
    """Per cell of ``map_``: 1 glass (occupied in both), 0 not glass (occupied in the map, free in
    the glass map), −1 neither known (free in the map, or unknown in the glass map)."""
    if glass.data.shape != map_.data.shape:
        raise InputError(f"glass map: expected shape {map_.data.shape} (as the map), got {glass.data.shape}")
    out = np.full(map_.data.shape, -1, np.int8)
    occ = map_.occupied
    out[occ & glass.free] = 0
    out[occ & glass.occupied] = 1
    return out


class ConfidenceBuilder:
    """The confidence map over ``map_``, built one scan at a time (``add``), e.g. online at the
    scanner's rate; ``glass_prob`` reads it at any time."""

    def __init__(
        self,
        map_: OccupancyMap,
        model: _core.ConfmapModel | None = None,
        *,
        tolerance_m: float = 0.05,
        max_range_m: float = 30.0,
        normal_radius: int = 3,
        fusion: str = "mean",
    ) -> None:
        self.map = map_
        self.model = model
        self.core = _core.ConfidenceMap(
            map_.occupied,
            map_.free,
            map_.resolution,
            map_.origin,
            tolerance_m=tolerance_m,
            max_range_m=max_range_m,
            normal_radius=normal_radius,
            fusion=fusion,
        )

    def add(
        self,
        ranges: npt.ArrayLike,
        intensities: npt.ArrayLike,
        angle_min: float,
        angle_increment: float,
        pose: npt.ArrayLike,
    ) -> int:
        """Integrate one scan (B,) or several (N, B) from pose(s) (x, y, yaw); returns the number of
        cell observations."""
        if self.model is None:
            raise InputError("model: a ConfidenceBuilder without a model can only extract samples")
        return self.core.integrate(
            self.model,
            np.asarray(ranges, np.float32),
            np.asarray(intensities, np.float32),
            float(angle_min),
            float(angle_increment),
            np.asarray(pose, np.float64).reshape(-1, 3),
        )

    def glass_prob(self) -> npt.NDArray[np.float32]:
        """float32 (H, W), row 0 at the origin, NaN where no scan observed the cell."""
        return self.core.glass_prob()

    def counts(self) -> npt.NDArray[np.uint32]:
        return self.core.counts()


def _paired(scans: Scans, pose_times: npt.ArrayLike, poses: npt.ArrayLike) -> tuple[Scans, np.ndarray]:
    """For each pose the nearest scan (the paper), with the poses as (N, 3)."""
    p = np.asarray(poses, np.float64)
    p2 = poses_2d(p) if p.ndim == 3 else p.reshape(-1, 3)
    k = nearest_scans(scans.timestamp_s, pose_times)
    return scans.subset(k), p2


def build_confidence(
    scans: Scans,
    pose_times: npt.ArrayLike,
    poses: npt.ArrayLike,
    map_: OccupancyMap,
    model: _core.ConfmapModel,
    **kw: Any,
) -> ConfidenceBuilder:
    """The map of the paper, in batch: per pose the nearest scan, integrated in time order."""
    if np.isnan(scans.intensities).all():
        raise InputError("scans: they carry no intensities, and the classifier needs them")
    s, p2 = _paired(scans, pose_times, poses)
    b = ConfidenceBuilder(map_, model, **kw)
    b.add(s.ranges, s.intensities, s.angle_min, s.angle_increment, p2)
    return b


def extract_samples(
    scans: Scans,
    pose_times: npt.ArrayLike,
    poses: npt.ArrayLike,
    map_: OccupancyMap,
    glass: OccupancyMap,
    **kw: Any,
) -> dict[str, np.ndarray]:
    """Labelled (I, θ, d) samples: every beam kept by the noise removal that is aimed at a cell of
    known class (glass or not, from the glass map). Returns ``intensity``, ``incidence_deg``,
    ``range_m`` float32, ``label`` uint8 (1 glass), ``scan``, ``beam``, ``cell`` int64."""
    s, p2 = _paired(scans, pose_times, poses)
    cls = glass_classes(map_, glass).ravel()
    b = ConfidenceBuilder(map_, None, **kw)
    h = b.core.beam_hits(s.ranges, s.intensities, s.angle_min, s.angle_increment, p2)
    c = cls[h["cell"]]
    keep = (c >= 0) & np.isfinite(h["incidence_deg"])
    out = {k: np.asarray(v)[keep] for k, v in h.items()}
    out["label"] = c[keep].astype(np.uint8)
    return out


@dataclass
class Scores:
    """Grid-level scores at p > 0.5 over the cells the map observed."""

    glass_right: float
    nonglass_right: float
    glass_cells: int
    nonglass_cells: int
    glass_observed: float
    nonglass_observed: float
    histogram: npt.NDArray[np.int64]

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["histogram"] = self.histogram.tolist()
        return d


def score(prob: npt.ArrayLike, classes: npt.ArrayLike, *, bins: int = 10) -> Scores:
    """Share of glass cells with p > 0.5 and of non-glass cells with p ≤ 0.5, among the observed
    cells of each class (and the observed shares); ``histogram`` counts the glass-cell
    probabilities in ``bins`` equal bins of [0, 1]."""
    p = np.asarray(prob, np.float64)
    c = np.asarray(classes)
    seen = np.isfinite(p)
    g, n = seen & (c == 1), seen & (c == 0)
    return Scores(
        glass_right=float((p[g] > 0.5).mean()) if g.any() else float("nan"),
        nonglass_right=float((p[n] <= 0.5).mean()) if n.any() else float("nan"),
        glass_cells=int(g.sum()),
        nonglass_cells=int(n.sum()),
        glass_observed=float(g.sum() / max(1, (c == 1).sum())),
        nonglass_observed=float(n.sum() / max(1, (c == 0).sum())),
        histogram=np.histogram(p[g], bins=bins, range=(0.0, 1.0))[0].astype(np.int64),
    )


@dataclass
class Capture:
    """A simulated 2-D capture: the scans, the poses (times, (N, 4, 4)), the true map (every
    object occupied) and the true glass map (glass-only cells occupied, cells of glass and another
    object unknown, other cells free)."""

    scans: Scans
    pose_times: npt.NDArray[np.float64]
    poses: npt.NDArray[np.float64]
    map: OccupancyMap
    glass: OccupancyMap

    def save(self, out: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``scans.npz``, ``poses.tum``, ``map.yaml``/pgm, ``glass.yaml``/pgm into ``out``."""
        from ..trajectory import write_tum

        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        self.scans.save(d / "scans.npz")
        write_tum(d / "poses.tum", self.pose_times, self.poses)
        return {
            "scans": d / "scans.npz",
            "poses": d / "poses.tum",
            "map": self.map.save(d / "map.yaml"),
            "glass": self.glass.save(d / "glass.yaml"),
        }


def simulate_capture(
    scene: str | Any = "glass_corridor",
    *,
    seed: int = 0,
    rate_hz: float = 40.0,
    every: int = 1,
    resolution: float = 0.05,
    physics: dict[str, Any] | None = None,
    margin: float = 0.5,
) -> Capture:
    """Drive the simulator's UTM-30LX along the scene's path (``rate_hz`` scans a second, every
    ``every``-th kept) and rasterise the scene's slice at the scanner's height into the true map
    and glass map, over the extent of the beams' end points."""
    from .. import sim

    sc = sim.scene(scene) if isinstance(scene, str) else scene
    # the scene's whole path: its length over its speed, at rate_hz
    spec = sc.to_json()
    path = json.loads(spec).get("path")
    n = 1
    if path:
        start = np.array(sc.default_trajectory(1)[1][0][:3, 3])
        end = np.array([float(v) for v in path["to"]])
        n = max(1, int(np.linalg.norm(end - start) / float(path["speed_mps"]) * rate_hz))
    ts, poses = sc.default_trajectory(n, rate_hz=rate_hz)
    ts, poses = ts[::every], poses[::every]
    frames, truth = sc.simulate("UTM-30LX", poses=poses, timestamps=ts, seed=seed, physics=physics)
    scans = Scans.from_frames(frames)
    p2 = poses_2d(truth.poses)
    ang = scans.angles
    th = p2[:, 2:3] + ang[None, :]
    ex = p2[:, :1] + scans.ranges * np.cos(th)
    ey = p2[:, 1:2] + scans.ranges * np.sin(th)
    xs = np.concatenate([ex[np.isfinite(ex)], p2[:, 0]])
    ys = np.concatenate([ey[np.isfinite(ey)], p2[:, 1]])
    x0 = np.floor((xs.min() - margin) / resolution) * resolution
    y0 = np.floor((ys.min() - margin) / resolution) * resolution
    w = int(np.ceil((xs.max() + margin - x0) / resolution))
    h = int(np.ceil((ys.max() + margin - y0) / resolution))
    z = float(np.median(truth.poses[:, 2, 3]))
    cls = _core.scene_true_map(spec, z, resolution, (float(x0), float(y0)), w, h)
    occ = np.where(cls > 0, 100, 0).astype(np.int8)
    glass = np.select([cls == 2, cls == 3], [100, -1], 0).astype(np.int8)
    origin = (float(x0), float(y0), 0.0)
    return Capture(
        scans,
        np.asarray(truth.timestamp_s, np.float64),
        np.asarray(truth.poses, np.float64),
        OccupancyMap(occ, resolution, origin),
        OccupancyMap(glass, resolution, origin),
    )
