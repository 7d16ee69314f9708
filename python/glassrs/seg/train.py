"""Training EBLCNet on GDD / MSD folders (needs the ``torch`` extra).

The schedule of the papers: 416×416 inputs, SGD with momentum 0.9 and weight decay 1e-4, learning
rate 0.002 with poly decay ``lr·(1 − it / iterations)^0.9`` applied per iteration, horizontal flip and
Gaussian blur. A run writes into its folder:

* ``model.safetensors`` — the weights (batch-norm statistics included);
* ``config.json`` — the network's configuration, the training configuration and the iteration count,
  so that :class:`glassrs.seg.Segmenter` can rebuild the network;
* ``train_state.pt`` — optimizer state, iteration and random state for ``resume`` (read back with
  ``torch.load(weights_only=True)``).
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch

from ..errors import FormatError, InputError, SourceError
from .data import Pair, SegFolder, find_pairs
from .losses import EdgeLoss
from .models import EBLCNet

__all__ = [
    "ModelConfig",
    "TrainConfig",
    "TrainResult",
    "build_model",
    "save_checkpoint",
    "load_checkpoint",
    "train",
]

FORMAT = "glassrs-seg"
FORMAT_VERSION = 1
WEIGHTS = "model.safetensors"
CONFIG = "config.json"
STATE = "train_state.pt"


@dataclass
class ModelConfig:
    """What rebuilds the network: backbone, number of stages, widths, output stride."""

    backbone: str = "resnet50"
    stages: int = 2
    width: int = 256
    skip: int = 48
    output_stride: int = 8
    input_size: int = 416  #: the square size the network was trained at (Segmenter resizes to it)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ModelConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise FormatError(f"config: unknown model keys {unknown}")
        return cls(**d)


@dataclass
class TrainConfig:
    model: ModelConfig = field(default_factory=ModelConfig)
    iterations: int = 1000
    batch: int = 8
    lr: float = 0.002
    momentum: float = 0.9
    weight_decay: float = 1e-4
    poly_power: float = 0.9
    loss_weights: tuple[float, float, float] = (1.0, 3.0, 1.0)
    edge_width: float = 8.0
    flip: bool = True
    blur: bool = True
    seed: int = 0
    pretrained: str | None = None  #: local torchvision backbone weights
    checkpoint_every: int = 200  #: iterations between checkpoints (and at the end)
    threads: int | None = None  #: torch CPU threads (None: torch's default)
    device: str = "cpu"
    cache: bool = False  #: keep resized pairs in memory
    workers: int = 0  #: loader processes decoding the images (0: in the training process)


@dataclass
class TrainResult:
    iterations: int
    losses: list[float]  #: total loss per iteration of this run
    seconds: float
    images_per_s: float
    out: Path | None


def build_model(cfg: ModelConfig, pretrained: str | Path | None = None) -> EBLCNet:
    return EBLCNet(
        cfg.backbone,
        cfg.stages,
        width=cfg.width,
        skip=cfg.skip,
        output_stride=cfg.output_stride,
        pretrained=pretrained,
    )


def _config_dict(cfg: TrainConfig | None, model: ModelConfig, iteration: int) -> dict[str, Any]:
    d: dict[str, Any] = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "model": asdict(model),
        "iteration": iteration,
    }
    if cfg is not None:
        t = asdict(cfg)
        t.pop("model")
        d["train"] = t
    return d


def save_checkpoint(
    model: EBLCNet,
    out: str | Path,
    cfg: ModelConfig,
    train_cfg: TrainConfig | None = None,
    iteration: int = 0,
) -> Path:
    """Writes ``model.safetensors`` + ``config.json`` into the folder ``out``; returns the folder."""
    from safetensors.torch import save_file

    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    tmp = d / (WEIGHTS + ".tmp")
    save_file(state, str(tmp), metadata={"format": FORMAT})
    tmp.replace(d / WEIGHTS)
    (d / CONFIG).write_text(json.dumps(_config_dict(train_cfg, cfg, iteration), indent=2) + "\n")
    return d


def _checkpoint_paths(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    if p.is_dir():
        return p / WEIGHTS, p / CONFIG
    if p.suffix == ".safetensors":
        return p, p.with_name(CONFIG)
    raise SourceError(f"model: expected a checkpoint folder or its {WEIGHTS}, got {p}")


def read_config(path: str | Path) -> dict[str, Any]:
    """The ``config.json`` of a checkpoint (folder or weights file), checked."""
    _, cpath = _checkpoint_paths(path)
    if not cpath.is_file():
        raise SourceError(f"model: no {CONFIG} at {cpath}")
    try:
        d = json.loads(cpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FormatError(f"model: {cpath} is not JSON: {e}") from e
    if not isinstance(d, dict) or d.get("format") != FORMAT or not isinstance(d.get("model"), dict):
        raise FormatError(f"model: {cpath} is not a {FORMAT} config")
    if d.get("version") != FORMAT_VERSION:
        raise FormatError(f"model: {cpath} has version {d.get('version')}, expected {FORMAT_VERSION}")
    return d


def load_checkpoint(path: str | Path, device: str = "cpu") -> tuple[EBLCNet, ModelConfig, dict[str, Any]]:
    """The network of a checkpoint in eval mode, its :class:`ModelConfig` and the whole config."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    wpath, _ = _checkpoint_paths(path)
    d = read_config(path)
    cfg = ModelConfig.from_dict(d["model"])
    model = build_model(cfg)
    if not wpath.is_file():
        raise SourceError(f"model: no weights at {wpath}")
    try:
        state = load_file(str(wpath), device="cpu")
    except (SafetensorError, OSError) as e:
        raise FormatError(f"model: {wpath} is not a safetensors file: {e}") from e
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise FormatError(f"model: {wpath} does not match its config ({cfg}): {e}") from e
    return model.to(device).eval(), cfg, d


def _poly(base: float, it: int, total: int, power: float) -> float:
    return base * (1.0 - it / total) ** power


class _Progress:
    """One line with iteration, loss, speed and time left: rewritten in place on a terminal,
    printed every ``every`` iterations elsewhere."""

    def __init__(self, total: int, stream: TextIO | None, batch: int, every: int = 10):
        self.total, self.stream, self.every, self.batch = total, stream, every, batch
        self.tty = bool(stream is not None and hasattr(stream, "isatty") and stream.isatty())

    def __call__(self, it: int, loss: float, ips: float, lr: float, done: bool = False) -> None:
        if self.stream is None:
            return
        if not (self.tty or done or it % self.every == 0):
            return
        left = (self.total - it) * self.batch / ips if ips > 0 else math.nan
        eta = f"{int(left // 60)}:{int(left % 60):02d}" if math.isfinite(left) else "?"
        bar_n = 24
        filled = int(bar_n * it / self.total)
        line = (
            f"[{'#' * filled}{'.' * (bar_n - filled)}] {it}/{self.total} loss {loss:.4f} "
            f"lr {lr:.2e} {ips:.2f} img/s eta {eta}"
        )
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _loader(ds: SegFolder, batches: list[list[tuple[int, int]]], workers: int) -> Any:
    """Batches of the plan in order; ``workers`` > 0 decodes them in loader processes."""
    if workers <= 0:
        for b in batches:
            items = [ds[k] for k in b]
            yield torch.stack([x for x, _ in items]), torch.stack([m for _, m in items])
        return
    from torch.utils.data import DataLoader

    dataset: Any = ds  # a map-style dataset (``__getitem__`` + ``__len__``)
    yield from DataLoader(
        dataset, batch_sampler=batches, num_workers=workers, pin_memory=torch.cuda.is_available()
    )


def train(
    data: Sequence[Pair] | str | Path,
    cfg: TrainConfig,
    out: str | Path | None = None,
    resume: bool = False,
    progress: TextIO | None = sys.stderr,
    on_iteration: Callable[[int, float, dict[str, float]], None] | None = None,
) -> tuple[EBLCNet, TrainResult]:
    """Trains EBLCNet on the pairs (or a data folder) and writes checkpoints into ``out``.

    ``resume``: continue the run in ``out`` from its last checkpoint (same configuration). An
    interrupted run (Ctrl-C) writes a checkpoint of the iterations done before it stops.
    """
    pairs = find_pairs(data) if isinstance(data, (str, Path)) else list(data)
    if cfg.iterations < 1:
        raise InputError(f"iterations: expected at least 1, got {cfg.iterations}")
    if cfg.batch < 1:
        raise InputError(f"batch: expected at least 1, got {cfg.batch}")
    if cfg.threads is not None:
        torch.set_num_threads(int(cfg.threads))
    device = torch.device(cfg.device)
    start = 0
    out_dir = Path(out) if out is not None else None
    torch.manual_seed(cfg.seed)
    random.seed(cfg.seed)
    np.random.seed(cfg.seed)
    if resume:
        if out_dir is None:
            raise InputError("resume: needs the run's folder (out)")
        model, mcfg, d = load_checkpoint(out_dir, cfg.device)
        if asdict(mcfg) != asdict(cfg.model):
            raise InputError(
                f"resume: the run in {out_dir} has model {asdict(mcfg)}, not {asdict(cfg.model)}"
            )
        model.train()
    else:
        model = build_model(cfg.model, cfg.pretrained).to(device).train()
    opt = torch.optim.SGD(model.parameters(), lr=cfg.lr, momentum=cfg.momentum, weight_decay=cfg.weight_decay)
    gen = torch.Generator().manual_seed(cfg.seed)
    ds = SegFolder(
        pairs, cfg.model.input_size, train=True, flip=cfg.flip, blur=cfg.blur, cache=cfg.cache, seed=cfg.seed
    )
    # the epoch's plan — batches of (pair, augmentation seed) — and the position in it are part of
    # the state, so a resumed run draws the same batches as one that was never stopped, and loader
    # workers augment as the main process would
    plan: list[list[tuple[int, int]]] = []
    next_batch = 0
    if resume and out_dir is not None:
        spath = out_dir / STATE
        if not spath.is_file():
            raise SourceError(f"resume: no {STATE} in {out_dir}")
        try:
            st = torch.load(spath, map_location="cpu", weights_only=True)
            opt.load_state_dict(st["optimizer"])
            start = int(st["iteration"])
            gen.set_state(st["generator"])
            torch.set_rng_state(st["torch_rng"])
            plan = [[(int(i), int(sd)) for i, sd in b] for b in st["plan"]]
            next_batch = int(st["next_batch"])
        except (KeyError, RuntimeError, ValueError, TypeError) as e:
            raise FormatError(f"resume: {spath} is not a training state of this run: {e}") from e
        if start >= cfg.iterations:
            raise InputError(f"resume: the run already has {start} of {cfg.iterations} iterations")
    per_batch = min(cfg.batch, len(ds))
    loss_fn = EdgeLoss(cfg.loss_weights, cfg.edge_width)
    bar = _Progress(cfg.iterations, progress, per_batch)
    losses: list[float] = []
    it = start
    t0 = time.perf_counter()
    seen = 0

    def checkpoint() -> None:
        if out_dir is None:
            return
        save_checkpoint(model, out_dir, cfg.model, cfg, it)
        state = {
            "optimizer": opt.state_dict(),
            "iteration": it,
            "generator": gen.get_state(),
            "torch_rng": torch.get_rng_state(),
            "plan": [[list(k) for k in b] for b in plan],
            "next_batch": next_batch,
        }
        torch.save(state, out_dir / (STATE + ".tmp"))
        (out_dir / (STATE + ".tmp")).replace(out_dir / STATE)

    try:
        while it < cfg.iterations:
            if next_batch >= len(plan):  # a new epoch (the last incomplete batch is dropped)
                n = len(ds)
                perm = torch.randperm(n, generator=gen).tolist()
                seeds = torch.randint(0, 2**31 - 1, (n,), generator=gen).tolist()
                plan = [
                    [(perm[j], seeds[j]) for j in range(b * per_batch, (b + 1) * per_batch)]
                    for b in range(n // per_batch)
                ]
                next_batch = 0
            for x, m in _loader(ds, plan[next_batch:], cfg.workers):
                lr = _poly(cfg.lr, it, cfg.iterations, cfg.poly_power)
                for g in opt.param_groups:
                    g["lr"] = lr
                x, m = x.to(device, non_blocking=True), m.to(device, non_blocking=True)
                loss, parts = loss_fn(model(x), m)
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"train: the loss is {float(loss)} at iteration {it}")
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                it += 1
                next_batch += 1
                seen += x.shape[0]
                lv = float(loss.detach())
                losses.append(lv)
                if on_iteration is not None:
                    on_iteration(it, lv, parts)
                ips = seen / (time.perf_counter() - t0)
                bar(it, lv, ips, lr, done=it == cfg.iterations)
                if cfg.checkpoint_every and it % cfg.checkpoint_every == 0 and it < cfg.iterations:
                    checkpoint()
                if it >= cfg.iterations:
                    break
    except KeyboardInterrupt:
        checkpoint()  # the iterations done so far, resumable
        raise
    checkpoint()
    secs = time.perf_counter() - t0
    model.eval()
    return model, TrainResult(it, losses, secs, seen / secs if secs > 0 else math.nan, out_dir)
