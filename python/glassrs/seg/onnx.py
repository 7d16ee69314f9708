"""ONNX export of a trained EBLCNet and inference on onnxruntime, a CPU path without torch.

:func:`export` (needs torch and onnx) writes the network and its softmax as one graph with a
dynamic batch and image size: input ``image`` float32 (B, 3, H, W) in [0, 1], output ``prob``
float32 (B, H, W). :class:`OnnxSegmenter` (needs only onnxruntime, numpy and Pillow) resizes the
image to the training size and the probabilities back exactly as :class:`glassrs.seg.Segmenter`.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FormatError, InputError, SourceError

__all__ = ["export", "OnnxSegmenter"]

OPSET = 17


def export(
    model_path: str | Path, out: str | Path, size: int | None = -1, check: bool = True
) -> dict[str, Any]:
    """Exports the checkpoint ``model_path`` to the ONNX file ``out``.

    With ``check`` the file is run on onnxruntime against torch on a random image at two sizes; the
    largest absolute difference of the probabilities is returned under ``"max_abs_diff"``.
    """
    import torch

    from .models import Pipeline
    from .train import load_checkpoint

    model, cfg, d = load_checkpoint(model_path)
    s = cfg.input_size if size == -1 else size
    pipe = Pipeline(model).eval()
    outp = Path(out)
    outp.parent.mkdir(parents=True, exist_ok=True)
    x = torch.rand(1, 3, 96, 128)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            pipe,
            (x,),
            str(outp),
            input_names=["image"],
            output_names=["prob"],
            dynamic_axes={
                "image": {0: "batch", 2: "height", 3: "width"},
                "prob": {0: "batch", 1: "height", 2: "width"},
            },
            opset_version=OPSET,
            dynamo=False,
        )
    import onnx

    m = onnx.load(str(outp))
    meta = {"format": "glassrs-seg", "model": json.dumps(d["model"]), "size": json.dumps(s)}
    for k, v in meta.items():
        e = m.metadata_props.add()
        e.key, e.value = k, v
    onnx.save(m, str(outp))
    info: dict[str, Any] = {"path": str(outp), "size": s, "model": d["model"]}
    if check:
        sess = OnnxSegmenter.load(outp)
        g = torch.Generator().manual_seed(0)
        diffs = []
        for hw in ((s, s) if s else (120, 160), (97, 131)):
            xi = torch.rand(1, 3, *hw, generator=g)
            with torch.inference_mode():
                ref = pipe(xi).numpy()
            got = sess.run(xi.numpy())
            diffs.append(float(np.max(np.abs(ref - got))))
        info["max_abs_diff"] = max(diffs)
    return info


class OnnxSegmenter:
    """``OnnxSegmenter.load(path).predict(rgb uint8 (H, W, 3))`` → float32 (H, W) probabilities."""

    def __init__(self, session: Any, meta: dict[str, str]):
        self.session = session
        self.meta = meta
        self.size = json.loads(meta["size"]) if "size" in meta else None
        self.model_config = json.loads(meta["model"]) if "model" in meta else {}

    @classmethod
    def load(cls, path: str | Path, threads: int | None = None) -> OnnxSegmenter:
        try:
            import onnxruntime as ort
        except ImportError as e:  # pragma: no cover - depends on the install
            raise ImportError("OnnxSegmenter needs onnxruntime: pip install 'glassrs[onnx]'") from e
        p = Path(path)
        if not p.is_file():
            raise SourceError(f"model: no such file: {p}")
        opts = ort.SessionOptions()
        if threads is not None:
            opts.intra_op_num_threads = int(threads)
            opts.inter_op_num_threads = 1
        try:
            sess = ort.InferenceSession(str(p), sess_options=opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime raises its own classes for malformed files
            raise FormatError(f"model: {p} is not a loadable ONNX model: {e}") from e
        meta = dict(sess.get_modelmeta().custom_metadata_map)
        names = [i.name for i in sess.get_inputs()]
        if meta.get("format") != "glassrs-seg" or names != ["image"]:
            raise FormatError(f"model: {p} is not a glassrs segmenter export (inputs {names})")
        return cls(sess, meta)

    def run(self, x: np.ndarray) -> np.ndarray:
        """Probabilities (B, H, W) of a float32 (B, 3, H, W) batch in [0, 1]."""
        a = np.ascontiguousarray(x, dtype=np.float32)
        if a.ndim != 4 or a.shape[1] != 3:
            raise InputError(f"x: expected (B, 3, H, W), got {a.shape}")
        return self.session.run(["prob"], {"image": a})[0]

    def predict_resized(self, rgb: Any) -> np.ndarray:
        """Probabilities at the network's size (``size``×``size``), before resizing back."""
        from .data import check_rgb, resize_rgb, to_input

        a = check_rgb(rgb)
        if self.size is not None:
            a = resize_rgb(a, self.size)
        return self.run(to_input(a))[0]

    def predict(self, rgb: Any) -> np.ndarray:
        """Glass probability per pixel of an RGB uint8 (H, W, 3) image, float32 (H, W) in [0, 1]."""
        from .data import check_rgb, resize_prob

        a = check_rgb(rgb)
        return resize_prob(self.predict_resized(a), a.shape[:2])
