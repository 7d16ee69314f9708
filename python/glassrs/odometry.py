"""LiDAR odometry that glass does not corrupt: KISS-ICP (Vizzo et al. 2023; extra ``odometry``:
``pip install 'glassrs[odometry]'``) on the points not labelled behind glass.

Beams that pass through glass return from what lies behind it, and move differently from the
walls as the sensor moves; registered as if they were walls they pull the scan matching off.
:class:`GlassAwareOdometry` labels each frame with the ring-variance filter (well under a
millisecond a frame) and hands KISS-ICP only the returns it does not put behind glass.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .errors import InputError
from .labels import Label

__all__ = ["GlassAwareOdometry", "absolute_trajectory_error"]


class GlassAwareOdometry:
    """Sensor poses (4×4, sensor → world, the first frame at the origin) from KISS-ICP.
    ``voxel_size`` (m) and ``max_range`` (m) are KISS-ICP's; ``exclude_glass`` drops the returns
    labelled behind glass before registration. ``seconds`` holds the time spent per frame."""

    def __init__(self, voxel_size: float = 0.1, max_range: float = 30.0, exclude_glass: bool = True) -> None:
        try:
            from kiss_icp.config import load_config
            from kiss_icp.kiss_icp import KissICP
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise InputError("odometry: kiss-icp is not installed (pip install 'glassrs[odometry]')") from e
        cfg = load_config(None)
        cfg.mapping.voxel_size = voxel_size
        cfg.data.max_range = max_range
        cfg.data.deskew = False
        self._icp = KissICP(cfg)
        self.exclude_glass = exclude_glass
        self.seconds: list[float] = []
        if exclude_glass:
            from .detect.ring_variance import RingVarianceDetector

            self._labeller: Any = RingVarianceDetector()

    def predict(self, frame: Any, labels: np.ndarray | None = None) -> np.ndarray:
        """Register ``frame`` and return its pose. ``labels`` (R, C), when given, say which returns
        are behind glass instead of the ring-variance filter (e.g. the simulator's truth)."""
        t0 = time.perf_counter()
        x, y, z = (np.asarray(a, np.float64) for a in (frame.x, frame.y, frame.z))
        keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
        if labels is not None:
            keep &= np.asarray(labels)[:, : keep.shape[1]] != Label.BEHIND_GLASS
        elif self.exclude_glass:
            keep &= self._labeller.detect(frame).labels != Label.BEHIND_GLASS
        pts = np.stack([x[keep], y[keep], z[keep]], 1)
        self._icp.register_frame(pts, np.zeros(len(pts)))
        self.seconds.append(time.perf_counter() - t0)
        return np.asarray(self._icp.last_pose, np.float64).copy()


def absolute_trajectory_error(estimate: Any, truth: Any) -> float:
    """ATE: the RMS distance between the positions of two trajectories ((N, 4, 4) each) after the
    rigid motion that best aligns the estimate onto the truth (Horn's closed form, no scale)."""
    e = np.asarray(estimate, np.float64)[:, :3, 3]
    t = np.asarray(truth, np.float64)[:, :3, 3]
    if e.shape != t.shape or len(e) < 2:
        raise InputError(
            f"trajectories: expected two (N ≥ 2, 4, 4) arrays of one length, got {e.shape}, {t.shape}"
        )
    me, mt = e.mean(0), t.mean(0)
    u, _, vt = np.linalg.svd((e - me).T @ (t - mt))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    aligned = (e - me) @ r.T + mt
    return float(np.sqrt(np.mean(np.sum((aligned - t) ** 2, 1))))
