"""Evaluation metrics of DESIGN §6, computed against ground truth (the simulator's or hand labels).

Point level (the ring-variance paper's Table 1 and Table 2 quantities): the share of through-glass
points detected, the share of other returns correctly rejected, and the RMSD of corrected ranges
against the true range to the pane.

The judge (``glassrs eval``) adds, as additive :class:`Counts` so that frames, scenes and families
pool by summing:

- point level: through-glass returns detected (labelled BEHIND_GLASS), glass-surface returns
  detected (labelled GLASS), other returns rejected (OPAQUE, GLASS, REFLECTION returns not labelled
  BEHIND_GLASS), returns flagged (any label but NONE / OPAQUE), RMSD of the corrected range of
  detected through-glass returns against the true range to the pane;
- glass level (Zhang et al.): R_f = frames with glass in which it was recognised / frames with
  glass, R_g = panes recognised / panes seen (per frame), R_c = flagged returns whose beam met glass
  / flagged returns; a pane counts as recognised in a frame when ≥ 1 of its returns is flagged;
- grid level: the share of true glass cells (cells a beam crossed a pane in, within the map's height
  band) occupied in the map built from the corrected points, and the share of free cells (free in
  the map built from the true geometry: each beam ending on the first pane it meets or on its true
  surface) that the corrected map marks occupied.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .errors import InputError
from .labels import Label

__all__ = [
    "Counts",
    "PointMetrics",
    "frame_counts",
    "grid_counts",
    "point_metrics",
    "rates",
    "truth_points",
]


@dataclass(frozen=True)
class PointMetrics:
    """Pooled point-level figures over all frames."""

    glass_points: int  #: returns labelled BEHIND_GLASS in the truth
    other_points: int  #: other returns (OPAQUE, GLASS, REFLECTION) in the truth
    detected: float  #: share of BEHIND_GLASS returns labelled BEHIND_GLASS (paper: 96.2 %)
    rejected: float  #: share of other returns not labelled BEHIND_GLASS (1 − false-positive rate)
    rmsd_m: (
        float  #: RMSD of corrected ranges of detected glass points vs the true pane range (paper 0.0429 m)
    )
    corrected_points: int  #: points entering the RMSD

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _stack(a: Any, name: str) -> np.ndarray:
    if isinstance(a, np.ndarray):
        return a
    if isinstance(a, Sequence) and not isinstance(a, (str, bytes)):
        return np.stack([np.asarray(x) for x in a])
    raise InputError(f"{name}: expected an array or a sequence of per-frame arrays, got {type(a).__name__}")


def point_metrics(
    labels: Any,
    range_m: Any,
    truth_labels: Any,
    truth_range_m: Any,
    truth_glass_range_m: Any,
) -> PointMetrics:
    """Point-level metrics of predicted ``labels`` (and corrected ``range_m``) against the truth.

    Every argument is an array of one shape — (R, C) or (F, R, C) — or a sequence of per-frame
    arrays. Points count as returns where ``truth_range_m`` is finite. Shares are NaN when their
    group is empty, the RMSD is NaN when no glass point was detected.
    """
    arrays = [
        _stack(a, n)
        for a, n in (
            (labels, "labels"),
            (range_m, "range_m"),
            (truth_labels, "truth_labels"),
            (truth_range_m, "truth_range_m"),
            (truth_glass_range_m, "truth_glass_range_m"),
        )
    ]
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1:
        raise InputError(f"arrays: expected one shape for predictions and truth, got {sorted(shapes)}")
    lab, rng, tl, tr, tg = arrays
    ret = np.isfinite(tr)
    glass = (tl == Label.BEHIND_GLASS) & ret
    other = np.isin(tl, [Label.OPAQUE, Label.GLASS, Label.REFLECTION]) & ret
    hit = lab == Label.BEHIND_GLASS
    both = glass & hit & np.isfinite(tg) & np.isfinite(rng)
    err = rng[both].astype(np.float64) - tg[both]
    return PointMetrics(
        glass_points=int(glass.sum()),
        other_points=int(other.sum()),
        detected=float(hit[glass].mean()) if glass.any() else float("nan"),
        rejected=float((~hit[other]).mean()) if other.any() else float("nan"),
        rmsd_m=float(np.sqrt(np.mean(err**2))) if both.any() else float("nan"),
        corrected_points=int(both.sum()),
    )


_FLAGGED_NOT = (int(Label.NONE), int(Label.OPAQUE))


@dataclass
class Counts:
    """Additive counts of one frame, scene or family; :func:`rates` turns them into shares."""

    frames: int = 0
    returns: int = 0  #: returns in the truth (finite range)
    through_glass: int = 0  #: truth BEHIND_GLASS returns
    through_glass_detected: int = 0  #: … labelled BEHIND_GLASS
    glass_surface: int = 0  #: truth GLASS returns
    glass_surface_detected: int = 0  #: … labelled GLASS
    other: int = 0  #: truth OPAQUE, GLASS and REFLECTION returns
    other_rejected: int = 0  #: … not labelled BEHIND_GLASS
    flagged: int = 0  #: returns labelled anything but NONE / OPAQUE
    flagged_glass: int = 0  #: flagged returns whose beam met glass (truth GLASS or BEHIND_GLASS)
    sq_error_m2: float = 0.0  #: sum of squared corrected-range errors of detected through-glass returns
    corrected_points: int = 0  #: returns in that sum
    frames_with_glass: int = 0
    frames_recognised: int = 0
    panes_seen: int = 0  #: (frame, pane) pairs with ≥ 1 return of the pane
    panes_recognised: int = 0
    glass_cells: int = 0  #: true glass cells
    glass_cells_occupied: int = 0
    free_cells: int = 0  #: cells free in the truth map
    free_cells_occupied: int = 0  #: … occupied in the corrected map

    def __add__(self, o: Counts) -> Counts:
        return Counts(**{k: getattr(self, k) + getattr(o, k) for k in self.__dataclass_fields__})

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _share(n: int | float, d: int | float) -> float:
    return float(n) / float(d) if d else float("nan")


def rates(c: Counts) -> dict[str, float]:
    """The shares of :class:`Counts` (NaN where the group is empty)."""
    return {
        "through_glass_detected": _share(c.through_glass_detected, c.through_glass),
        "glass_surface_detected": _share(c.glass_surface_detected, c.glass_surface),
        "other_rejected": _share(c.other_rejected, c.other),
        "flagged": _share(c.flagged, c.returns),
        "rmsd_m": float(np.sqrt(c.sq_error_m2 / c.corrected_points)) if c.corrected_points else float("nan"),
        "R_f": _share(c.frames_recognised, c.frames_with_glass),
        "R_g": _share(c.panes_recognised, c.panes_seen),
        "R_c": _share(c.flagged_glass, c.flagged),
        "glass_cells_occupied": _share(c.glass_cells_occupied, c.glass_cells),
        "free_cells_occupied": _share(c.free_cells_occupied, c.free_cells),
    }


def _frame_arrays(*arrays: Any, names: Sequence[str]) -> list[np.ndarray]:
    out = [np.asarray(a) for a in arrays]
    shapes = {a.shape for a in out}
    if len(shapes) != 1 or out[0].ndim != 2:
        got = {n: a.shape for n, a in zip(names, out, strict=True)}
        raise InputError(f"arrays: expected one (R, C) shape for predictions and truth, got {got}")
    return out


def frame_counts(
    labels: Any,
    range_m: Any,
    truth_labels: Any,
    truth_range_m: Any,
    truth_glass_range_m: Any,
    truth_pane_id: Any,
) -> Counts:
    """Point- and glass-level :class:`Counts` of one frame: predicted ``labels`` and corrected
    ``range_m`` against the truth's labels, measured range (its finite values are the returns),
    true range to the first pane and the first pane's id, all (R, C)."""
    lab, rng, tl, tr, tg, pid = _frame_arrays(
        labels,
        range_m,
        truth_labels,
        truth_range_m,
        truth_glass_range_m,
        truth_pane_id,
        names=("labels", "range_m", "truth_labels", "truth_range_m", "truth_glass_range_m", "truth_pane_id"),
    )
    ret = np.isfinite(tr) & (tl != Label.NONE)
    behind = ret & (tl == Label.BEHIND_GLASS)
    surface = ret & (tl == Label.GLASS)
    other = ret & np.isin(tl, [Label.OPAQUE, Label.GLASS, Label.REFLECTION])
    hit = lab == Label.BEHIND_GLASS
    flagged = ret & ~np.isin(lab, _FLAGGED_NOT)
    met = ret & (behind | surface) & (pid >= 0)
    both = behind & hit & np.isfinite(tg) & np.isfinite(rng)
    err = rng[both].astype(np.float64) - tg[both].astype(np.float64)
    seen = np.unique(pid[met])
    recog = np.unique(pid[met & flagged])
    return Counts(
        frames=1,
        returns=int(ret.sum()),
        through_glass=int(behind.sum()),
        through_glass_detected=int((behind & hit).sum()),
        glass_surface=int(surface.sum()),
        glass_surface_detected=int((surface & (lab == Label.GLASS)).sum()),
        other=int(other.sum()),
        other_rejected=int((other & ~hit).sum()),
        flagged=int(flagged.sum()),
        flagged_glass=int((flagged & met).sum()),
        sq_error_m2=float(np.sum(err**2)),
        corrected_points=int(both.sum()),
        frames_with_glass=int(met.any()),
        frames_recognised=int((met & flagged).any()),
        panes_seen=int(seen.size),
        panes_recognised=int(recog.size),
    )


def truth_points(
    x: Any, y: Any, z: Any, truth_labels: Any, truth_glass_range_m: Any, truth_true_range_m: Any
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The end points of a frame's beams in the true geometry, in the sensor frame: each beam
    with a return ends on the first pane it meets, or else on its true surface. ``x``/``y``/``z``
    (R, C) give the beam directions (the simulated frame's points). Returns ``((x, y, z), on_pane)``
    with NaN where a beam has no end, ``on_pane`` True for ends on a pane."""
    x, y, z, tl, tg, tt = (
        np.asarray(a, np.float64) for a in (x, y, z, truth_labels, truth_glass_range_m, truth_true_range_m)
    )
    r = np.sqrt(x * x + y * y + z * z)
    ok = np.isfinite(r) & (r > 0) & (tl != Label.NONE)
    on_pane = ok & np.isfinite(tg)
    end = np.where(on_pane, tg, np.where(ok & np.isfinite(tt), tt, np.nan))
    k = np.where(ok, end / np.where(ok, r, 1.0), np.nan)
    return (x * k, y * k, z * k), on_pane


def grid_counts(
    corrected: Sequence[tuple[Any, Any, Any]],
    truth: Sequence[tuple[Any, Any, Any]],
    on_pane: Sequence[Any],
    poses: Sequence[np.ndarray],
    *,
    resolution: float = 0.05,
    z_band: tuple[float, float] = (0.15, 2.0),
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.25,
    tolerance_cells: int = 1,
) -> Counts:
    """Grid-level :class:`Counts` of one run: the map built from the ``corrected`` points of each
    frame (sensor frame, with ``poses`` sensor → world) against the map built from the ``truth``
    points (:func:`truth_points`). True glass cells are the cells of truth ends ``on_pane`` within
    the height band; one counts as occupied when the corrected map has an occupied cell (p >
    ``occupied_thresh``) within ``tolerance_cells``. Free cells are free in the truth map (p <
    ``free_thresh``) and farther than ``tolerance_cells`` from any truth end in the band."""
    from ._core import OccupancyGrid

    n = len(poses)
    if not (len(corrected) == len(truth) == len(on_pane) == n):
        raise InputError(
            f"grid_counts: expected one entry per pose ({n}), got corrected {len(corrected)}, "
            f"truth {len(truth)}, on_pane {len(on_pane)}"
        )
    if n == 0:
        return Counts()
    pz = [np.asarray(p, np.float64) for p in poses]
    glass_w, ends_w = [], []
    for (x, y, z), op, m in zip(truth, on_pane, pz, strict=True):
        xyz = np.stack([np.ravel(x), np.ravel(y), np.ravel(z)], 1).astype(np.float64)
        w = xyz @ m[:3, :3].T + m[:3, 3]
        inb = np.isfinite(w).all(1) & (w[:, 2] >= z_band[0]) & (w[:, 2] <= z_band[1])
        ends_w.append(w[inb, :2])
        glass_w.append(w[inb & np.ravel(np.asarray(op, bool)), :2])
    ends = np.concatenate(ends_w) if ends_w else np.zeros((0, 2))
    glass = np.concatenate(glass_w) if glass_w else np.zeros((0, 2))
    both = np.vstack([ends, np.stack([m[:2, 3] for m in pz])])
    lo, hi = both.min(0) - 1.0, both.max(0) + 1.0
    w = max(1, int(np.ceil((hi[0] - lo[0]) / resolution)))
    h = max(1, int(np.ceil((hi[1] - lo[1]) / resolution)))

    def build(points: Sequence[tuple[Any, Any, Any]]) -> np.ndarray:
        g = OccupancyGrid(resolution, (float(lo[0]), float(lo[1])), w, h)
        for (x, y, z), m in zip(points, pz, strict=True):
            g.integrate(x, y, z, m, z_min=z_band[0], z_max=z_band[1])
        return np.asarray(g.probability())

    tp, cp = build(truth), build(corrected)
    occ = cp > occupied_thresh
    k = int(tolerance_cells)

    def dilate(a: np.ndarray) -> np.ndarray:
        out = a.copy()
        for dy in range(-k, k + 1):
            for dx in range(-k, k + 1):
                out |= np.roll(np.roll(a, dy, 0), dx, 1)
        return out

    def cells(pts: np.ndarray) -> np.ndarray:
        m = np.zeros((h, w), bool)
        if len(pts):
            ij = np.floor((pts - lo) / resolution).astype(np.int64)
            ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
            m[ij[ok, 1], ij[ok, 0]] = True
        return m

    gcell = cells(glass)
    near_end = dilate(cells(ends))
    free = (tp < free_thresh) & ~near_end
    occ_near = dilate(occ)
    return Counts(
        glass_cells=int(gcell.sum()),
        glass_cells_occupied=int((gcell & occ_near).sum()),
        free_cells=int(free.sum()),
        free_cells_occupied=int((free & occ).sum()),
    )
