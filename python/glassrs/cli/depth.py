"""``glassrs depth repair DEPTH --mask MASK --out OUT``: depth repair inside a glass mask."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

DESCRIPTION = """\
Repair a depth image inside a glass mask: small holes get the median of their valid neighbours, every
pixel of the mask the depths of the nearest valid pixels left / right / up / down outside it, weighted
by distance (Zhang et al. 2024, Eq. 4). Depth seen through glass is wrong, so by default the whole
mask is refilled (--keep-glass-depth refills only its holes).

DEPTH and OUT: a 16-bit PNG (millimetres), a float EXR (metres, as ClearGrasp writes; needs the
OpenEXR package) or a .npy array; OUT may be of another kind than DEPTH (PNG ↔ EXR converts mm ↔ m).
MASK: an image (or .npy), non-zero inside glass, of the depth's size.
"""

EPILOG = """\
examples:
  glassrs depth repair frame-depth.png --mask frame-mask.png --out frame-repaired.png
  glassrs depth repair 000123-transparent-depth-img.exr --mask 000123-mask.png --out repaired.exr
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "depth",
        help="depth-camera tools (repair inside glass masks)",
        description="Depth-camera tools.",
    )
    dsub = p.add_subparsers(dest="depth_command", metavar="ACTION")
    r = dsub.add_parser(
        "repair",
        help="fill the depth inside a glass mask (Eq. 4) and small holes (median)",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("depth", metavar="DEPTH", help="depth image: .png (16-bit), .exr or .npy")
    r.add_argument("--mask", required=True, metavar="MASK", help="glass mask image, non-zero = glass")
    r.add_argument("--out", required=True, metavar="OUT", help="output .png / .exr / .npy")
    r.add_argument(
        "--median-max-hole",
        type=int,
        default=64,
        metavar="PX",
        help="holes up to PX pixels are median-filled (default 64; 0 = off)",
    )
    r.add_argument(
        "--keep-glass-depth",
        action="store_true",
        help="keep the valid depths inside the mask; refill only its holes",
    )
    r.add_argument("--margin", type=int, default=0, metavar="PX", help="dilate the mask by PX pixels first")
    r.add_argument(
        "--max-search",
        type=int,
        default=0,
        metavar="PX",
        help="ignore boundary depths farther than PX pixels (default 0 = no limit)",
    )
    r.set_defaults(func=run_repair)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def run_repair(args: argparse.Namespace) -> int:
    from .. import depth as gd
    from ..errors import InputError

    d = gd.read_depth(args.depth)
    m = gd.read_mask(args.mask)
    if m.shape != d.shape:
        raise InputError(f"--mask: expected the depth's size {d.shape}, got {m.shape}")
    out, st = gd.repair(
        d,
        m,
        median_max_hole_px=args.median_max_hole,
        replace_glass_depth=not args.keep_glass_depth,
        mask_margin_px=args.margin,
        max_search_px=args.max_search,
        return_stats=True,
    )
    gd.write_depth(args.out, out)
    holes_before = int(np.count_nonzero(~(np.isfinite(d) & (d > 0))))
    holes_after = int(np.count_nonzero(~(np.isfinite(out) & (out > 0))))
    print(
        f"{args.depth}: {d.shape[1]}×{d.shape[0]} {d.dtype}, mask {int(m.sum())} px; "
        f"median-filled {st['median_filled']} px, mask filled {st['void_filled']}/{st['void_pixels']} px; "
        f"holes {holes_before} → {holes_after}; wrote {args.out}"
    )
    return 0
