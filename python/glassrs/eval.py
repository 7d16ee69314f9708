"""The judge: every detector scored the same way on scene families drawn by seed.

Protocol, per (family, seed): draw the building (:func:`glassrs.sim.family`), simulate ``frames``
frames along its walk with its physics, **encode them to sensor packets and decode them back**
(the real packet path, quantisation included), run the detector on the decoded frames in order,
with the true poses, and score it against the simulator's truth with :mod:`glassrs.metrics`
(point, glass and grid level). Scenes run in a process pool (one process per core, the
simulator single-threaded in each); a detector that raises on a scene is reported with the family
and the seed, and the other scenes go on.

Seeds 0–99 are for tuning, seeds ≥ 1000 for reporting: every published figure comes from
reporting seeds.

::

    from glassrs.eval import evaluate
    report = evaluate("ring", ["curtain_wall", "glass_door"], range(1000, 1020))
    print(report.table())
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from . import sim as _sim
from .errors import InputError
from .metrics import Counts, frame_counts, grid_counts, rates, truth_points

__all__ = [
    "EvalReport",
    "SceneResult",
    "TUNING_SEEDS",
    "REPORTING_SEEDS",
    "evaluate",
    "parse_seeds",
    "run_scene",
]

#: Seeds for tuning thresholds, and the first of the seeds for reporting figures.
TUNING_SEEDS = range(0, 100)
REPORTING_SEEDS = range(1000, 1020)
SENSORS = ("VLP-16", "RS-16")
RETURN_MODES = ("strongest", "last", "dual")
#: The grid level maps every GRID_EVERY-th frame (0.2 s apart at 10 Hz: the walk moves 6–30 cm).
GRID_EVERY = 2

#: A detector: a registry name, or a picklable zero-argument factory of a detector object.
MethodLike = str | Callable[[], Any]


@dataclass
class SceneResult:
    """The score of one (family, seed); ``error`` holds the detector's exception if it raised."""

    family: str
    seed: int
    frames: int
    counts: Counts
    seconds: float
    error: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "family": self.family,
            "seed": self.seed,
            "frames": self.frames,
            "seconds": self.seconds,
            "error": self.error,
            "counts": self.counts.as_dict(),
            "rates": rates(self.counts),
        }


_COLUMNS = (
    ("through_glass_detected", "thru det %", 100.0, "{:.1f}"),
    ("glass_surface_detected", "surf det %", 100.0, "{:.1f}"),
    ("other_rejected", "other rej %", 100.0, "{:.2f}"),
    ("flagged", "flagged %", 100.0, "{:.2f}"),
    ("rmsd_m", "RMSD m", 1.0, "{:.4f}"),
    ("R_f", "R_f %", 100.0, "{:.1f}"),
    ("R_g", "R_g %", 100.0, "{:.1f}"),
    ("R_c", "R_c %", 100.0, "{:.1f}"),
    ("glass_cells_occupied", "glass cells %", 100.0, "{:.1f}"),
    ("free_cells_occupied", "free->occ %", 100.0, "{:.2f}"),
)


@dataclass
class EvalReport:
    """All scene results of one evaluation, with per-family and pooled tables."""

    method: str
    sensor: str
    frames: int
    families: list[str]
    seeds: list[int]
    results: list[SceneResult] = field(default_factory=list)
    seconds: float = 0.0
    return_mode: str = "strongest"

    @property
    def errors(self) -> list[SceneResult]:
        """The scenes on which the detector raised."""
        return [r for r in self.results if r.error is not None]

    def per_family(self) -> dict[str, Counts]:
        """Summed counts per family (scenes that raised left out), in the order of ``families``."""
        out = {f: Counts() for f in self.families}
        for r in self.results:
            if r.error is None:
                out[r.family] = out[r.family] + r.counts
        return out

    def pooled(self, families: Iterable[str] | None = None) -> Counts:
        """Counts summed over ``families`` (all by default)."""
        keep = set(self.families if families is None else families)
        total = Counts()
        for f, c in self.per_family().items():
            if f in keep:
                total = total + c
        return total

    def rows(self) -> list[tuple[str, int, Counts]]:
        """(name, scenes, counts) per family, then the flanked families pooled (when more than one
        is in the run) and everything pooled."""
        n = {f: 0 for f in self.families}
        for r in self.results:
            if r.error is None:
                n[r.family] += 1
        rows = [(f, n[f], c) for f, c in self.per_family().items()]
        flanked = [f for f in self.families if f in _sim.flanked_families()]
        if len(flanked) > 1:
            rows.append(("flanked (pooled)", sum(n[f] for f in flanked), self.pooled(flanked)))
        if len(self.families) > 1:
            rows.append(("all (pooled)", sum(n.values()), self.pooled()))
        return rows

    def table(self) -> str:
        """The per-family and pooled table as text."""
        head = ["family", "scenes", "frames"] + [c[1] for c in _COLUMNS]
        lines = []
        for name, scenes, c in self.rows():
            r = rates(c)
            cells = [name, str(scenes), str(c.frames)]
            for key, _, scale, fmt in _COLUMNS:
                v = r[key]
                cells.append("—" if not np.isfinite(v) else fmt.format(v * scale))
            lines.append(cells)
        out = [
            f"method {self.method} · sensor {self.sensor} ({self.return_mode}) · {self.frames} frames a "
            f"scene · seeds {_seed_text(self.seeds)} · {self.seconds:.1f} s",
            *text_table(head, lines),
        ]
        for e in self.errors:
            out.append(f"error in {e.family} seed {e.seed}: {e.error.splitlines()[-1] if e.error else ''}")
        return "\n".join(out)

    def as_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "sensor": self.sensor,
            "return_mode": self.return_mode,
            "frames": self.frames,
            "families": self.families,
            "seeds": self.seeds,
            "seconds": self.seconds,
            "table": [
                {"family": name, "scenes": s, "counts": c.as_dict(), "rates": rates(c)}
                for name, s, c in self.rows()
            ],
            "scenes": [r.as_dict() for r in self.results],
            "errors": [{"family": e.family, "seed": e.seed, "error": e.error} for e in self.errors],
        }

    def save_json(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`as_dict` as JSON (shares of empty groups, NaN, as null)."""
        Path(path).write_text(json.dumps(_no_nan(self.as_dict()), indent=1, allow_nan=False) + "\n")


def text_table(head: list[str], rows: list[list[str]]) -> list[str]:
    """The lines of a plain-text table: the head, a rule, the rows; the first column left-aligned,
    the others right-aligned."""
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]

    def fmt_row(cells: list[str]) -> str:
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        )

    return [fmt_row(head), fmt_row(["-" * w for w in widths]), *(fmt_row(c) for c in rows)]


def _no_nan(v: Any) -> Any:
    if isinstance(v, float) and not np.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _no_nan(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_no_nan(x) for x in v]
    return v


def _seed_text(seeds: Sequence[int]) -> str:
    s = sorted(seeds)
    if s and s == list(range(s[0], s[-1] + 1)):
        return f"{s[0]}-{s[-1]}" if len(s) > 1 else str(s[0])
    return ",".join(map(str, s))


def parse_seeds(text: str, what: str = "seeds") -> list[int]:
    """Seeds from ``"A-B"`` (inclusive), ``"A"`` or a comma list of those."""
    out: list[int] = []
    for part in str(text).split(","):
        p = part.strip()
        try:
            if "-" in p[1:]:
                a, b = p.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise InputError(f"{what}: expected a range A-B with A ≤ B, got {p!r} (an empty range)")
                out.extend(range(lo, hi + 1))
            else:
                out.append(int(p))
        except ValueError:
            raise InputError(f"{what}: expected A-B, A or a comma list of them, got {text!r}") from None
    if not out:
        raise InputError(f"{what}: expected at least one seed, got {text!r}")
    if min(out) < 0:
        raise InputError(f"{what}: expected seeds ≥ 0, got {min(out)}")
    return out


def _check_families(families: Iterable[str] | str) -> list[str]:
    names = _sim.family_names()
    if isinstance(families, str):
        fams = names if families == "all" else [f.strip() for f in families.split(",") if f.strip()]
    else:
        fams = list(families)
    if not fams:
        raise InputError(f"families: expected names among {names} or 'all', got none")
    bad = [f for f in fams if f not in names]
    if bad:
        raise InputError(f"families: expected names among {names} or 'all', got unknown {bad}")
    return list(dict.fromkeys(fams))


def _make_detector(method: MethodLike, config: dict[str, Any] | None) -> Any:
    if isinstance(method, str):
        from .detect import get

        return get(method, config)
    return method()


def _decode(frames: Sequence[Any], sensor: str) -> list[Any]:
    """The frames through the sensor's packets and back; one decoded frame per simulated one (the
    decoder's stubs of a few columns at the frame seams dropped)."""
    dec = _core.PacketDecoder(sensor)
    out: list[Any] = []
    for f in frames:
        for pk in _core.encode_packets(f, sensor):
            out += dec.push(pk, float(f.timestamp))
    out += dec.finish()
    c = frames[0].columns if frames else 0
    full = [f for f in out if f.columns >= c]
    if len(full) != len(frames):
        raise InputError(f"packet path: expected {len(frames)} decoded frames, got {len(full)}")
    return full


def run_scene(
    method: MethodLike,
    family: str,
    seed: int,
    frames: int = 40,
    sensor: str = "VLP-16",
    config: dict[str, Any] | None = None,
    grid: bool = True,
    return_mode: str = "strongest",
) -> SceneResult:
    """Score ``method`` on one (family, seed) (see the module's protocol). Errors of the
    simulator or the inputs raise; an error of the detector is returned in ``error``. In dual
    return mode the frames carry both echoes and layer 0 (the strongest) is scored."""
    t0 = time.perf_counter()
    fam = _sim.family(family, seed)
    sim_frames, truth = fam.simulate(sensor, frames=frames, return_mode=return_mode)
    decoded = _decode(sim_frames, sensor)
    c = truth.labels.shape[2]
    try:
        det = _make_detector(method, config)
        dets = [det.detect(f, p) for f, p in zip(decoded, truth.poses, strict=True)]
    except Exception:
        return SceneResult(
            family, seed, frames, Counts(), time.perf_counter() - t0, error=traceback.format_exc(limit=4)
        )
    counts = Counts()
    corrected, ends, on_pane = [], [], []
    for i, d in enumerate(dets):
        counts = counts + frame_counts(
            np.asarray(d.labels)[:, :c],
            np.asarray(d.range_m)[:, :c],
            truth.labels[i],
            truth.range_m[i],
            truth.glass_range_m[i],
            truth.pane_id[i],
        )
        if grid and i % GRID_EVERY == 0:
            corrected.append(tuple(np.asarray(a)[:, :c] for a in (d.x, d.y, d.z)))
            s = sim_frames[i]
            pts, op = truth_points(
                s.x, s.y, s.z, truth.labels[i], truth.glass_range_m[i], truth.true_range_m[i]
            )
            ends.append(pts)
            on_pane.append(op)
    if grid:
        counts = counts + grid_counts(corrected, ends, on_pane, list(truth.poses[::GRID_EVERY]))
    return SceneResult(family, seed, frames, counts, time.perf_counter() - t0)


def _init_worker(parent: int) -> None:
    # one process per core: keep the simulator's thread pool to one thread
    os.environ["RAYON_NUM_THREADS"] = "1"
    _exit_with_parent(parent)


def _exit_with_parent(parent: int, poll_s: float = 1.0) -> None:
    """In a worker process: exit as soon as ``parent``, the process that started it, is gone
    (killed, say; perhaps already before this worker got here), instead of waiting forever for
    work that will not come."""
    import threading

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _job(args: tuple[Any, ...]) -> SceneResult:
    return run_scene(*args)


def evaluate(
    method: MethodLike,
    families: Iterable[str] | str = "all",
    seeds: Iterable[int] | str = REPORTING_SEEDS,
    frames: int = 40,
    sensor: str = "VLP-16",
    *,
    config: dict[str, Any] | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    grid: bool = True,
    return_mode: str = "strongest",
) -> EvalReport:
    """Score ``method`` (a registry name, or a picklable factory of detectors) on every
    (family, seed). ``workers``: processes (default: one per core; 1 runs in this process).
    ``progress``: a progress bar on stderr (None: only when stderr is a terminal); a scene that
    fails is reported there too."""
    fams = _check_families(families)
    seed_list = parse_seeds(seeds) if isinstance(seeds, str) else [int(s) for s in seeds]
    if not seed_list:
        raise InputError("seeds: expected at least one seed, got an empty range")
    if any(s < 0 for s in seed_list):
        raise InputError(f"seeds: expected seeds ≥ 0, got {min(seed_list)}")
    if not isinstance(frames, (int, np.integer)) or int(frames) < 1:
        raise InputError(f"frames: expected an integer ≥ 1, got {frames!r}")
    if sensor not in SENSORS:
        raise InputError(f"sensor: expected one of {list(SENSORS)}, got {sensor!r}")
    if return_mode not in RETURN_MODES:
        raise InputError(f"return_mode: expected one of {list(RETURN_MODES)}, got {return_mode!r}")
    name = method if isinstance(method, str) else getattr(method, "__name__", repr(method))
    if isinstance(method, str):
        _make_detector(method, config)  # an unknown method or a bad config fails here, once
    jobs = [(method, f, s, int(frames), sensor, config, grid, return_mode) for f in fams for s in seed_list]
    report = EvalReport(str(name), sensor, int(frames), fams, seed_list, return_mode=return_mode)
    t0 = time.perf_counter()
    n = len(jobs)
    nw = min(workers or os.cpu_count() or 1, n)

    from .progress import bar

    pbar = bar(f"eval {name}", total=n, enabled=progress, unit="scene")

    def note(k: int, r: SceneResult) -> None:
        pbar.update(1)
        pbar.set_postfix_str(f"{r.family} seed {r.seed}", refresh=False)
        if r.error and progress is not False:
            pbar.write(f"{r.family} seed {r.seed}: ERROR {r.error}", file=sys.stderr)

    try:
        _run_jobs(jobs, nw, report, note)
    finally:
        pbar.close()
    order = {(f, s): i for i, (_, f, s, *_) in enumerate(jobs)}
    report.results.sort(key=lambda r: order[(r.family, r.seed)])
    report.seconds = time.perf_counter() - t0
    return report


def _run_jobs(jobs: list[Any], nw: int, report: EvalReport, note: Any) -> None:
    if nw <= 1:
        for k, j in enumerate(jobs, 1):
            r = _job(j)
            report.results.append(r)
            note(k, r)
    else:
        with ProcessPoolExecutor(
            max_workers=nw, mp_context=get_context("spawn"), initializer=_init_worker, initargs=(os.getpid(),)
        ) as ex:
            futs = [ex.submit(_job, j) for j in jobs]
            for k, fu in enumerate(as_completed(futs), 1):
                r = fu.result()
                report.results.append(r)
                note(k, r)
