"""Evaluation metrics of DESIGN §6, computed against ground truth (the simulator's or hand labels).

Point level (the ring-variance paper's Table 1 and Table 2 quantities): the share of through-glass
points detected, the share of other returns correctly rejected, and the RMSD of corrected ranges
against the true range to the pane.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .errors import InputError
from .labels import Label

__all__ = ["PointMetrics", "point_metrics"]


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
