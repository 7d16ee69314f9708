"""``glassrs eval``: score a detector on scene families drawn by seed (the judge).

Every scene goes through the real packet path (simulate → encode → decode → detect) and is scored
against the simulator's truth; the table gives, per family and pooled, the point level
(through-glass and glass-surface returns detected, other returns rejected, returns flagged, RMSD
of corrected ranges), the glass level (R_f, R_g, R_c) and the grid level (true glass cells occupied,
free cells wrongly occupied). Seeds 0–99 tune, seeds ≥ 1000 report.

``--mapfix`` scores the camera path instead (a 2-D LiDAR map, depth repair inside the glass masks,
map supplementation, coverage planning): per family and pooled, the coverage metrics on the LiDAR
map and on the supplemented map against the true map.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from . import _common


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="score a detector on scene families of real buildings (per family and pooled)",
        description="Score a detection method on simulated buildings drawn by seed from scene families, "
        "through the real packet path, against the simulator's ground truth. Seeds 0-99 are for "
        "tuning, seeds >= 1000 for reporting. --list-families prints the families. --mapfix scores "
        "the map repair from depth images (WCR, CP, ... before and after) instead of a detector.",
    )
    p.add_argument("--method", default=None, help="detection method of the registry (default ring)")
    p.add_argument("--families", default="all", help="comma list of families, or 'all' (default)")
    p.add_argument(
        "--seeds", default="1000-1019", help="seeds A-B (inclusive), A, or a comma list (default 1000-1019)"
    )
    p.add_argument(
        "--frames",
        type=_common.positive_int,
        default=None,
        help="frames per scene (default 40 = 4 s at 10 Hz)",
    )
    p.add_argument("--sensor", default=None, help="VLP-16 (default) or RS-16")
    p.add_argument(
        "--return-mode",
        default=None,
        help="strongest (default), last or dual (both echoes; layer 0 scored)",
    )
    p.add_argument("--config", metavar="CONFIG", help="the method's config file (JSON / TOML)")
    p.add_argument(
        "--workers", type=_common.positive_int, default=None, help="processes (default: one per core)"
    )
    p.add_argument("--no-grid", action="store_true", help="skip the grid-level metrics (faster)")
    p.add_argument("--json", type=Path, metavar="OUT.json", help="write the tables and every scene's counts")
    p.add_argument("--list-families", action="store_true", help="print the families, one per line")
    p.add_argument(
        "--mapfix",
        action="store_true",
        help="score the map repair from depth images (LiDAR map -> supplemented map, coverage metrics)",
    )
    _common.add_progress_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import sim
    from ..detect import load_config, methods
    from ..eval import RETURN_MODES, SENSORS, evaluate, parse_seeds

    if args.list_families:
        flanked = set(sim.flanked_families())
        for name in sim.family_names():
            print(f"{name}{'  (flanked)' if name in flanked else ''}")
        return 0
    names = sim.family_names()
    fams = names if args.families == "all" else [f.strip() for f in args.families.split(",") if f.strip()]
    bad = [f for f in fams if f not in names]
    if bad or not fams:
        raise InputError(f"--families: expected 'all' or names among {names}, got {args.families!r}")
    seeds = parse_seeds(args.seeds, "--seeds")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: expected ≥ 1, got {args.workers}")
    if args.mapfix:
        return _mapfix(args, fams, seeds)
    if args.method is None:
        args.method = "ring"
    reg = methods()
    if args.method not in reg:
        raise InputError(f"--method: expected one of {sorted(reg)}, got {args.method!r}")
    args.frames = 40 if args.frames is None else args.frames
    args.sensor = "VLP-16" if args.sensor is None else args.sensor
    args.return_mode = "strongest" if args.return_mode is None else args.return_mode
    if args.frames < 1:
        raise InputError(f"--frames: expected an integer ≥ 1, got {args.frames}")
    if args.sensor not in SENSORS:
        raise InputError(f"--sensor: expected one of {list(SENSORS)}, got {args.sensor!r}")
    if args.return_mode not in RETURN_MODES:
        raise InputError(f"--return-mode: expected one of {list(RETURN_MODES)}, got {args.return_mode!r}")
    config = dict(load_config(args.config, args.method)) if args.config else None
    json_out = _common.output_file(args.json, ".json", "--json") if args.json else None  # before the work
    report = evaluate(
        args.method,
        fams,
        seeds,
        frames=args.frames,
        sensor=args.sensor,
        config=config,
        workers=args.workers,
        grid=not args.no_grid,
        return_mode=args.return_mode,
        progress=_common.progress_enabled(args),
    )
    print(report.table())
    if json_out is not None:
        report.save_json(json_out)
        print(f"wrote {json_out}", file=sys.stderr)
    return 1 if report.errors else 0


def _mapfix(args: argparse.Namespace, fams: list[str], seeds: list[int]) -> int:
    from ..mapfix_eval import evaluate

    given = [
        opt
        for opt, v in (
            ("--method", args.method),
            ("--frames", args.frames),
            ("--sensor", args.sensor),
            ("--return-mode", args.return_mode),
            ("--config", args.config),
        )
        if v is not None
    ] + (["--no-grid"] if args.no_grid else [])
    if given:
        raise InputError(
            f"--mapfix: {', '.join(given)} belong to a detector's evaluation, not the map repair's"
        )
    json_out = _common.output_file(args.json, ".json", "--json") if args.json else None
    report = evaluate(fams, seeds, workers=args.workers, progress=_common.progress_enabled(args))
    print(report.table())
    if json_out is not None:
        report.save_json(json_out)
        print(f"wrote {json_out}", file=sys.stderr)
    return 1 if report.errors else 0
