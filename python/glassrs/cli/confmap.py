"""``glassrs confmap``: glass confidence maps from 2-D laser scans (Jiang et al.).

- ``samples SCANS --poses TUM --glass-map GLASS.yaml --map MAP.yaml --out S.npz``: labelled
  (I, θ, d) samples of a capture;
- ``train S.npz --out MODEL.safetensors``: the classifier (torch; 80/20 protocol);
- ``build SCANS --poses TUM --map MAP.yaml --model MODEL --out DIR``: ``confidence.npz``,
  ``confidence.png``, a glass-aware ``map.yaml`` + pgm and a nav2 ``keepout.yaml`` + pgm;
- ``simulate SCENE --out DIR``: a simulated capture with its true maps (the inputs above).
"""

from __future__ import annotations

import argparse
import json
import sys
import zlib
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "confmap",
        help="glass confidence maps from 2-D laser scans (samples, train, build, simulate)",
        description="Glass confidence maps (Jiang et al.): an (intensity, incidence, range) classifier "
        "of laser returns and the grid map of glass probabilities built from it.",
    )
    s = p.add_subparsers(dest="confmap_command", metavar="STEP")

    a = s.add_parser("samples", help="labelled (I, θ, d) samples of a capture")
    a.add_argument("scans", type=Path, help="scans (.npz) or a bag of sensor_msgs/LaserScan")
    a.add_argument("--poses", type=Path, required=True, help="TUM trajectory of the scanner")
    a.add_argument("--map", type=Path, required=True, help="map_server yaml of the occupancy map")
    a.add_argument("--glass-map", type=Path, required=True, help="map_server yaml, glass cells occupied")
    a.add_argument("--out", type=Path, required=True, help="samples .npz")
    a.add_argument("--topic", help="LaserScan topic of a bag")
    a.add_argument("--tolerance", type=float, default=0.05, help="noise removal, m (default 0.05)")
    a.set_defaults(func=run_samples)

    ls = s.add_parser(
        "lidar-samples",
        help="labelled (I, θ, d) samples of 16-line frames of the simulator's scene families",
        description="Samples for the per-point classifier of 16-line frames (glassrs detect --method "
        "confmap): the frames of each (family, seed) walk, through the packet path, labelled by the "
        "simulator's truth (1: the pane's own returns). Tune on seeds 0-99 only.",
    )
    ls.add_argument("--families", default="all", help="comma list of families, or 'all' (default)")
    ls.add_argument("--seeds", default="0-19", help="seed range A-B or list (default 0-19: tuning seeds)")
    ls.add_argument("--frames", type=int, default=20, help="frames per walk (default 20)")
    ls.add_argument("--sensor", choices=("VLP-16", "RS-16"), default="VLP-16")
    ls.add_argument("--out", type=Path, required=True, help="samples .npz")
    ls.set_defaults(func=run_lidar_samples)

    t = s.add_parser("train", help="train the classifier (needs torch)")
    t.add_argument("samples", type=Path, nargs="+", help="samples .npz (one or more)")
    t.add_argument("--out", type=Path, required=True, help="weights .safetensors")
    t.add_argument("--epochs", type=int, default=20)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--max-samples", type=int, default=200_000, help="random subset size (default 200000)")
    t.set_defaults(func=run_train)

    b = s.add_parser("build", help="build the glass confidence map")
    b.add_argument("scans", type=Path, help="scans (.npz) or a bag of sensor_msgs/LaserScan")
    b.add_argument("--poses", type=Path, required=True, help="TUM trajectory of the scanner")
    b.add_argument("--map", type=Path, required=True, help="map_server yaml of the occupancy map")
    b.add_argument("--model", type=Path, required=True, help="weights .safetensors")
    b.add_argument("--out", type=Path, required=True, help="output folder")
    b.add_argument("--topic", help="LaserScan topic of a bag")
    b.add_argument("--fusion", choices=["mean", "bayes"], default="mean")
    b.add_argument("--tolerance", type=float, default=0.05, help="noise removal, m (default 0.05)")
    b.add_argument("--glass-map", type=Path, help="true glass map: also print the grid-level scores")
    b.set_defaults(func=run_build)

    m = s.add_parser("simulate", help="a simulated capture and its true maps")
    m.add_argument("scene", help="built-in scene (see glassrs sim --list) or scene file")
    m.add_argument("--out", type=Path, required=True, help="output folder")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--every", type=int, default=1, help="keep every n-th scan of the 40 Hz stream")
    m.add_argument("--resolution", type=float, default=0.05)
    m.set_defaults(func=run_simulate)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _inputs(args: argparse.Namespace):  # noqa: ANN202
    from ..confmap import load_scans
    from ..maps import load_map
    from ..trajectory import read_tum

    scans = load_scans(args.scans, topic=args.topic)
    times, poses = read_tum(args.poses)
    return scans, times, poses, load_map(args.map)


def run_samples(args: argparse.Namespace) -> int:
    from ..confmap import extract_samples
    from ..maps import load_map

    scans, times, poses, m = _inputs(args)
    s = extract_samples(scans, times, poses, m, load_map(args.glass_map), tolerance_m=args.tolerance)
    np.savez_compressed(args.out, **s)
    print(json.dumps({"samples": int(len(s["label"])), "glass": int(s["label"].sum()), "out": str(args.out)}))
    return 0


def run_lidar_samples(args: argparse.Namespace) -> int:
    from ..confmap import family_samples
    from ..eval import _check_families, parse_seeds
    from ._common import output_file

    if args.frames < 1:
        raise InputError(f"--frames: expected ≥ 1, got {args.frames}")
    fams = _check_families(args.families)
    seeds = parse_seeds(args.seeds, "--seeds")
    out = output_file(args.out, ".npz")
    s = family_samples(fams, seeds, frames=args.frames, sensor=args.sensor)
    np.savez_compressed(out, **s)
    print(json.dumps({"samples": int(len(s["label"])), "glass": int(s["label"].sum()), "out": str(out)}))
    return 0


def run_train(args: argparse.Namespace) -> int:
    from ..confmap import train

    parts: dict[str, list[np.ndarray]] = {}
    for f in args.samples:
        with np.load(f, allow_pickle=False) as z:
            for k in ("intensity", "incidence_deg", "range_m", "label"):
                if k not in z:
                    raise FormatError(f"{f}: not a samples file (no {k!r})")
                parts.setdefault(k, []).append(z[k])
    s = {k: np.concatenate(v) for k, v in parts.items()}
    n = len(s["label"])
    if n > args.max_samples:
        keep = np.random.default_rng(args.seed).permutation(n)[: args.max_samples]
        s = {k: v[keep] for k, v in s.items()}
    r = train(s, args.out, epochs=args.epochs, seed=args.seed)
    print(
        json.dumps(
            {
                "test_accuracy": r.test_accuracy,
                "train_accuracy": r.train_accuracy,
                "n_train": r.n_train,
                "n_test": r.n_test,
                "glass_share": r.glass_share,
                "out": str(r.path),
            }
        )
    )
    return 0


def _png(path: Path, rgb: np.ndarray) -> None:
    """An 8-bit RGB PNG (zlib, no filter), first row = top."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        c = kind + data
        return len(data).to_bytes(4, "big") + c + zlib.crc32(c).to_bytes(4, "big")

    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )


def confidence_image(prob: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """RGB (H, W, 3), first row = top: observed cells from blue (p = 0) to red (p = 1), occupied
    cells never observed grey, the rest white."""
    p = np.asarray(prob, np.float64)
    img = np.full(p.shape + (3,), 255, np.uint8)
    img[occupied] = (128, 128, 128)
    seen = np.isfinite(p)
    q = np.clip(p[seen], 0, 1)
    img[seen] = np.stack([255 * q, 40 + 0 * q, 255 * (1 - q)], -1).astype(np.uint8)
    return img[::-1]


def run_build(args: argparse.Namespace) -> int:
    from ..confmap import build_confidence, glass_classes, load_model, score
    from ..maps import load_map, save_keepout

    scans, times, poses, m = _inputs(args)
    model = load_model(args.model)
    b = build_confidence(scans, times, poses, m, model, fusion=args.fusion, tolerance_m=args.tolerance)
    p = b.glass_prob()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "confidence.npz", glass_prob=p, counts=b.counts())
    _png(out / "confidence.png", confidence_image(p, m.occupied))
    glass = np.isfinite(p) & (p > 0.5)
    # the glass-aware map: glass cells occupied (a map built from the scans alone has them free)
    data = m.data.copy()
    data[glass] = 100
    m.with_data(data).save(out / "map.yaml")
    save_keepout(out / "keepout.yaml", m, glass)
    report = {
        "scans": len(scans),
        "cells_observed": int(np.isfinite(p).sum()),
        "glass_cells": int(glass.sum()),
        "out": str(out),
    }
    if args.glass_map is not None:
        report["scores"] = score(p, glass_classes(m, load_map(args.glass_map))).as_dict()
    print(json.dumps(report))
    return 0


def run_simulate(args: argparse.Namespace) -> int:
    from ..confmap import simulate_capture

    if args.every < 1:
        raise InputError(f"--every: expected ≥ 1, got {args.every}")
    cap = simulate_capture(args.scene, seed=args.seed, every=args.every, resolution=args.resolution)
    files = cap.save(args.out)
    print(json.dumps({k: str(v) for k, v in files.items()} | {"scans_n": len(cap.scans)}))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(0)
