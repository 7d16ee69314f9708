"""The map-repair judge: the camera path (depth repair → map supplementation → coverage) scored on
the scene families, as Zhang et al. 2024 score it in their Table 3, against the simulator's truth.

Protocol, per (family, seed) (docs/coverage.md has it with the figures):

1. draw the building (:func:`glassrs.sim.family`); the robot stops every ``step_m`` along the
   family's walk, then explores what it can reach: stops on a lattice of ``explore_m`` over the
   truly reachable space; at each stop it turns on the spot, looking in ``headings`` directions;
2. **the LiDAR map**: a 2-D laser scanner (the simulator's UTM-30LX, with this draw's glass physics)
   at the family's mounting height scans at every stop and heading; a 5 cm log-odds grid of the
   scans becomes a map_server map (occupied p > 0.65, free p < 0.25, else unknown);
3. **the camera**: a D435-like depth camera at the same height takes one image per stop and heading;
   each is repaired inside its glass mask (:func:`glassrs.depth.repair`), reduced to a planar scan
   and merged into the LiDAR map (:func:`glassrs.depth.supplement`), with the defaults of
   ``glassrs mapfix``. The masks are the simulator's true masks: the segmentation is judged apart;
4. **the truth** (:func:`true_map`): occupied where an object meets the robot's heights (the
   camera's band, 0.05–2.0 m) or no floor is under the cell (a void), on the map's grid;
5. a coverage path (:func:`glassrs.coverage.plan`, robot radius 0.2 m, from the walk's start) on
   the LiDAR map and on the supplemented map, each scored against the truth
   (:func:`glassrs.coverage.evaluate`), with the share of the true glass cells the map has occupied.

::

    from glassrs.mapfix_eval import evaluate
    report = evaluate(["glass_door", "side_panels"], range(1000, 1020))
    print(report.table())
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from . import coverage as _coverage
from . import depth as _depth
from . import sim as _sim
from .errors import InputError
from .eval import (
    REPORTING_SEEDS,
    _check_families,
    _init_worker,
    _no_nan,
    _seed_text,
    parse_seeds,
    text_table,
)
from .maps import OccupancyMap, grid_from_frames

__all__ = [
    "MapfixReport",
    "MapfixResult",
    "Protocol",
    "evaluate",
    "explore_stops",
    "run_scene",
    "stops",
    "true_map",
]


@dataclass(frozen=True)
class Protocol:
    """The settings of the judge (the defaults are the published protocol)."""

    #: distance between the stops along the walk, m
    step_m: float = 0.5
    #: headings the robot looks in at each stop, evenly spread over the full turn
    headings: int = 8
    #: spacing of the lattice of stops over the truly reachable space (0: the walk only), m
    explore_m: float = 3.0
    #: a lattice stop keeps this much from true obstacles, m
    explore_clearance_m: float = 0.4
    #: map cell size, m
    resolution: float = 0.05
    #: map_server thresholds of the LiDAR map (nav2's defaults)
    occupied_thresh: float = 0.65
    free_thresh: float = 0.25
    #: the 2-D scanner's range used for mapping, m
    lidar_max_range: float = 30.0
    #: ``glassrs mapfix``'s defaults: height band of the planar scan (also the robot's body, whose
    #: obstacles the truth holds), camera range, ε and ρ of Eq. 6
    z_band: tuple[float, float] = (0.05, 2.0)
    camera_max_range: float = 4.0
    epsilon: float = 0.1
    rho: float = 0.5
    #: the coverage planner's robot radius, m
    robot_radius: float = 0.2

    def check(self) -> None:
        if not (np.isfinite(self.step_m) and self.step_m > 0):
            raise InputError(f"step_m: expected a finite value > 0 m, got {self.step_m}")
        if int(self.headings) < 1:
            raise InputError(f"headings: expected ≥ 1, got {self.headings}")
        if not (np.isfinite(self.explore_m) and self.explore_m >= 0):
            raise InputError(
                f"explore_m: expected a finite value ≥ 0 m (0: the walk only), got {self.explore_m}"
            )
        if not (np.isfinite(self.explore_clearance_m) and self.explore_clearance_m >= 0):
            raise InputError(
                f"explore_clearance_m: expected a finite value ≥ 0 m, got {self.explore_clearance_m}"
            )


#: the metrics of one map, in the table's order: (key, column, format)
_METRICS = (
    ("WCR", "WCR %", "{:.2f}"),
    ("ok", "WCR ≤ 1 %", "{}"),
    ("CP", "CP +", "{}"),
    ("glass_cells", "glass cells %", "{:.1f}"),
    ("coverage", "coverage %", "{:.1f}"),
    ("CPL", "CPL m", "{:.0f}"),
    ("OPN", "OPN", "{:.0f}"),
    ("GOR", "GOR %", "{:.1f}"),
)


@dataclass
class MapfixResult:
    """One scene: the metrics of the coverage path on the LiDAR map (``before``) and on the
    supplemented map (``after``), the supplement's counts, or the error it raised."""

    family: str
    seed: int
    before: dict[str, Any] = field(default_factory=dict)
    after: dict[str, Any] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    images: int = 0
    stops: int = 0
    #: % of the true glass cells within the camera's range of a stop (line of sight not asked)
    glass_in_range: float = float("nan")
    seconds: float = 0.0
    error: str | None = None
    traceback: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "seed": self.seed,
            "before": self.before,
            "after": self.after,
            "counts": self.counts,
            "images": self.images,
            "stops": self.stops,
            "glass_in_range": self.glass_in_range,
            "seconds": self.seconds,
            "error": self.error,
            "traceback": self.traceback,
        }


def _pose(x: float, y: float, z: float, yaw: float) -> npt.NDArray[np.float64]:
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    t[:3, 3] = (x, y, z)
    return t


def stops(waypoints: npt.ArrayLike, step_m: float) -> npt.NDArray[np.float64]:
    """(K, 2) points along the polyline ``waypoints``, its corners included, at most ``step_m``
    apart."""
    wp = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    out = [wp[0]]
    for a, b in zip(wp[:-1], wp[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step_m)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


def true_map(
    scene: Any,
    band: tuple[float, float],
    resolution: float,
    origin: tuple[float, float],
    width: int,
    height: int,
) -> tuple[OccupancyMap, npt.NDArray[np.bool_]]:
    """The true map on a grid: a cell is occupied where an object meets the heights ``band`` (the
    robot's body, from just above the floor to its top) or where no floor is under it (a void: the
    robot would fall); and the mask of the cells where glass meets the band."""
    spec = scene.to_json()
    lo, hi = float(band[0]), float(band[1])
    cls = np.asarray(_core.scene_true_map(spec, lo, resolution, origin, width, height, z_max=hi))
    floor = np.asarray(_core.scene_true_map(spec, -0.01, resolution, origin, width, height))
    occ = (cls.reshape(height, width) > 0) | (floor.reshape(height, width) == 0)
    m = OccupancyMap(np.where(occ, 100, 0).astype(np.int8), resolution, (origin[0], origin[1], 0.0))
    c = cls.reshape(height, width)
    return m, (c == 2) | (c == 3)


def explore_stops(
    truth: OccupancyMap, start: tuple[float, float], spacing: float, clearance: float
) -> npt.NDArray[np.float64]:
    """(K, 2) stops on a square lattice of ``spacing`` (aligned with the map's origin) that lie in
    the space reachable from ``start`` with ``clearance`` from every true obstacle (none when
    ``spacing`` is 0)."""
    if spacing <= 0:
        return np.zeros((0, 2))
    ok = _coverage.reachable(truth, start, robot_radius=clearance)
    res = truth.resolution
    step = max(1, int(round(spacing / res)))
    i, j = np.mgrid[step // 2 : ok.shape[0] : step, step // 2 : ok.shape[1] : step]
    keep = ok[i, j]
    x = truth.origin[0] + (j[keep] + 0.5) * res
    y = truth.origin[1] + (i[keep] + 0.5) * res
    return np.stack([x, y], 1).astype(np.float64)


def _map_of(grid: Any, p: Protocol) -> OccupancyMap:
    prob = grid.probability()
    cells = np.where(prob > p.occupied_thresh, 100, np.where(prob < p.free_thresh, 0, -1)).astype(np.int8)
    return OccupancyMap(cells, p.resolution, (float(grid.origin[0]), float(grid.origin[1]), 0.0))


def _glass_cells(m: OccupancyMap, glass: npt.NDArray[np.bool_]) -> float:
    """% of the true glass cells with an occupied cell of ``m`` within one cell (NaN: no glass)."""
    if not glass.any():
        return float("nan")
    occ = m.occupied
    near = occ.copy()
    near[1:] |= occ[:-1]
    near[:-1] |= occ[1:]
    wide = near.copy()
    wide[:, 1:] |= near[:, :-1]
    wide[:, :-1] |= near[:, 1:]
    return 100.0 * float(wide[glass].mean())


def _in_range(m: OccupancyMap, glass: npt.NDArray[np.bool_], at: npt.NDArray[np.float64], r: float) -> float:
    """% of the true glass cells whose centre lies within ``r`` of a stop (NaN: no glass)."""
    if not glass.any():
        return float("nan")
    i, j = np.nonzero(glass)
    x = m.origin[0] + (j + 0.5) * m.resolution
    y = m.origin[1] + (i + 0.5) * m.resolution
    d2 = np.full(len(i), np.inf)
    for sx, sy in at:
        d2 = np.minimum(d2, (x - sx) ** 2 + (y - sy) ** 2)
    return 100.0 * float((d2 <= r * r).mean())


def run_scene(family: str, seed: int, protocol: Protocol | None = None) -> MapfixResult:
    """The protocol on one (family, seed); an exception is caught and reported in the result."""
    p = protocol or Protocol()
    res = MapfixResult(family, int(seed))
    t0 = time.perf_counter()
    try:
        fam = _sim.family(family, int(seed))
        h = float(fam.mounting["height_m"])
        yaws = 2.0 * np.pi * np.arange(int(p.headings)) / int(p.headings)

        def turns(at: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            return np.array([_pose(x, y, h, a) for x, y in at for a in yaws]).reshape(-1, 4, 4)

        # the walk's scans set the map's extent, on which the truth is drawn
        walk_at = stops(fam.waypoints, p.step_m)
        walk = turns(walk_at)
        walk_scans, _ = fam.scene.simulate("UTM-30LX", poses=walk, seed=int(seed), physics=fam.physics)
        g = grid_from_frames(walk_scans, list(walk), resolution=p.resolution, max_range=p.lidar_max_range)
        origin = (float(g.origin[0]), float(g.origin[1]))
        H, W = g.shape
        truth, glass = true_map(fam.scene, p.z_band, p.resolution, origin, W, H)
        start = (float(fam.waypoints[0][0]), float(fam.waypoints[0][1]))
        # the robot explores what it can reach: stops on a lattice over the truly reachable space,
        # whose scans go into the same grid
        extra = explore_stops(truth, start, p.explore_m, p.explore_clearance_m)
        more = turns(extra)
        poses = np.concatenate([walk, more]) if len(more) else walk
        if len(more):
            s2, _ = fam.scene.simulate("UTM-30LX", poses=more, seed=int(seed) + 1, physics=fam.physics)
            for f, pose in zip(s2, more, strict=True):
                g.integrate(f.x, f.y, f.z, pose, z_min=-1e9, z_max=1e9, max_range=p.lidar_max_range)
        lidar = _map_of(g, p)
        at = np.concatenate([walk_at, extra.reshape(-1, 2)])
        res.stops = len(at)
        res.glass_in_range = _in_range(truth, glass, at, p.camera_max_range)
        # the camera: repair inside the true masks, planar scans, Eq. 6
        cam = _depth.CameraModel.from_sim(_sim.default_depth_camera())
        planar = []
        for k, pose in enumerate(poses):
            img = fam.scene.simulate_depth(pose, seed=int(seed), frame=k)
            fixed_depth = _depth.repair(img.depth_m, img.glass_mask)
            planar.append(
                _depth.to_scan(
                    fixed_depth, cam, pose, z_min=p.z_band[0], z_max=p.z_band[1], range_max=p.camera_max_range
                )
            )
        fixed, counts = _depth.supplement(
            lidar, planar, epsilon=p.epsilon, rho=p.rho, max_range=p.camera_max_range
        )
        res.images, res.counts = len(planar), dict(counts)
        for m, out in ((lidar, res.before), (fixed, res.after)):
            path = _coverage.plan(m, robot_radius=p.robot_radius, start=start)
            e = _coverage.evaluate(path, m, truth, robot_radius=p.robot_radius)
            out.update({k: e[k] for k in ("GOR", "OPN", "CPL", "WCR", "CP", "coverage")})
            out["glass_cells"] = _glass_cells(m, glass)
            out["outside_m"] = float(e["WCR"]) / 100.0 * float(e["CPL"])
    except Exception as e:  # noqa: BLE001 - reported with the scene, the run goes on
        res.error = f"{type(e).__name__}: {e}"
        res.traceback = traceback.format_exc()
    res.seconds = time.perf_counter() - t0
    return res


def _pool(results: list[MapfixResult], side: str) -> dict[str, Any]:
    """Pooled metrics of one side (``before`` / ``after``) over scenes: WCR from the summed path
    lengths outside and in all; ``ok`` the number of scenes with WCR ≤ 1 %, CP the number with CP;
    the rest means over scenes."""
    rs = [getattr(r, side) for r in results if r.error is None]
    if not rs:
        return {}
    cpl = sum(float(r["CPL"]) for r in rs)
    glass = [float(r["glass_cells"]) for r in rs if np.isfinite(r["glass_cells"])]
    return {
        "WCR": 100.0 * sum(float(r["outside_m"]) for r in rs) / cpl if cpl > 0 else float("nan"),
        "ok": sum(float(r["WCR"]) <= 1.0 for r in rs),
        "CP": sum(bool(r["CP"]) for r in rs),
        "glass_cells": float(np.mean(glass)) if glass else float("nan"),
        "coverage": float(np.mean([float(r["coverage"]) for r in rs])),
        "CPL": float(np.mean([float(r["CPL"]) for r in rs])),
        "OPN": float(np.mean([float(r["OPN"]) for r in rs])),
        "GOR": float(np.mean([float(r["GOR"]) for r in rs])),
    }


def _mean_in_range(results: list[MapfixResult]) -> float:
    v = [r.glass_in_range for r in results if np.isfinite(r.glass_in_range)]
    return float(np.mean(v)) if v else float("nan")


@dataclass
class MapfixReport:
    """All scene results, with per-family and pooled tables."""

    families: list[str]
    seeds: list[int]
    protocol: Protocol
    results: list[MapfixResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def errors(self) -> list[MapfixResult]:
        return [r for r in self.results if r.error is not None]

    def rows(self) -> list[tuple[str, list[MapfixResult]]]:
        """(name, scenes scored) per family, then the families with glass pooled."""
        ok = [r for r in self.results if r.error is None]
        out = [(f, [r for r in ok if r.family == f]) for f in self.families]
        with_glass = [f for f in self.families if f != "hard_negatives"]
        if len(with_glass) > 1:
            out.append(("with glass (pooled)", [r for r in ok if r.family in with_glass]))
        return out

    def table(self) -> str:
        """Per family: each metric on the LiDAR map → on the supplemented map."""
        head = ["family", "scenes", "glass in range %"] + [c for _, c, _ in _METRICS]

        def one(v: Any, fmt: str) -> str:
            return "—" if isinstance(v, float) and not np.isfinite(v) else fmt.format(v)

        lines = []
        for name, rs in self.rows():
            b, a = _pool(rs, "before"), _pool(rs, "after")
            cells = [name, str(len(rs)), one(_mean_in_range(rs), "{:.1f}")]
            cells += [f"{one(b[k], fmt)} → {one(a[k], fmt)}" if b else "—" for k, _, fmt in _METRICS]
            lines.append(cells)
        out = [
            f"map repair · LiDAR map → supplemented map · seeds {_seed_text(self.seeds)} · "
            f"{self.seconds:.1f} s",
            *text_table(head, lines),
        ]
        out.append(
            "WCR ≤ 1 % / CP +: scenes with WCR ≤ 1 % / whose path crosses a true obstacle or enters space "
            "cut off from the start; glass in range: true glass cells within the camera's range of a stop"
        )
        for e in self.errors:
            out.append(f"error in {e.family} seed {e.seed}: {e.error}")
        return "\n".join(out)

    def as_dict(self) -> dict[str, Any]:
        return {
            "families": self.families,
            "seeds": self.seeds,
            "protocol": self.protocol.__dict__,
            "seconds": self.seconds,
            "table": [
                {
                    "family": f,
                    "scenes": len(rs),
                    "glass_in_range": _mean_in_range(rs),
                    "before": _pool(rs, "before"),
                    "after": _pool(rs, "after"),
                }
                for f, rs in self.rows()
            ],
            "scenes": [r.as_dict() for r in self.results],
            "errors": [{"family": e.family, "seed": e.seed, "error": e.error} for e in self.errors],
        }

    def save_json(self, path: str | os.PathLike[str]) -> None:
        Path(path).write_text(json.dumps(_no_nan(self.as_dict()), indent=1, allow_nan=False) + "\n")


def _job(args: tuple[str, int, Protocol]) -> MapfixResult:
    return run_scene(*args)


def evaluate(
    families: Iterable[str] | str = "all",
    seeds: Iterable[int] | str = REPORTING_SEEDS,
    *,
    protocol: Protocol | None = None,
    workers: int | None = None,
    progress: bool | None = None,
) -> MapfixReport:
    """Run the protocol on every (family, seed). ``workers``: processes (default one per core; 1
    runs here). ``progress``: a bar on stderr (None: only on a terminal)."""
    p = protocol or Protocol()
    p.check()
    fams = _check_families(families)
    seed_list = parse_seeds(seeds) if isinstance(seeds, str) else [int(s) for s in seeds]
    if not seed_list:
        raise InputError("seeds: expected at least one seed, got an empty range")
    if min(seed_list) < 0:
        raise InputError(f"seeds: expected seeds ≥ 0, got {min(seed_list)}")
    jobs = [(f, s, p) for f in fams for s in seed_list]
    report = MapfixReport(fams, seed_list, p)
    nw = min(workers or os.cpu_count() or 1, len(jobs))
    from .progress import bar

    pbar = bar("eval map repair", total=len(jobs), enabled=progress, unit="scene")

    def note(r: MapfixResult) -> None:
        report.results.append(r)
        pbar.update(1)
        pbar.set_postfix_str(f"{r.family} seed {r.seed}", refresh=False)
        if r.error and progress is not False:
            pbar.write(f"{r.family} seed {r.seed}: ERROR {r.error}", file=sys.stderr)

    t0 = time.perf_counter()
    try:
        if nw <= 1:
            for j in jobs:
                note(_job(j))
        else:
            with ProcessPoolExecutor(
                max_workers=nw,
                mp_context=get_context("spawn"),
                initializer=_init_worker,
                initargs=(os.getpid(),),
            ) as ex:
                for fu in as_completed([ex.submit(_job, j) for j in jobs]):
                    note(fu.result())
    finally:
        pbar.close()
    order = {(f, s): i for i, (f, s, _) in enumerate(jobs)}
    report.results.sort(key=lambda r: order[(r.family, r.seed)])
    report.seconds = time.perf_counter() - t0
    return report
