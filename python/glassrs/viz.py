"""rerun views of the streaming pipeline (extra ``viz``: ``pip install 'glassrs[viz]'``).

Entity tree, on the timelines ``frame`` (sequence) and ``sensor_time`` (the frame's timestamp, s):

- ``world/sensor`` — the sensor's pose (sensor → world);
- ``world/sensor/points`` — the corrected cloud, class ids = :class:`glassrs.Label` through an
  annotation context with the taxonomy's names and colours;
- ``world/sensor/reconstructed`` — the points moved onto a pane;
- ``world/glass/panes`` — the fitted panes of the glass map, as rectangles;
- ``world/map/occupancy`` — occupied cells of the occupancy grid; ``world/map/glass`` — glass
  cells of the glass map (both logged when they change, at most every ``map_every`` frames);
- ``world/trajectory`` — the poses so far;
- ``stats/latency_ms``, ``stats/glass_points`` — per-frame scalars.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .labels import Label

__all__ = ["LABEL_COLORS", "RerunLogger"]

#: colour of each label in every view
LABEL_COLORS: dict[Label, tuple[int, int, int]] = {
    Label.NONE: (90, 90, 90),
    Label.OPAQUE: (200, 200, 200),
    Label.GLASS: (0, 200, 255),
    Label.BEHIND_GLASS: (255, 90, 30),
    Label.REFLECTION: (220, 0, 220),
}


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise InputError("rerun: the viz extra is not installed (pip install 'glassrs[viz]')") from e
    return rr


class RerunLogger:
    """Logs stream results to rerun: ``target`` is a ``.rrd`` path to save to, or ``"spawn"`` to
    open a viewer. ``map_every``: frames between two logs of the maps (they are logged only when
    they changed). ``seconds`` holds the time spent logging."""

    def __init__(self, target: str | Path, *, map_every: int = 10, application_id: str = "glassrs") -> None:
        rr = _rerun()
        self.rr = rr
        self.rec = rr.RecordingStream(application_id)
        if str(target) == "spawn":
            self.rec.spawn()
        else:
            p = Path(target)
            if p.suffix != ".rrd":
                raise InputError(f"--rerun: expected a .rrd file or 'spawn', got {str(target)!r}")
            self.rec.save(str(p))
        self.map_every = max(1, map_every)
        self.seconds = 0.0
        self._trajectory: list[np.ndarray] = []
        self._last_map = -(10**9)
        self._last_panes: list[Any] | None = None
        ctx = rr.AnnotationContext([(int(k), k.name, v) for k, v in LABEL_COLORS.items()])
        self.rec.log("world", ctx, static=True)
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def log(self, result: Any, pipeline: Any = None) -> None:
        """Log one :class:`glassrs.pipeline.StreamResult` (and the maps of ``pipeline``)."""
        t0 = time.perf_counter()
        rr, rec = self.rr, self.rec
        d = result.detection
        rec.set_time("frame", sequence=int(result.index))
        rec.set_time("sensor_time", timestamp=float(d.timestamp_s))
        if result.pose is not None:
            pose = np.asarray(result.pose)
            rec.log("world/sensor", rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]))
            self._trajectory.append(pose[:3, 3].copy())
            if len(self._trajectory) >= 2:
                rec.log("world/trajectory", rr.LineStrips3D([np.asarray(self._trajectory)]))
        ok = np.isfinite(d.x) & np.isfinite(d.y) & np.isfinite(d.z)
        pts = np.stack([d.x[ok], d.y[ok], d.z[ok]], 1)
        rec.log("world/sensor/points", rr.Points3D(pts, class_ids=d.labels[ok], radii=0.02))
        moved = ok & d.reconstructed
        rec.log(
            "world/sensor/reconstructed",
            rr.Points3D(
                np.stack([d.x[moved], d.y[moved], d.z[moved]], 1), class_ids=d.labels[moved], radii=0.03
            ),
        )
        glass = int(np.isin(d.labels, (Label.GLASS, Label.BEHIND_GLASS)).sum())
        rec.log("stats/latency_ms", rr.Scalars(1e3 * result.latency_s))
        rec.log("stats/glass_points", rr.Scalars(glass))
        if pipeline is not None and result.index - self._last_map >= self.map_every:
            self.log_maps(pipeline)
            self._last_map = result.index
        self.seconds += time.perf_counter() - t0

    def log_maps(self, pipeline: Any) -> None:
        """Log the occupancy grid, the glass map and its panes (when they changed)."""
        rr, rec = self.rr, self.rec
        gm = pipeline.glass_map()
        if gm is not None and gm.panes != self._last_panes:
            self._last_panes = gm.panes
            strips = [
                np.array(
                    [
                        [p["a"][0], p["a"][1], p["z_min"]],
                        [p["b"][0], p["b"][1], p["z_min"]],
                        [p["b"][0], p["b"][1], p["z_max"]],
                        [p["a"][0], p["a"][1], p["z_max"]],
                        [p["a"][0], p["a"][1], p["z_min"]],
                    ]
                )
                for p in gm.panes
            ]
            rec.log("world/glass/panes", rr.LineStrips3D(strips, colors=LABEL_COLORS[Label.GLASS]))
            cells = gm.glass_cells()
            i, j = np.nonzero(cells)
            xy = np.stack(
                [gm.origin[0] + (j + 0.5) * gm.resolution, gm.origin[1] + (i + 0.5) * gm.resolution], 1
            )
            rec.log(
                "world/map/glass",
                rr.Points3D(
                    np.c_[xy, np.zeros(len(xy))], colors=LABEL_COLORS[Label.GLASS], radii=gm.resolution / 2
                ),
            )
        occ = pipeline.occupancy()
        if occ is not None:
            i, j = np.nonzero(occ.data >= 65)
            x0, y0, _ = occ.origin
            xy = np.stack([x0 + (j + 0.5) * occ.resolution, y0 + (i + 0.5) * occ.resolution], 1)
            rec.log(
                "world/map/occupancy",
                rr.Points3D(np.c_[xy, np.zeros(len(xy))], colors=(40, 40, 40), radii=occ.resolution / 2),
            )

    def close(self) -> None:
        """Flush and close the recording."""
        self.rec.flush()
        self.rec.disconnect()
