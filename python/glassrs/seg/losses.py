"""The training loss of EBLCNet (needs the ``torch`` extra).

Per stage ``λ1·CE(non-edge) + λ2·Dice(edge) + λ3·CE(merged)``, summed over the stages (the EBLCNet
paper's Eq. 3 and its sum over N layers, following EBLNet):

* the edge truth is a band of ``edge_width`` pixels (EBLNet draws 8) around the contours of the glass
  mask — the mask's own boundary pixels, dilated by a disk of diameter ``edge_width``; the image
  border is not a contour;
* the non-edge truth is the mask with the band ignored;
* the Dice loss is EBLNet's binary form ``1 − (2·Σ p·t + 1) / (Σ (p² + t²) + 1)`` per image, averaged
  over the batch; the cross-entropies are two-class, averaged over the counted pixels.

The default weights (1, 3, 1) are those of EBLNet's training scripts (edge weight 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from ..errors import InputError
from .models import StageOutputs

__all__ = ["IGNORE", "EdgeLoss", "dice_loss", "edge_band", "eblcnet_loss", "LossWeights"]

#: Label of pixels that the cross-entropy skips.
IGNORE = 255


def _disk(diameter: float, device: torch.device, dtype: torch.dtype) -> Tensor:
    r = diameter / 2.0
    n = int(r)
    yy, xx = torch.meshgrid(torch.arange(-n, n + 1), torch.arange(-n, n + 1), indexing="ij")
    return ((yy**2 + xx**2) <= r * r).to(device=device, dtype=dtype)[None, None]


def edge_band(mask: Tensor, width: float = 8.0) -> Tensor:
    """(B, H, W) bool band of ``width`` pixels around the contours of the (B, H, W) glass mask."""
    if mask.ndim != 3:
        raise InputError(f"mask: expected (B, H, W), got {tuple(mask.shape)}")
    if not width >= 1:
        raise InputError(f"edge_width: expected at least 1 pixel, got {width}")
    m = (mask > 0).to(torch.float32)[:, None]
    # erosion by a 3×3 square; replicate padding keeps the image border from counting as a contour
    eroded = -F.max_pool2d(-F.pad(m, (1, 1, 1, 1), mode="replicate"), 3, stride=1)
    contour = m - eroded  # 1 on mask pixels with a background 8-neighbour
    disk = _disk(width, m.device, m.dtype)
    n = disk.shape[-1] // 2
    band = F.conv2d(contour, disk, padding=n) > 0.5
    return band[:, 0]


def dice_loss(prob: Tensor, target: Tensor, smooth: float = 1.0) -> Tensor:
    """EBLNet's binary Dice loss of probabilities ``prob`` against ``target`` (same shape, batch first)."""
    if prob.shape != target.shape:
        raise InputError(
            f"prob, target: expected one shape, got {tuple(prob.shape)} and {tuple(target.shape)}"
        )
    p = prob.reshape(prob.shape[0], -1)
    t = target.reshape(target.shape[0], -1).to(p.dtype)
    num = 2.0 * (p * t).sum(1) + smooth
    den = (p * p + t * t).sum(1) + smooth
    return (1.0 - num / den).mean()


def _ce(logits: Tensor, target: Tensor) -> Tensor:
    counted = (target != IGNORE).sum()
    total = F.cross_entropy(logits, target, ignore_index=IGNORE, reduction="sum")
    return total / counted.clamp(min=1)


@dataclass(frozen=True)
class LossWeights:
    body: float = 1.0  #: λ1, cross-entropy of the non-edge prediction
    edge: float = 3.0  #: λ2, Dice loss of the edge prediction
    merged: float = 1.0  #: λ3, cross-entropy of the merged prediction


def eblcnet_loss(
    out: StageOutputs,
    mask: Tensor,
    weights: LossWeights = LossWeights(),
    edge_width: float = 8.0,
    band: Tensor | None = None,
) -> tuple[Tensor, dict[str, float]]:
    """Total loss of the network's outputs against the (B, H, W) 0/1 mask, and its parts.

    ``band`` may be given (a precomputed :func:`edge_band`), else it is drawn here.
    """
    if mask.ndim != 3:
        raise InputError(f"mask: expected (B, H, W), got {tuple(mask.shape)}")
    target = (mask > 0).long()
    if band is None:
        band = edge_band(mask, edge_width)
    body_t = target.masked_fill(band, IGNORE)
    edge_t = band.to(out.edge[0].dtype)
    total = out.final[0].new_zeros(())
    parts: dict[str, float] = {}
    for i, (final, body, edge) in enumerate(zip(out.final, out.body, out.edge, strict=True)):
        if final.shape[-2:] != mask.shape[-2:]:
            raise InputError(f"mask: expected {tuple(final.shape[-2:])} pixels, got {tuple(mask.shape[-2:])}")
        lb = _ce(body, body_t)
        le = dice_loss(torch.sigmoid(edge[:, 0]), edge_t)
        lm = _ce(final, target)
        total = total + weights.body * lb + weights.edge * le + weights.merged * lm
        parts[f"body{i + 1}"] = float(lb.detach())
        parts[f"edge{i + 1}"] = float(le.detach())
        parts[f"merged{i + 1}"] = float(lm.detach())
    return total, parts


class EdgeLoss:
    """The loss as a callable with fixed weights and band width (for the training loop)."""

    def __init__(self, weights: Sequence[float] = (1.0, 3.0, 1.0), edge_width: float = 8.0):
        if len(weights) != 3 or any(w < 0 for w in weights):
            raise InputError(f"loss weights: expected three values >= 0, got {tuple(weights)}")
        self.weights = LossWeights(*map(float, weights))
        self.edge_width = float(edge_width)

    def __call__(self, out: StageOutputs, mask: Tensor) -> tuple[Tensor, dict[str, float]]:
        return eblcnet_loss(out, mask, self.weights, self.edge_width)
