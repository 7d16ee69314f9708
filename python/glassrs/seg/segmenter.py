"""Glass probabilities of camera images from a trained EBLCNet checkpoint (needs the ``torch`` extra)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from .data import check_rgb, resize_prob, resize_rgb, to_input
from .models import EBLCNet
from .train import ModelConfig, load_checkpoint

__all__ = ["Segmenter"]


class Segmenter:
    """``Segmenter.load(path).predict(rgb)`` → float32 (H, W) glass probabilities.

    Each image is resized (bilinear, as the training data) to the network's training size
    (416×416 unless the checkpoint says otherwise), run through the network, and its probabilities
    resized back to (H, W). ``size=None`` runs at the image's own resolution instead.
    """

    def __init__(self, model: EBLCNet, config: ModelConfig, size: int | None = -1, device: str = "cpu"):
        self.config = config
        self.size = config.input_size if size == -1 else size
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()

    @classmethod
    def load(cls, path: str | Path, device: str = "cpu", size: int | None = -1) -> Segmenter:
        """The segmenter of a checkpoint folder (``model.safetensors`` + ``config.json``)."""
        model, cfg, _ = load_checkpoint(path, device)
        return cls(model, cfg, size, device)

    @torch.inference_mode()
    def predict_resized(self, rgb: Any) -> np.ndarray:
        """Probabilities at the network's size (``size``×``size``), before resizing back."""
        a = check_rgb(rgb)
        if self.size is not None:
            a = resize_rgb(a, self.size)
        x = torch.from_numpy(to_input(a)).to(self.device)
        return self.model.probability(x)[0].float().cpu().numpy()

    def predict(self, rgb: Any) -> np.ndarray:
        """Glass probability per pixel of an RGB uint8 (H, W, 3) image, float32 (H, W) in [0, 1]."""
        a = check_rgb(rgb)
        return resize_prob(self.predict_resized(a), a.shape[:2])
