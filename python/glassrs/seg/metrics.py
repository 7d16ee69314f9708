"""Segmentation metrics of the glass / mirror detection literature (GDD, MSD), in numpy only.

The figures of the GDNet-family tables:

* **IoU** ``TP / (TP + FP + FN)`` of the binarised map;
* **pixel accuracy** ``(TP + TN) / N``;
* **recall** ``TP / Np`` — the column these tables print as "Acc";
* **max-F** the largest F-measure ``(1 + β²)·P·R / (β²·P + R)`` with ``β² = 0.3`` over 256 thresholds
  ``k / 255`` of the min-max normalised map (a pixel is positive where the map is ``>=`` the threshold);
* **MAE** the mean absolute error of the min-max normalised map against the 0/1 truth (``raw_mae``
  keeps the map as given);
* **BER** the balanced error rate ``100·(1 − ½(TP/Np + TN/Nn))``, in percent.

IoU, pixel accuracy, recall and BER binarise the *probability* map at ``threshold`` (0.5: a pixel is
glass where ``p >= threshold``).

Two protocols give different numbers and every result says which one it used:

* ``"mean"`` — each figure computed per image and averaged over images; the max-F of the mean
  F-curve (the F-measure per threshold averaged over images, then its maximum);
* ``"pooled"`` — one confusion matrix (and one histogram per threshold) summed over every pixel of
  every image, the figures computed once from it (as EBLNet's evaluation does).

Empty masks: a figure whose denominator is zero is undefined and is NaN for that image (recall and
max-F of an image without glass; BER of an image with only one class uses the class present:
``100·(1 − rate)``). IoU of an image where truth and prediction are both empty is 1 (a perfect
answer). The per-image mean skips NaN and counts the images that entered each figure. A map whose
values are all equal is not stretched by the normalisation (it is used as given, clipped to [0, 1]).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "BETA2",
    "SegScores",
    "SegmentationEvaluator",
    "as_probability",
    "as_truth",
    "ber",
    "confusion",
    "evaluate",
    "iou",
    "mae",
    "max_f",
    "normalise",
    "pixel_accuracy",
    "recall",
]

#: β² of the F-measure in the salient-object / glass-detection literature.
BETA2 = 0.3
#: Number of thresholds of the F-curve (k / 255 for k = 0 … 255).
THRESHOLDS = 256
_PROTOCOLS = ("mean", "pooled")


def as_probability(prob: Any, name: str = "prob") -> np.ndarray:
    """A (H, W) float64 map in [0, 1]: float input is taken as probabilities, uint8 as ``v / 255``."""
    a = np.asarray(prob)
    if a.ndim != 2:
        raise InputError(f"{name}: expected a (H, W) map, got shape {a.shape}")
    if a.size == 0:
        raise InputError(f"{name}: expected a non-empty map, got shape {a.shape}")
    if a.dtype == np.uint8:
        return a.astype(np.float64) / 255.0
    if a.dtype == np.bool_:
        return a.astype(np.float64)
    if not np.issubdtype(a.dtype, np.floating):
        raise InputError(f"{name}: expected a float map in [0, 1] or uint8, got dtype {a.dtype}")
    a = a.astype(np.float64)
    if not np.isfinite(a).all():
        raise InputError(f"{name}: expected finite values, got NaN or inf")
    lo, hi = float(a.min()), float(a.max())
    if lo < 0.0 or hi > 1.0:
        raise InputError(f"{name}: expected values in [0, 1], got range [{lo}, {hi}]")
    return a


def as_truth(gt: Any, name: str = "gt") -> np.ndarray:
    """A (H, W) bool mask: bool as given, uint8 ``>= 128`` (0/255 PNG masks), other numbers ``>= 0.5``."""
    a = np.asarray(gt)
    if a.ndim != 2:
        raise InputError(f"{name}: expected a (H, W) mask, got shape {a.shape}")
    if a.size == 0:
        raise InputError(f"{name}: expected a non-empty mask, got shape {a.shape}")
    if a.dtype == np.bool_:
        return a
    if a.dtype == np.uint8:
        return a >= 128
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise InputError(f"{name}: expected a bool, uint8 or numeric mask, got dtype {a.dtype}")
    return a >= 0.5


def _pair(prob: Any, gt: Any) -> tuple[np.ndarray, np.ndarray]:
    p = as_probability(prob)
    g = as_truth(gt)
    if p.shape != g.shape:
        raise InputError(f"prob, gt: expected one shape, got {p.shape} and {g.shape}")
    return p, g


def normalise(prob: Any) -> np.ndarray:
    """Min-max normalised copy of a probability map (a constant map is returned as given)."""
    p = as_probability(prob)
    lo, hi = p.min(), p.max()
    if hi > lo:
        return (p - lo) / (hi - lo)
    return p.copy()


def confusion(prob: Any, gt: Any, threshold: float = 0.5) -> tuple[int, int, int, int]:
    """``(TP, FP, FN, TN)`` of ``prob >= threshold`` against the mask ``gt``."""
    p, g = _pair(prob, gt)
    pos = p >= threshold
    tp = int(np.count_nonzero(pos & g))
    fp = int(np.count_nonzero(pos & ~g))
    fn = int(np.count_nonzero(~pos & g))
    return tp, fp, fn, g.size - tp - fp - fn


def _div(a: float, b: float) -> float:
    return a / b if b > 0 else math.nan


def _iou(tp: int, fp: int, fn: int, tn: int) -> float:
    union = tp + fp + fn
    return tp / union if union > 0 else 1.0


def _acc(tp: int, fp: int, fn: int, tn: int) -> float:
    return (tp + tn) / (tp + fp + fn + tn)


def _recall(tp: int, fp: int, fn: int, tn: int) -> float:
    return _div(tp, tp + fn)


def _ber(tp: int, fp: int, fn: int, tn: int) -> float:
    rates = [r for r in (_div(tp, tp + fn), _div(tn, tn + fp)) if not math.isnan(r)]
    return 100.0 * (1.0 - sum(rates) / len(rates))


def iou(prob: Any, gt: Any, threshold: float = 0.5) -> float:
    """Intersection over union of ``prob >= threshold`` and ``gt`` (1 when both are empty)."""
    return _iou(*confusion(prob, gt, threshold))


def pixel_accuracy(prob: Any, gt: Any, threshold: float = 0.5) -> float:
    """Share of pixels classified right."""
    return _acc(*confusion(prob, gt, threshold))


def recall(prob: Any, gt: Any, threshold: float = 0.5) -> float:
    """``TP / Np``, the "Acc" of GDNet-family tables (NaN without glass in ``gt``)."""
    return _recall(*confusion(prob, gt, threshold))


def ber(prob: Any, gt: Any, threshold: float = 0.5) -> float:
    """Balanced error rate in percent, ``100·(1 − ½(TP/Np + TN/Nn))``."""
    return _ber(*confusion(prob, gt, threshold))


def mae(prob: Any, gt: Any, normalised: bool = True) -> float:
    """Mean absolute error of the (min-max normalised, by default) map against the 0/1 mask."""
    p, g = _pair(prob, gt)
    if normalised:
        p = normalise(p)
    return float(np.mean(np.abs(p - g)))


def _threshold_counts(p: np.ndarray, g: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per threshold ``t_k = k / (n − 1)``: (TP_k, PredictedPositive_k) of ``p >= t_k``."""
    thr = np.arange(n, dtype=np.float64) / (n - 1)
    # index of the largest threshold <= p: the pixel is positive for every k up to it
    idx = np.searchsorted(thr, p.ravel(), side="right") - 1
    gr = g.ravel()
    hist_pos = np.bincount(idx[gr], minlength=n)
    hist_all = np.bincount(idx, minlength=n)
    tp = np.cumsum(hist_pos[::-1])[::-1]
    pp = np.cumsum(hist_all[::-1])[::-1]
    return tp.astype(np.int64), pp.astype(np.int64)


def _f_curve(tp: np.ndarray, pp: np.ndarray, npos: int, beta2: float) -> np.ndarray:
    if npos == 0:
        return np.full(tp.shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        prec = np.where(pp > 0, tp / np.maximum(pp, 1), 0.0)
        rec = tp / npos
        den = beta2 * prec + rec
        f = np.where(den > 0, (1 + beta2) * prec * rec / np.where(den > 0, den, 1.0), 0.0)
    return f


def max_f(prob: Any, gt: Any, beta2: float = BETA2, thresholds: int = THRESHOLDS) -> float:
    """Largest F-measure over ``thresholds`` thresholds of the normalised map (NaN without glass)."""
    if thresholds < 2:
        raise InputError(f"thresholds: expected at least 2, got {thresholds}")
    p, g = _pair(prob, gt)
    tp, pp = _threshold_counts(normalise(p), g, thresholds)
    f = _f_curve(tp, pp, int(g.sum()), beta2)
    return float(np.max(f)) if not np.isnan(f).all() else math.nan


@dataclass(frozen=True)
class SegScores:
    """One evaluation's figures and the protocol that produced them."""

    iou: float
    pixel_accuracy: float
    recall: float  #: the "Acc" of GDNet-family tables
    max_f: float  #: β² = 0.3
    mae: float  #: of the min-max normalised map
    ber: float  #: percent
    protocol: str  #: "mean" (per-image figures averaged) or "pooled" (one confusion matrix)
    images: int
    counted: dict[str, int] = field(default_factory=dict)  #: images entering each figure ("mean")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def table(self) -> str:
        """The figures in the order of the literature's tables."""
        return (
            f"IoU {100 * self.iou:.2f}  Acc(recall) {self.recall:.3f}  max-F {self.max_f:.3f}  "
            f"MAE {self.mae:.3f}  BER {self.ber:.2f}  pixel-acc {self.pixel_accuracy:.3f}"
        )


class SegmentationEvaluator:
    """Accumulates images and reports both protocols.

    ``update(prob, gt)`` takes one (H, W) probability map and its mask; :meth:`scores` gives the
    figures of the per-image mean (``"mean"``) or of the pooled counts (``"pooled"``).
    """

    def __init__(self, threshold: float = 0.5, beta2: float = BETA2, thresholds: int = THRESHOLDS):
        if not 0.0 < threshold <= 1.0:
            raise InputError(f"threshold: expected a value in (0, 1], got {threshold}")
        if thresholds < 2:
            raise InputError(f"thresholds: expected at least 2, got {thresholds}")
        self.threshold = float(threshold)
        self.beta2 = float(beta2)
        self.thresholds = int(thresholds)
        self._per_image: list[dict[str, float]] = []
        self._f_curves: list[np.ndarray] = []
        self._cm = np.zeros(4, np.int64)
        self._tp_k = np.zeros(self.thresholds, np.int64)
        self._pp_k = np.zeros(self.thresholds, np.int64)
        self._npos = 0
        self._abs_err = 0.0
        self._pixels = 0

    def __len__(self) -> int:
        return len(self._per_image)

    def update(self, prob: Any, gt: Any) -> dict[str, float]:
        """Add one image; returns its own figures."""
        p, g = _pair(prob, gt)
        cm = confusion(p, g, self.threshold)
        pn = normalise(p)
        tp_k, pp_k = _threshold_counts(pn, g, self.thresholds)
        npos = int(g.sum())
        f = _f_curve(tp_k, pp_k, npos, self.beta2)
        err = np.abs(pn - g)
        one = {
            "iou": _iou(*cm),
            "pixel_accuracy": _acc(*cm),
            "recall": _recall(*cm),
            "max_f": float(np.max(f)) if npos else math.nan,
            "mae": float(err.mean()),
            "ber": _ber(*cm),
        }
        self._per_image.append(one)
        if npos:
            self._f_curves.append(f)
        self._cm += np.asarray(cm, np.int64)
        self._tp_k += tp_k
        self._pp_k += pp_k
        self._npos += npos
        self._abs_err += float(err.sum())
        self._pixels += g.size
        return one

    def per_image(self) -> list[dict[str, float]]:
        return [dict(d) for d in self._per_image]

    def scores(self, protocol: str = "mean") -> SegScores:
        if protocol not in _PROTOCOLS:
            raise InputError(f"protocol: expected one of {_PROTOCOLS}, got {protocol!r}")
        if not self._per_image:
            raise InputError("evaluator: no image was added")
        n = len(self._per_image)
        if protocol == "pooled":
            cm = tuple(int(v) for v in self._cm)
            f = _f_curve(self._tp_k, self._pp_k, self._npos, self.beta2)
            return SegScores(
                iou=_iou(*cm),
                pixel_accuracy=_acc(*cm),
                recall=_recall(*cm),
                max_f=float(np.max(f)) if self._npos else math.nan,
                mae=self._abs_err / self._pixels,
                ber=_ber(*cm),
                protocol="pooled",
                images=n,
            )
        keys = ("iou", "pixel_accuracy", "recall", "mae", "ber")
        vals: dict[str, float] = {}
        counted: dict[str, int] = {}
        for k in keys:
            v = np.array([d[k] for d in self._per_image], np.float64)
            ok = ~np.isnan(v)
            counted[k] = int(ok.sum())
            vals[k] = float(v[ok].mean()) if ok.any() else math.nan
        counted["max_f"] = len(self._f_curves)
        mf = float(np.max(np.mean(self._f_curves, axis=0))) if self._f_curves else math.nan
        return SegScores(max_f=mf, protocol="mean", images=n, counted=counted, **vals)


def evaluate(
    probs: Iterable[Any],
    gts: Iterable[Any],
    protocol: str = "mean",
    threshold: float = 0.5,
) -> SegScores:
    """Figures of a sequence of probability maps against their masks under ``protocol``."""
    ev = SegmentationEvaluator(threshold=threshold)
    probs, gts = list(probs), list(gts)
    if len(probs) != len(gts):
        raise InputError(f"probs, gts: expected as many maps as masks, got {len(probs)} and {len(gts)}")
    for p, g in zip(probs, gts, strict=True):
        ev.update(p, g)
    return ev.scores(protocol)
