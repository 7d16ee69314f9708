"""The streaming pipeline: fused glass detection frame by frame, with a persistent glass map.

Per frame (all in the compiled core): every cue (``ring``: ring variance, ``structure``: intensity
+ local structure, ``dual``: the dual-return gap, and any other method of the registry), the glass
map's own cue (beams crossing a pane seen earlier), the fusion of the cues into one probability and
label per point, the correction of the cloud, and the update of the glass map and of the occupancy
grid. See ``docs/stream.md``.

::

    from glassrs.pipeline import Pipeline, run
    pipe = Pipeline()                                    # every cue with its defaults
    for frame in glassrs.open("walk.pcap"):
        r = pipe.process(frame, pose)                    # pose: 4×4 sensor → world, or None
        r.detection.labels, r.detection.range_m          # fused labels, corrected ranges
    pipe.glass_map().panes                               # the panes seen so far
    pipe.occupancy().save("map.yaml")                    # glass-aware map_server files

:func:`run` drives a pipeline over a source at full speed or paced at the sensor's rate, counts
dropped frames and latencies, and hands each result to a callback (outputs, rerun).
"""

from __future__ import annotations

import itertools
import queue
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .detect import Detection
from .errors import GlassrsError, InputError

__all__ = ["GlassMap", "Pipeline", "RunStats", "StreamResult", "defaults", "run"]


def defaults() -> dict[str, Any]:
    """The pipeline's default parameters: ``cues`` (list of ``{"method", "params"}``),
    ``glass_map`` (on / off), ``fusion`` (``threshold``, ``weights`` per cue), ``map`` (the glass
    map) and ``grid`` (the occupancy grid)."""
    return dict(_core.stream_defaults())


@dataclass
class StreamResult:
    """What the pipeline made of one frame."""

    index: int
    #: the fused detection (labels, probability, corrected range and points)
    detection: Detection
    #: names of the cues, in the order of the first axis of ``cue_labels`` / ``cue_prob``
    cue_names: list[str]
    cue_labels: np.ndarray
    cue_prob: np.ndarray
    #: each cue's corrected range
    cue_range: np.ndarray
    #: per point: index of the cue whose label a glass point took (255: not glass)
    source: np.ndarray
    #: seconds per stage (each cue, "fusion", "glass_map", "grid")
    timings: dict[str, float]
    #: seconds the whole frame took in :meth:`Pipeline.process`
    latency_s: float
    #: the pose used (4×4), or None
    pose: np.ndarray | None
    #: whether the maps were updated
    mapped: bool


@dataclass
class GlassMap:
    """The persistent glass map: ``probability`` float32 (H, W) (row 0 = lowest y; 0.5 where
    nothing was seen), ``resolution`` m, ``origin`` (x, y) of the lower-left corner, and the fitted
    ``panes`` (dicts with ends ``a``, ``b`` (x, y), ``z_min``, ``z_max``, ``cells``,
    ``confidence``)."""

    probability: np.ndarray
    resolution: float
    origin: tuple[float, float]
    panes: list[dict[str, Any]]

    def glass_cells(self, threshold: float = 0.5) -> np.ndarray:
        """bool (H, W): cells whose glass probability exceeds ``threshold``."""
        return np.asarray(self.probability > threshold)


class Pipeline:
    """Fused glass detection, frame by frame. ``cues`` names the single-frame cues (registry
    methods; default: every cue the core has), ``params`` gives a method's parameters by name,
    ``glass_map`` keeps the persistent glass map (needs poses), ``config`` overrides the rest of
    :func:`defaults` (``fusion``, ``map``, ``grid``)."""

    def __init__(
        self,
        cues: Sequence[str] | None = None,
        *,
        params: dict[str, dict[str, Any]] | None = None,
        glass_map: bool = True,
        config: dict[str, Any] | None = None,
    ) -> None:
        cfg: dict[str, Any] = dict(config or {})
        params = dict(params or {})
        names = list(cues) if cues is not None else [c["method"] for c in defaults()["cues"]]
        unknown = sorted(set(params) - set(names))
        if unknown:
            raise InputError(f"params: expected parameters of the cues {names}, got {unknown}")
        cfg["cues"] = [{"method": n, "params": params.get(n, {})} for n in names]
        cfg["glass_map"] = glass_map
        self._core = _core.Pipeline(cfg)
        self.cue_names: list[str] = list(self._core.cue_names)

    @property
    def config(self) -> dict[str, Any]:
        """The parameters in use."""
        return dict(self._core.config())

    @property
    def frames(self) -> int:
        """Frames processed."""
        return int(self._core.frames)

    def process(self, frame: Any, pose: Any = None, index: int | None = None) -> StreamResult:
        """Run one frame; ``pose`` (4×4 sensor → world) overrides the frame's own."""
        t0 = time.perf_counter()
        p = None if pose is None else np.asarray(pose, np.float64)
        d = self._core.process(frame, p)
        latency = time.perf_counter() - t0
        used = p if p is not None else (None if frame.pose is None else np.asarray(frame.pose))
        det = Detection.from_core(frame, d, used)
        return StreamResult(
            index=self.frames - 1 if index is None else index,
            detection=det,
            cue_names=self.cue_names,
            cue_labels=d["cue_labels"],
            cue_prob=d["cue_prob"],
            cue_range=d["cue_range"],
            source=d["source"],
            timings=dict(d["timings"]),
            latency_s=latency,
            pose=used,
            mapped=bool(d["mapped"]),
        )

    def glass_map(self) -> GlassMap | None:
        """The glass map so far (None before the first frame with a pose)."""
        m = self._core.glass_map()
        if m is None:
            return None
        return GlassMap(m["probability"], float(m["resolution"]), tuple(m["origin"]), list(m["panes"]))

    def occupancy(self) -> Any:
        """The occupancy grid so far as a :class:`glassrs.maps.OccupancyMap` (None before the first
        frame with a pose); glass panes are occupied in it (beams through glass end on the pane)."""
        from .maps import OccupancyMap

        g = self._core.grid()
        if g is None:
            return None
        x0, y0 = g["origin"]
        # free_thresh 0.196 (ROS 1's): the saved trinary image's unknown 205 (p = 0.196) then reads
        # back as unknown in map_server and nav2 alike (with nav2's 0.25 it would read as free)
        return OccupancyMap(g["occupancy"], float(g["resolution"]), (float(x0), float(y0), 0.0))

    def reset(self) -> None:
        """Forget every cue's state and the maps."""
        self._core.reset()


@dataclass
class RunStats:
    """Counts and latencies of a run."""

    frames: int = 0
    dropped: int = 0
    bad_frames: int = 0
    errors: list[str] = field(default_factory=list)
    latencies_ms: list[float] = field(default_factory=list)
    stage_ms: dict[str, float] = field(default_factory=dict)
    wall_s: float = 0.0
    #: consecutive poses farther apart than ``max_jump_m`` (a pose far off: shown, not fatal)
    pose_jumps: int = 0
    #: the source's own counters (a capture's decoder: packets, corrupt packets, gaps, ...)
    source: dict[str, Any] = field(default_factory=dict)
    #: the run was stopped by Ctrl-C (``stop_on_interrupt``)
    interrupted: bool = False

    def add(self, r: StreamResult) -> None:
        self.frames += 1
        self.latencies_ms.append(1e3 * r.latency_s)
        for k, v in r.timings.items():
            self.stage_ms[k] = self.stage_ms.get(k, 0.0) + 1e3 * v

    def summary(self) -> dict[str, Any]:
        """frames, dropped, bad frames, latency p50 / p99 / max (ms), mean ms per stage."""
        lat = np.asarray(self.latencies_ms, np.float64)
        pct = (lambda q: float(np.percentile(lat, q))) if lat.size else (lambda q: float("nan"))
        return {
            "frames": self.frames,
            "dropped_frames": self.dropped,
            "bad_frames": self.bad_frames,
            "latency_ms": {
                "p50": pct(50),
                "p99": pct(99),
                "max": float(lat.max()) if lat.size else float("nan"),
            },
            "stage_ms_mean": {k: v / max(1, self.frames) for k, v in self.stage_ms.items()},
            "wall_s": self.wall_s,
            "pose_jumps": self.pose_jumps,
            "interrupted": self.interrupted,
            "source": self.source,
            "errors": self.errors[:20],
        }

    def line(self) -> str:
        """A one-line progress report."""
        lat = np.asarray(self.latencies_ms[-200:], np.float64)
        p50 = float(np.median(lat)) if lat.size else float("nan")
        mx = float(lat.max()) if lat.size else float("nan")
        jumps = f", {self.pose_jumps} pose jumps" if self.pose_jumps else ""
        return (
            f"{self.frames} frames, {self.dropped} dropped, {self.bad_frames} bad{jumps}, "
            f"latency p50 {p50:.2f} ms max {mx:.2f} ms"
        )


def _paced(frames: Iterable[Any], rate_hz: float | None) -> Iterator[Any]:
    """The frames at their own pace (frame timestamps; ``rate_hz`` where they have none)."""
    t_wall0: float | None = None
    t_frame0 = 0.0
    for k, f in enumerate(frames):
        ts = float(getattr(f, "timestamp", 0.0))
        now = time.perf_counter()
        if t_wall0 is None:
            t_wall0, t_frame0 = now, ts
        due = (ts - t_frame0) if rate_hz is None else k / rate_hz
        wait = t_wall0 + due - now
        if wait > 0:
            time.sleep(wait)
        yield f


def run(
    pipeline: Pipeline,
    frames: Iterable[Any],
    *,
    poses: Callable[[Any], Any] | None = None,
    realtime: bool = False,
    rate_hz: float | None = None,
    queue_frames: int = 2,
    on_result: Callable[[StreamResult, Any], None] | None = None,
    progress: bool | None = None,
    max_frames: int | None = None,
    max_jump_m: float = 2.0,
    stop_on_interrupt: bool = False,
) -> RunStats:
    """Run ``pipeline`` over ``frames``. ``poses(frame)`` gives each frame's pose (None: the
    frame's own). With ``realtime`` the frames arrive at the sensor's pace (their timestamps, or
    ``rate_hz``) on a reader thread, and when the pipeline falls behind by more than
    ``queue_frames`` frames the oldest waiting frame is dropped and counted (a live source paces
    itself the same way); otherwise every frame is processed as fast as possible. A frame the
    pipeline rejects (bad pose, broken frame) is counted in ``bad_frames`` with its error, and the
    run goes on; consecutive poses more than ``max_jump_m`` apart are counted as pose jumps. The
    source's own counters (``frames.stats``: a capture's corrupt packets, gaps, return-mode changes)
    are copied into the stats at the end. ``on_result(result, frame)`` sees every processed frame.
    An error raised by ``poses`` itself (a trajectory that does not cover the frame) ends the run.
    ``progress``: a progress bar on stderr (None: only when stderr is a terminal).
    ``stop_on_interrupt``: Ctrl-C ends the run like the end of the source (a live sensor has no
    other end) and the stats say ``interrupted``; otherwise KeyboardInterrupt propagates."""
    from .progress import bar

    stats = RunStats()
    t0 = time.perf_counter()
    last_line = 0.0
    last_pose: list[np.ndarray] = []
    pbar = bar("stream", enabled=progress)

    def handle(k: int, frame: Any) -> None:
        nonlocal last_line
        pose = poses(frame) if poses is not None else None
        try:
            r = pipeline.process(frame, pose, index=k)
        except GlassrsError as e:
            stats.bad_frames += 1
            stats.errors.append(f"frame {k}: {e}")
            return
        stats.add(r)
        if r.pose is not None:
            if last_pose and float(np.linalg.norm(r.pose[:3, 3] - last_pose[0][:3, 3])) > max_jump_m:
                stats.pose_jumps += 1
            last_pose[:] = [np.asarray(r.pose)]
        if on_result is not None:
            on_result(r, frame)
        pbar.update(1)
        now = time.perf_counter()
        if now - last_line > 0.5:
            last_line = now
            pbar.set_postfix_str(stats.line(), refresh=False)

    src: Iterable[Any] = frames if max_frames is None else itertools.islice(frames, max_frames)
    try:
        _drive(src, handle, realtime, rate_hz, queue_frames, stats)
    except KeyboardInterrupt:
        if not stop_on_interrupt:
            raise
        stats.interrupted = True
    finally:
        pbar.close()
    stats.wall_s = time.perf_counter() - t0
    counters = getattr(frames, "stats", None)
    if isinstance(counters, dict):
        stats.source = {k: v for k, v in counters.items() if isinstance(v, (int, float, str))}
    return stats


def _drive(
    src: Iterable[Any],
    handle: Callable[[int, Any], None],
    realtime: bool,
    rate_hz: float | None,
    queue_frames: int,
    stats: RunStats,
) -> None:
    """Feed the frames to ``handle``: in order, or paced on a reader thread that drops the oldest
    waiting frame when the consumer falls behind."""
    if not realtime:
        for k, f in enumerate(src):
            handle(k, f)
    else:
        q: queue.Queue[tuple[int, Any] | None] = queue.Queue(maxsize=max(1, queue_frames))
        failure: list[BaseException] = []
        lock = threading.Lock()

        def reader() -> None:
            try:
                for k, f in enumerate(_paced(src, rate_hz)):
                    with lock:
                        while True:
                            try:
                                q.put_nowait((k, f))
                                break
                            except queue.Full:
                                try:
                                    q.get_nowait()
                                    stats.dropped += 1
                                except queue.Empty:
                                    pass
            except BaseException as e:  # handed to the caller below
                failure.append(e)
            finally:
                q.put(None)

        th = threading.Thread(target=reader, name="glassrs-reader", daemon=True)
        th.start()
        while True:
            item = q.get()
            if item is None:
                break
            handle(*item)
        th.join()
        if failure:
            raise failure[0]
