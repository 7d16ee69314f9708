"""Glass segmentation in camera images: EBLCNet (boundary-guided RDM → LCFI → Pred stages).

``glassrs.seg.metrics`` needs numpy only. The network, training and :class:`Segmenter` need the
``torch`` extra (``pip install 'glassrs[torch]'``); they load on first use, so importing this package
works without torch.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Segmenter", "OnnxSegmenter"]


def __getattr__(name: str) -> Any:
    if name == "Segmenter":
        from .segmenter import Segmenter

        return Segmenter
    if name == "OnnxSegmenter":
        from .onnx import OnnxSegmenter

        return OnnxSegmenter
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
