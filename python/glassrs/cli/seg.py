"""``glassrs seg train|eval|predict|bench|export``: glass segmentation of camera images (EBLCNet)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, SourceError

DESCRIPTION = """\
Glass segmentation of RGB camera images with EBLCNet (boundary-guided RDM → LCFI → Pred stages on a
dilated ResNet / ResNeXt / MobileNetV3 backbone). Needs the torch extra (pip install 'glassrs[torch]');
eval / predict / bench of an exported .onnx model need only the onnx extra.

  train    train on GDD / MSD folders (image/ + mask/, or NAME.jpg beside NAME.png)
  eval     IoU, pixel accuracy, recall ("Acc"), max-F, MAE and BER of a model on a data folder
  predict  8-bit probability PNGs of images
  bench    milliseconds per image of a model or a network variant
  export   ONNX export of a checkpoint, checked against torch
"""

EPILOG = """\
examples:
  glassrs seg train GDD --split train --out runs/r101-2c --backbone resnet101 --stages 2 \\
      --pretrained resnet101-imagenet.pth --iterations 20000
  glassrs seg eval GDD --split test --model runs/r101-2c
  glassrs seg predict photos/ --model runs/r101-2c --out masks/
  glassrs seg export --model runs/r101-2c --out r101-2c.onnx
  glassrs seg bench --backbone resnet18 --stages 2 --width 128 --threads 1
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "seg",
        help="glass segmentation of camera images (EBLCNet): train, eval, predict, bench, export",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s = p.add_subparsers(dest="seg_command", metavar="SEG_COMMAND")

    def net_args(q: argparse.ArgumentParser) -> None:
        q.add_argument(
            "--backbone",
            default="resnet50",
            help="resnet18, resnet50, resnet101, resnext101_32x8d, mobilenet_v3_small, mobilenet_v3_large "
            "(default resnet50)",
        )
        q.add_argument(
            "--stages", type=int, default=2, help="serial RDM → LCFI → Pred stages, 1–3 (default 2)"
        )
        q.add_argument(
            "--width", type=int, default=256, help="channels of the stages (default 256, as EBLNet)"
        )
        q.add_argument("--skip", type=int, default=48, help="channels of the low-level skip (default 48)")
        q.add_argument(
            "--output-stride", type=int, default=None, help="8 (default; 16 for MobileNetV3), 16 or 32"
        )
        q.add_argument("--size", type=int, default=416, help="square input size (default 416)")

    t = s.add_parser(
        "train",
        help="train on GDD / MSD folders",
        description="Train EBLCNet: SGD (momentum 0.9, weight decay 1e-4), lr 0.002 with poly decay "
        "(power 0.9) per iteration, flip + blur augmentation. Writes model.safetensors, config.json and "
        "train_state.pt into --out every --checkpoint-every iterations and at the end. Backbone weights "
        "come only from a local file (--pretrained): torchvision's ImageNet weights saved as a state "
        "dict (.pth, read with weights_only=True) or as .safetensors.",
    )
    t.add_argument("data", nargs="+", type=Path, help="data set folders")
    t.add_argument("--split", default=None, help="sub-folder of each data folder, e.g. train")
    t.add_argument(
        "--exclude", type=Path, action="append", default=[], help="leave out pairs named as in FOLDER"
    )
    t.add_argument("--limit", type=int, default=None, help="use only the first N pairs")
    t.add_argument("--out", type=Path, required=True, help="run folder (checkpoints)")
    net_args(t)
    t.add_argument("--iterations", type=int, default=None, help="iterations (default: --epochs worth)")
    t.add_argument(
        "--epochs", type=float, default=None, help="passes over the data (default 1 without --iterations)"
    )
    t.add_argument("--batch", type=int, default=8, help="images per iteration (default 8)")
    t.add_argument("--lr", type=float, default=0.002, help="base learning rate (default 0.002)")
    t.add_argument("--edge-width", type=float, default=8.0, help="edge band width in pixels (default 8)")
    t.add_argument(
        "--loss-weights", type=float, nargs=3, default=(1.0, 3.0, 1.0), metavar=("L1", "L2", "L3"),
        help="λ1 non-edge CE, λ2 edge Dice, λ3 merged CE (default 1 3 1)",
    )  # fmt: skip
    t.add_argument("--no-flip", action="store_true", help="no horizontal flips")
    t.add_argument("--no-blur", action="store_true", help="no Gaussian blur")
    t.add_argument(
        "--pretrained", type=Path, default=None, help="local backbone weights (.pth / .safetensors)"
    )
    t.add_argument("--resume", action="store_true", help="continue the run in --out")
    t.add_argument("--checkpoint-every", type=int, default=200, help="iterations between checkpoints")
    t.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    t.add_argument("--device", default="cpu", help="torch device (cpu, cuda, cuda:1, …)")
    t.add_argument(
        "--cache", action="store_true", help="keep the resized pairs in memory (without --workers)"
    )
    t.add_argument("--workers", type=int, default=0, help="loader processes decoding images (default 0)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--quiet", action="store_true", help="no progress line")
    t.set_defaults(func=run_train)

    e = s.add_parser(
        "eval",
        help="IoU, pixel accuracy, recall, max-F, MAE, BER of a model on a data folder",
        description="Evaluate a checkpoint folder or an exported .onnx model on image/mask pairs. The "
        "figures are those of GDNet-family tables: IoU, pixel accuracy, recall (their 'Acc'), max-F "
        "(β² = 0.3, 256 thresholds), MAE (min-max normalised map) and BER; every line names its protocol "
        "(per-image mean or pooled confusion matrix) and resolution (the masks' original size, or both "
        "resized to the network's square size as EBLNet evaluates). --baseline background scores the "
        "all-background answer instead of a model.",
    )
    e.add_argument("data", type=Path, help="data set folder")
    e.add_argument("--split", default=None, help="sub-folder, e.g. test")
    e.add_argument("--model", type=Path, default=None, help="checkpoint folder or .onnx file")
    e.add_argument("--baseline", choices=["background", "glass"], default=None,
                   help="score a constant answer instead: all background or all glass")  # fmt: skip
    e.add_argument("--protocol", choices=["mean", "pooled", "both"], default="both")
    e.add_argument("--resolution", choices=["original", "resized"], default="original")
    e.add_argument(
        "--size", type=int, default=None, help="network size for --resolution resized (default: the model's)"
    )
    e.add_argument("--limit", type=int, default=None, help="only the first N pairs")
    e.add_argument("--threads", type=int, default=None)
    e.add_argument("--device", default="cpu")
    e.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    e.set_defaults(func=run_eval)

    r = s.add_parser(
        "predict",
        help="8-bit probability PNGs of images",
        description="Write, for each image (files or folders of .jpg / .png), an 8-bit grey PNG of the "
        "glass probability (0–255) with the input's name into --out.",
    )
    r.add_argument("images", nargs="+", type=Path)
    r.add_argument("--model", type=Path, required=True, help="checkpoint folder or .onnx file")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--threads", type=int, default=None)
    r.add_argument("--device", default="cpu")
    r.set_defaults(func=run_predict)

    b = s.add_parser(
        "bench",
        help="milliseconds per image",
        description="Time the network on random --size×--size images (default: the model's training size, "
        "416 for a variant): a checkpoint or .onnx (--model), or "
        "an untrained variant (--backbone, --stages, …; weights do not change the time). Warm-up runs "
        "first, then the median and the minimum of --runs timed runs. With --onnx the variant is also "
        "exported and timed on onnxruntime.",
    )
    b.add_argument("--model", type=Path, default=None, help="checkpoint folder or .onnx file")
    net_args(b)
    b.set_defaults(size=None)  # the model's own size, 416 for a variant
    b.add_argument("--runs", type=int, default=5)
    b.add_argument("--warmup", type=int, default=2)
    b.add_argument("--batch", type=int, default=1)
    b.add_argument("--threads", type=int, default=None)
    b.add_argument("--device", default="cpu")
    b.add_argument("--half", action="store_true", help="float16 (CUDA devices)")
    b.add_argument("--onnx", action="store_true", help="also time the ONNX export on onnxruntime")
    b.set_defaults(func=run_bench)

    x = s.add_parser(
        "export",
        help="ONNX export of a checkpoint",
        description="Export a checkpoint to ONNX (input 'image' float32 (B, 3, H, W) in [0, 1], "
        "output 'prob' (B, H, W)) and check it on onnxruntime against torch.",
    )
    x.add_argument("--model", type=Path, required=True, help="checkpoint folder")
    x.add_argument("--out", type=Path, required=True, help=".onnx file")
    x.add_argument("--no-check", action="store_true", help="skip the onnxruntime check")
    x.set_defaults(func=run_export)

    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


# --------------------------------------------------------------------------------------------------


def _threads(n: int | None) -> None:
    if n is not None:
        import torch

        torch.set_num_threads(int(n))


def _output_stride(args: argparse.Namespace) -> int:
    if args.output_stride is not None:
        return int(args.output_stride)
    return 16 if str(args.backbone).startswith("mobilenet") else 8


def _model_config(args: argparse.Namespace) -> Any:
    from ..seg.train import ModelConfig

    return ModelConfig(
        backbone=args.backbone,
        stages=args.stages,
        width=args.width,
        skip=args.skip,
        output_stride=_output_stride(args),
        input_size=args.size,
    )


def _pairs(folders: list[Path], split: str | None, exclude: list[Path], limit: int | None) -> list[Any]:
    from ..seg.data import find_pairs

    pairs = [p for f in folders for p in find_pairs(f, split)]
    if exclude:
        names = {p.name for f in exclude for p in find_pairs(f)}
        pairs = [p for p in pairs if p.name not in names]
    if limit is not None:
        pairs = pairs[: max(0, int(limit))]
    if not pairs:
        raise InputError("data: no pairs left to use")
    return pairs


def run_train(args: argparse.Namespace) -> int:
    from ..seg.train import TrainConfig, train

    pairs = _pairs(args.data, args.split, args.exclude, args.limit)
    if args.iterations is not None and args.epochs is not None:
        raise InputError("--iterations / --epochs: give one of them")
    if args.iterations is not None:
        iters = int(args.iterations)
    else:
        epochs = 1.0 if args.epochs is None else float(args.epochs)
        iters = max(1, int(round(epochs * len(pairs) / max(1, args.batch))))
    cfg = TrainConfig(
        model=_model_config(args),
        iterations=iters,
        batch=args.batch,
        lr=args.lr,
        loss_weights=tuple(args.loss_weights),
        edge_width=args.edge_width,
        flip=not args.no_flip,
        blur=not args.no_blur,
        seed=args.seed,
        pretrained=str(args.pretrained) if args.pretrained else None,
        checkpoint_every=args.checkpoint_every,
        threads=args.threads,
        device=args.device,
        cache=args.cache,
        workers=args.workers,
    )
    print(
        f"training on {len(pairs)} pairs, {iters} iterations of {args.batch}, model {cfg.model}",
        file=sys.stderr,
    )
    _, res = train(pairs, cfg, args.out, resume=args.resume, progress=None if args.quiet else sys.stderr)
    first = float(np.mean(res.losses[: min(10, len(res.losses))])) if res.losses else float("nan")
    last = float(np.mean(res.losses[-min(10, len(res.losses)) :])) if res.losses else float("nan")
    print(
        f"{res.iterations} iterations, loss {first:.4f} → {last:.4f} (means of the first / last ten), "
        f"{res.images_per_s:.2f} images/s, checkpoint in {args.out}"
    )
    return 0


def _predictor(path: Path, device: str, threads: int | None) -> Any:
    if path.suffix == ".onnx":
        from ..seg.onnx import OnnxSegmenter

        return OnnxSegmenter.load(path, threads=threads)
    _threads(threads)
    from ..seg import Segmenter

    return Segmenter.load(path, device=device)


def run_eval(args: argparse.Namespace) -> int:
    from ..seg.data import read_image, read_mask, resize_mask
    from ..seg.metrics import SegmentationEvaluator

    if (args.model is None) == (args.baseline is None):
        raise InputError("--model / --baseline: give exactly one of them")
    pairs = _pairs([args.data], args.split, [], args.limit)
    pred = _predictor(args.model, args.device, args.threads) if args.model is not None else None
    size = args.size or (pred.size if pred is not None else None)
    if args.resolution == "resized" and not size:
        raise InputError("--size: needed for --resolution resized (the baseline has no network size)")
    ev = SegmentationEvaluator()
    from ..progress import bar

    t0 = time.perf_counter()
    pbar = bar("seg eval", total=len(pairs), unit="image")
    for p in pairs:
        gt = read_mask(p.mask)
        rgb = read_image(p.image) if pred is not None else None
        if rgb is not None and rgb.shape[:2] != gt.shape:
            raise InputError(f"data: {p.image.name} is {rgb.shape[:2]} pixels, its mask {gt.shape}")
        if args.resolution == "resized":
            gt = resize_mask(gt, int(size or 0))
        if pred is None:
            prob = np.full(gt.shape, 1.0 if args.baseline == "glass" else 0.0, np.float32)
        else:
            prob = pred.predict_resized(rgb) if args.resolution == "resized" else pred.predict(rgb)
            if prob.shape != gt.shape:
                raise InputError(f"--size: the network answered {prob.shape}, the mask is {gt.shape}")
        ev.update(prob, gt)
        pbar.update(1)
    pbar.close()
    secs = time.perf_counter() - t0
    what = str(args.model) if args.model is not None else f"all-{args.baseline} baseline"
    res_txt = "original resolution" if args.resolution == "original" else f"resized to {size}×{size}"
    protocols = ["mean", "pooled"] if args.protocol == "both" else [args.protocol]
    out: dict[str, Any] = {
        "model": what,
        "images": len(pairs),
        "resolution": args.resolution,
        "seconds": secs,
    }
    print(f"{what} on {len(pairs)} pairs of {args.data}{'/' + args.split if args.split else ''}, {res_txt}")
    for prot in protocols:
        sc = ev.scores(prot)
        name = "per-image mean" if prot == "mean" else "pooled"
        print(f"  {name:>14}: {sc.table()}")
        out[prot] = sc.as_dict()
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


_IMAGE_EXT = (".jpg", ".jpeg", ".png", ".bmp")


def run_predict(args: argparse.Namespace) -> int:
    from PIL import Image

    from ..seg.data import read_image

    files: list[Path] = []
    for f in args.images:
        if f.is_dir():
            files += [q for q in sorted(f.iterdir()) if q.suffix.lower() in _IMAGE_EXT]
        elif f.is_file():
            files.append(f)
        else:
            raise SourceError(f"images: no such file or folder: {f}")
    if not files:
        raise InputError("images: no .jpg / .png images found")
    pred = _predictor(args.model, args.device, args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for f in files:
        prob = pred.predict(read_image(f))
        Image.fromarray(np.round(prob * 255.0).astype(np.uint8)).save(args.out / (f.stem + ".png"))
    dt = time.perf_counter() - t0
    print(f"{len(files)} probability maps in {args.out} ({1000 * dt / len(files):.0f} ms per image)")
    return 0


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo on Linux), else the platform's word for it."""
    import platform

    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _time(fn: Any, runs: int, warmup: int, sync: Any = None) -> list[float]:
    for _ in range(max(0, warmup)):
        fn()
    if sync:
        sync()
    ts = []
    for _ in range(max(1, runs)):
        t = time.perf_counter()
        fn()
        if sync:
            sync()
        ts.append(1000 * (time.perf_counter() - t))
    return ts


def run_bench(args: argparse.Namespace) -> int:
    size = args.size

    def report(what: str, device: str, ts: list[float]) -> None:
        per = [t / args.batch for t in ts]
        print(
            f"{what}: {np.median(per):.1f} ms per {size}×{size} image (median of {len(per)}, "
            f"min {min(per):.1f}; batch {args.batch}) on {device}"
        )

    def batch() -> np.ndarray:
        return np.random.default_rng(0).random((args.batch, 3, size, size), dtype=np.float32)

    if args.model is not None and args.model.suffix == ".onnx":
        from ..seg.onnx import OnnxSegmenter

        o = OnnxSegmenter.load(args.model, threads=args.threads)
        size = size or o.size or 416
        x = batch()
        report(f"onnxruntime {args.model}", f"CPU {cpu_name()}",
               _time(lambda: o.run(x), args.runs, args.warmup))  # fmt: skip
        return 0
    import torch

    _threads(args.threads)
    from ..seg.models import count_parameters
    from ..seg.train import build_model, load_checkpoint

    if args.model is not None:
        model, cfg, _ = load_checkpoint(args.model, "cpu")
        size = size or cfg.input_size
        what = str(args.model)
    else:
        size = args.size = size or 416
        cfg = _model_config(args)
        model = build_model(cfg).eval()
        what = f"{cfg.backbone} {cfg.stages}C width {cfg.width} os {cfg.output_stride}"
    what += f" ({count_parameters(model) / 1e6:.1f} M parameters)"
    dev = torch.device(args.device)
    model = model.to(dev).eval()
    x = batch()
    xt = torch.from_numpy(x).to(dev)
    if args.half:
        if dev.type != "cuda":
            raise InputError("--half: float16 is timed on CUDA devices only")
        model, xt = model.half(), xt.half()
    sync = torch.cuda.synchronize if dev.type == "cuda" else None
    if dev.type == "cuda":
        dname = torch.cuda.get_device_name(dev)
    else:
        dname = f"CPU {cpu_name()}, {torch.get_num_threads()} threads"

    def step() -> None:
        with torch.inference_mode():
            model.probability(xt)

    report(
        f"torch {'fp16' if args.half else 'fp32'} {what}", dname, _time(step, args.runs, args.warmup, sync)
    )
    if args.onnx:
        import tempfile

        from ..seg.onnx import OnnxSegmenter, export
        from ..seg.train import save_checkpoint

        with tempfile.TemporaryDirectory() as d:
            save_checkpoint(model.float().cpu(), d, cfg)
            export(d, Path(d) / "m.onnx", check=False)
            o = OnnxSegmenter.load(Path(d) / "m.onnx", threads=args.threads)
            report(f"onnxruntime {what}", f"CPU {cpu_name()}, {args.threads or 'default'} threads",
                   _time(lambda: o.run(x), args.runs, args.warmup))  # fmt: skip
    return 0


def run_export(args: argparse.Namespace) -> int:
    from ..seg.onnx import export

    info = export(args.model, args.out, check=not args.no_check)
    msg = f"wrote {info['path']} (input size {info['size']})"
    if "max_abs_diff" in info:
        msg += f"; onnxruntime vs torch: max |Δp| = {info['max_abs_diff']:.2e}"
    print(msg)
    return 0
