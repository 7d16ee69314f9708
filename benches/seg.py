"""EBLCNet: milliseconds per 416×416 image for each variant, torch (fp32) and onnxruntime on the CPU,
in the same run (median and best of the timed runs after warm-up; weights do not change the time).
Run: ``python benches/seg.py --threads 1`` (``--variants`` picks some, ``--runs`` sets the repeats,
``--no-onnx`` skips onnxruntime). On a CUDA device: ``python benches/seg.py --device cuda --half``."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from glassrs.seg.models import count_parameters
from glassrs.seg.train import ModelConfig, build_model, save_checkpoint

# name: (backbone, stages, width, skip, output stride)
VARIANTS = {
    "r50-1c": ("resnet50", 1, 256, 48, 8),
    "r50-2c": ("resnet50", 2, 256, 48, 8),
    "r101-1c": ("resnet101", 1, 256, 48, 8),
    "r101-2c": ("resnet101", 2, 256, 48, 8),
    "r101-3c": ("resnet101", 3, 256, 48, 8),
    "rx101-2c": ("resnext101_32x8d", 2, 256, 48, 8),
    "r18-2c": ("resnet18", 2, 256, 48, 8),
    "r18-2c-w128-os16": ("resnet18", 2, 128, 48, 16),
    "mv3l-2c-w128-os16": ("mobilenet_v3_large", 2, 128, 48, 16),
    "mv3s-2c-w64-os16": ("mobilenet_v3_small", 2, 64, 16, 16),
}
DEFAULT = ["r50-1c", "r101-2c", "r18-2c-w128-os16", "mv3l-2c-w128-os16", "mv3s-2c-w64-os16"]


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo on Linux), else the platform's word for it."""

    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


def timed(fn, runs: int, warmup: int, sync=None) -> tuple[float, float]:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(runs):
        if sync:
            sync()
        t = time.perf_counter()
        fn()
        if sync:
            sync()
        ts.append(1000 * (time.perf_counter() - t))
    return float(np.median(ts)), float(min(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", nargs="+", default=DEFAULT, choices=sorted(VARIANTS) + ["all"])
    ap.add_argument("--size", type=int, default=416)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--half", action="store_true", help="float16 on CUDA")
    ap.add_argument("--no-onnx", action="store_true")
    a = ap.parse_args()
    if a.threads:
        torch.set_num_threads(a.threads)
    names = sorted(VARIANTS) if "all" in a.variants else a.variants
    dev = torch.device(a.device)
    cpu = cpu_name()
    where = (
        torch.cuda.get_device_name(dev)
        if dev.type == "cuda"
        else f"CPU {cpu}, {torch.get_num_threads()} threads"
    )
    print(f"EBLCNet, {a.size}×{a.size}, batch 1, {where}; ms per image: median / best of {a.runs}")
    x = torch.rand(1, 3, a.size, a.size)
    for name in names:
        bb, stages, width, skip, os_ = VARIANTS[name]
        cfg = ModelConfig(bb, stages, width, skip, os_, a.size)
        model = build_model(cfg).eval()
        params = count_parameters(model) / 1e6
        m, xt = model.to(dev), x.to(dev)
        if a.half:
            m, xt = m.half(), xt.half()
        sync = torch.cuda.synchronize if dev.type == "cuda" else None

        def step(m=m, xt=xt):
            with torch.inference_mode():
                m.probability(xt)

        med, best = timed(step, a.runs, a.warmup, sync)
        line = f"  {name:<20} {params:6.1f} M  torch {'fp16' if a.half else 'fp32'} {med:8.1f} / {best:8.1f}"
        if not a.no_onnx and dev.type == "cpu":
            from glassrs.seg.onnx import OnnxSegmenter, export

            with tempfile.TemporaryDirectory() as d:
                save_checkpoint(model.float().cpu(), d, cfg)
                export(d, Path(d) / "m.onnx", check=False)
                sess = OnnxSegmenter.load(Path(d) / "m.onnx", threads=a.threads)
                xn = x.numpy()
                omed, obest = timed(lambda sess=sess, xn=xn: sess.run(xn), a.runs, a.warmup)
            line += f"   onnxruntime {omed:8.1f} / {obest:8.1f}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
