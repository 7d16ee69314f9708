"""``glassrs mapfix --map map.yaml --rgbd SOURCE [--masks DIR | --seg MODEL] --out DIR``: supplement a
LiDAR map with the glass a depth camera saw."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

DESCRIPTION = """\
Supplement a LiDAR map (ROS map_server yaml + pgm) with depth images of the glass it missed
(Zhang et al. 2024, §3.3): each depth image is repaired inside its glass mask (Eq. 4), reduced to a
planar scan (a height band, the nearest point per bearing) and merged with the map along each
bearing: when the camera's obstacle and the map's differ by more than ε the nearer is kept, else their
distances are fused, d = ρ·d_lidar + (1 − ρ)·d_camera (Eq. 6). Only obstacles are added: depth holes
are unknown, never free. Writes DIR/map.yaml + map.pgm and DIR/mapfix.json (the counts).

SOURCE is a folder:
  camera.yaml   fx, fy, cx, cy, width, height (or xres, yres as ClearGrasp writes); optional
                depth_scale (m per unit of integer depth images, default 0.001)
  poses.txt     TUM rows "t tx ty tz qx qy qz qw", one per depth image in name order: camera → map,
                x along the optical axis (ROS body axes); --optical for z along it (TUM RGB-D)
  depth/        depth images: 16-bit PNG (mm), EXR (m) or .npy
  rgb/          colour images of the same names (only for --seg)
Masks (non-zero = glass) come from --masks DIR (files of the depth images' names, any image or
.npy extension), or from a trained EBLCNet checkpoint with --seg MODEL (needs glassrs[torch]).
"""

EPILOG = """\
examples:
  glassrs mapfix --map office.yaml --rgbd run1/ --masks run1/masks --out fixed/
  glassrs mapfix --map office.yaml --rgbd run1/ --seg eblcnet.pt --out fixed/
  glassrs coverage --map fixed/map.yaml --truth office_true.yaml --out cover/
"""

_DEPTH_EXT = (".png", ".exr", ".npy")
_MASK_EXT = (".png", ".npy", ".jpg", ".bmp", ".tif", ".tiff")


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "mapfix",
        help="add the glass seen by a depth camera to a LiDAR map (depth repair + Eq. 6 fusion)",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--map", required=True, metavar="MAP.yaml", help="the LiDAR map (map_server yaml)")
    p.add_argument("--rgbd", required=True, metavar="SOURCE", help="RGB-D folder (see above)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--masks", metavar="DIR", help="glass masks, one per depth image (same names)")
    g.add_argument("--seg", metavar="MODEL", help="EBLCNet checkpoint: masks from SOURCE/rgb")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--optical", action="store_true", help="poses are of the optical frame (z forward)")
    p.add_argument("--z-band", nargs=2, type=float, default=(0.05, 2.0), metavar=("ZMIN", "ZMAX"))
    p.add_argument("--max-range", type=float, default=4.0, metavar="M", help="camera range used (4 m)")
    p.add_argument("--epsilon", type=float, default=0.1, metavar="M", help="ε of Eq. 6 (0.1 m)")
    p.add_argument("--rho", type=float, default=0.5, help="ρ, the LiDAR's weight in Eq. 6 (0.5)")
    p.add_argument("--threshold", type=float, default=0.5, help="--seg: probability threshold (0.5)")
    p.set_defaults(func=run)


# optical (x right, y down, z forward) → body (x forward, y left, z up): columns are the body axes
_OPTICAL_TO_BODY = np.array(
    [[0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0, 0, 0, 1.0]]
)


def _files(folder: Path, exts: tuple[str, ...], what: str) -> list[Path]:
    from ..errors import InputError

    if not folder.is_dir():
        raise InputError(f"{what}: expected a folder, got {folder}")
    fs = sorted(f for f in folder.iterdir() if f.suffix.lower() in exts)
    if not fs:
        raise InputError(f"{what}: no {'/'.join(exts)} files in {folder}")
    return fs


def _match(folder: Path, stem: str, exts: tuple[str, ...], what: str) -> Path:
    from ..errors import InputError

    for e in exts:
        for cand in (folder / f"{stem}{e}", folder / f"{stem}-mask{e}", folder / f"{stem}_mask{e}"):
            if cand.is_file():
                return cand
    raise InputError(f"{what}: no file for the depth image {stem!r} in {folder}")


def run(args: argparse.Namespace) -> int:
    import yaml

    from .. import depth as gd
    from ..errors import InputError, SourceError
    from ..maps import load_map
    from ..trajectory import read_tum
    from ._common import output_dir

    out = output_dir(args.out)  # before the work

    src = Path(args.rgbd)
    grid = load_map(args.map)
    cam_yaml = src / "camera.yaml"
    camera = gd.CameraModel.from_yaml(cam_yaml)
    try:
        spec = yaml.safe_load(cam_yaml.read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise SourceError(f"reading {cam_yaml}: {e}") from e
    scale = float(spec.get("depth_scale", 0.001)) if isinstance(spec, dict) else 0.001
    depths = _files(src / "depth", _DEPTH_EXT, "--rgbd depth/")
    _, poses = read_tum(src / "poses.txt")
    if len(poses) != len(depths):
        raise InputError(
            f"--rgbd: expected one pose per depth image, got {len(poses)} poses for {len(depths)} images"
        )
    seg = None
    if args.seg:
        try:
            from ..seg.segmenter import Segmenter
        except ImportError as e:
            raise SourceError(f"--seg needs the torch extra (pip install 'glassrs[torch]'): {e}") from e
        seg = Segmenter.load(args.seg)
    scans = []
    per_image = []
    from ..progress import bar

    pbar = bar("mapfix", total=len(depths), unit="image")
    for f, pose in zip(depths, np.asarray(poses), strict=True):
        pbar.update(1)
        d = gd.read_depth(f)
        if seg is not None:
            rgb_path = _match(src / "rgb", f.stem, (".png", ".jpg", ".jpeg"), "--rgbd rgb/")
            from PIL import Image

            with Image.open(rgb_path) as im:
                rgb = np.asarray(im.convert("RGB"))
            mask = seg.predict(rgb) > args.threshold
        else:
            mask = gd.read_mask(_match(Path(args.masks), f.stem, _MASK_EXT, "--masks"))
        if mask.shape != d.shape:
            raise InputError(f"mask of {f.name}: expected the depth's size {d.shape}, got {mask.shape}")
        rep = gd.repair(d, mask)
        if args.optical:
            pose = pose @ _OPTICAL_TO_BODY
        s = gd.to_scan(
            rep,
            camera,
            pose,
            z_min=args.z_band[0],
            z_max=args.z_band[1],
            range_max=args.max_range,
            depth_scale=scale if np.issubdtype(rep.dtype, np.integer) else 1.0,
        )
        scans.append(s)
        per_image.append(
            {"image": f.name, "glass_px": int(mask.sum()), "bearings": int(np.isfinite(s.ranges).sum())}
        )
    pbar.close()
    fixed, counts = gd.supplement(grid, scans, epsilon=args.epsilon, rho=args.rho, max_range=args.max_range)
    fixed.save(out / "map.yaml")
    report = {"map": str(args.map), "images": len(depths), **counts, "per_image": per_image}
    (out / "mapfix.json").write_text(json.dumps(report, indent=1))
    occ0, occ1 = int(grid.occupied.sum()), int(fixed.occupied.sum())
    print(
        f"{len(depths)} depth images: {counts.get('readings', 0)} bearings with depth, "
        f"{counts.get('camera_nearer', 0)} nearer than the map, {counts.get('fused', 0)} fused, "
        f"{counts.get('lidar_nearer', 0)} behind the map's obstacle; occupied cells {occ0} → {occ1}; "
        f"wrote {out / 'map.yaml'}"
    )
    return 0
