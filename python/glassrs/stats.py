"""Sliding-window statistics along the last axis of any numpy array (rings of a LiDAR frame,
a 1-D signal, or any N-D stack: the statistic runs along the last axis).

The window of sample ``c`` holds samples ``c - before ... c + after`` (the paper's window: 5 + 1 + 5).

- **Input**: any array-like of any real dtype and any strides. float32 and float64 C-contiguous arrays
  are read in place (no copy); strided float32/float64 arrays are copied once; every other dtype
  (float16, integers, lists) is converted once to float64.
- **Output**: numpy arrays allocated once and written in place by the kernel, float64 by default or
  float32 with ``dtype="float32"`` (statistics computed in float64, rounded once).
- **Missing values**: non-finite samples (NaN = no return, ±Inf) are skipped: a window's statistic is
  that of its finite samples; with fewer than ``min_count`` finite samples (or not more than ``ddof``
  for the std) the result is NaN. A row that is all NaN gives all NaN.
- **Edges**: ``edge="truncate"`` cuts windows at the row's ends (a window longer than the row covers the
  whole row); ``edge="wrap"`` treats each row as a closed ring (a full 360° rotation), which needs
  ``before + 1 + after <= row length`` (else :class:`glassrs.InputError`).
- **Accuracy**: float64 sums of deviations from an anchor near the window (one per chunk of 128 outputs in
  the row kernel, restarted every 32 samples in the lane kernel); windows whose spread is tiny against
  their distance from the anchor are recomputed exactly with two passes: the error stays below 1e-9 of
  the window's own standard deviation, also on data offset by +1000 or after large jumps.
- The kernel releases the GIL. Windows of 2 to 15 samples on CPUs with AVX-512 (when missing samples
  are rare) run the row kernel: sum trees along each row, 8 outputs per SIMD step. Other calls run the
  lane kernel: rows cut into segments processed 16 at a time (one per SIMD lane). Inputs of 16,384
  values or more (a VLP-16 frame among them) run in parallel, one run of rows per thread with the
  calling thread taking the first (rayon; ``RAYON_NUM_THREADS`` caps threads), smaller ones on the
  calling thread.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import InputError

__all__ = ["rolling_mean", "rolling_std", "rolling_mean_std"]


def _float32(dtype: Any) -> bool:
    if dtype is None:
        return False
    dt = np.dtype(dtype)
    if dt == np.float64:
        return False
    if dt == np.float32:
        return True
    raise InputError(f"dtype: expected float32 or float64, got {dt}")


def rolling_mean_std(
    a: npt.ArrayLike,
    before: int = 5,
    after: int = 5,
    *,
    min_count: int = 1,
    ddof: int = 0,
    edge: str = "truncate",
    dtype: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rolling mean and standard deviation in one pass; arrays of ``a``'s shape."""
    m, s = _core.rolling_stats(
        a, before, after, min_count=min_count, ddof=ddof, edge=edge, float32=_float32(dtype)
    )
    assert m is not None and s is not None
    return m, s


def rolling_std(
    a: npt.ArrayLike,
    before: int = 5,
    after: int = 5,
    *,
    min_count: int = 1,
    ddof: int = 0,
    edge: str = "truncate",
    dtype: Any = None,
) -> np.ndarray:
    """Rolling standard deviation (divisor ``count - ddof``; ``ddof=0`` as the paper's Eq. 5)."""
    _, s = _core.rolling_stats(
        a, before, after, min_count=min_count, ddof=ddof, edge=edge, mean=False, float32=_float32(dtype)
    )
    assert s is not None
    return s


def rolling_mean(
    a: npt.ArrayLike,
    before: int = 5,
    after: int = 5,
    *,
    min_count: int = 1,
    edge: str = "truncate",
    dtype: Any = None,
) -> np.ndarray:
    """Rolling mean over the finite samples of each window."""
    m, _ = _core.rolling_stats(
        a, before, after, min_count=min_count, edge=edge, std=False, float32=_float32(dtype)
    )
    assert m is not None
    return m
