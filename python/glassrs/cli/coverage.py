"""``glassrs coverage --map map.yaml [--truth TRUE.yaml] --out DIR``: a bow-type coverage path over a
map, with the map metrics of Zhang et al. 2024 against a ground-truth map."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Plan a full-coverage path over the free space of a map (ROS map_server yaml + pgm) reachable from the
start: obstacles (and unknown cells) inflated by the robot radius, a boustrophedon cellular
decomposition, bow-type lanes along y in each cell. Writes DIR/path.tum (TUM: t x y z qx qy qz qw,
times at --speed), DIR/path.csv (x,y) and DIR/coverage.png (the map, the path in yellow, start green,
end red; with --truth, glass the map lacks in red).

With --truth (a map of the same grid where glass is occupied), prints and writes DIR/metrics.json:
GOR (known cells / all cells, %), OPN (occupied cells), CPL (path length, m), WCR (share of the path
outside the truly reachable area, %), CP (the path crosses a true obstacle or enters space cut off
behind one), and the share of the truly reachable area swept.
"""

EPILOG = """\
examples:
  glassrs coverage --map office.yaml --out cover/ --radius 0.25 --start 1.0 1.0
  glassrs coverage --map fixed/map.yaml --truth office_true.yaml --out cover_fixed/
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "coverage",
        help="bow-type coverage path over a map; GOR/OPN/CPL/WCR/CP against a true map",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--map", required=True, metavar="MAP.yaml", help="map to plan on (map_server yaml)")
    p.add_argument("--truth", default=None, metavar="TRUE.yaml", help="ground-truth map of the same grid")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--radius", type=float, default=0.2, metavar="M", help="robot radius (0.2 m)")
    p.add_argument("--spacing", type=float, default=None, metavar="M", help="lane spacing (2 × radius)")
    p.add_argument("--start", nargs=2, type=float, default=None, metavar=("X", "Y"), help="start (world)")
    p.add_argument("--speed", type=float, default=0.3, metavar="M/S", help="speed for the TUM times (0.3)")
    p.add_argument(
        "--unknown-free", action="store_true", help="plan through unknown cells (default: obstacles)"
    )
    p.add_argument("--scale", type=int, default=2, metavar="PX", help="picture pixels per cell (2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import coverage as gc
    from ..maps import load_map

    grid = load_map(args.map)
    truth = load_map(args.truth) if args.truth else None
    path = gc.plan(
        grid,
        robot_radius=args.radius,
        lane_spacing=args.spacing,
        start=None if args.start is None else (args.start[0], args.start[1]),
        unknown_is_obstacle=not args.unknown_free,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path.save(out / "path.tum", speed=args.speed)
    path.save(out / "path.csv")
    gc.render(grid, path, out / "coverage.png", scale=args.scale, truth=truth)
    print(
        f"{args.map}: {path.cells} cells, {path.reachable_cells} reachable cells, {len(path.xy)} waypoints, "
        f"{path.length:.2f} m from ({path.start[0]:.2f}, {path.start[1]:.2f}) to "
        f"({path.end[0]:.2f}, {path.end[1]:.2f}); wrote {out}/path.tum, path.csv, coverage.png"
    )
    if truth is not None:
        m = gc.evaluate(
            path, grid, truth, robot_radius=args.radius, unknown_is_obstacle=not args.unknown_free
        )
        (out / "metrics.json").write_text(json.dumps(m, indent=1))
        print(
            f"GOR {m['GOR']:.2f} %  OPN {m['OPN']}  CPL {m['CPL']:.2f} m  WCR {m['WCR']:.2f} %  "
            f"CP {'+' if m['CP'] else '-'}  (coverage {m['coverage']:.1f} % of the truly reachable area, "
            f"{m['collision_m']:.2f} m over true obstacles)"
        )
    return 0
