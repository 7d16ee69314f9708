"""EBLCNet: boundary-guided glass segmentation (needs the ``torch`` extra).

The network of the EBLCNet paper (Glass Recognition and Map Optimization Method for Mobile Robot
Based on Boundary Guidance): a dilated backbone, an ASPP head (DeepLabv3+), then ``stages`` serial
RDM → LCFI → Pred stages, each feeding the next.

* :class:`RDM` (from EBLNet, He et al. 2021): the stage input is upsampled to the low-level
  resolution (stride 4) and, concatenated with the reduced low-level feature, gives the *edge*
  feature; the *non-edge* (body) feature is the upsampled input minus the edge feature, fused with a
  deeper backbone level (layer 4 for the first stage, layer 3 for the second, layer 2 for the third).
* :class:`LCFI` (from GDNet, Mei et al. 2020): four chained branches of spatially separable
  convolutions (k = 3, 5, 7, 9 with dilation 1, 2, 3, 4), each in both orders (k×1 then 1×k, and 1×k
  then k×1) and fused, attention (channel and spatial) over the concatenation of the four, ``C/4``
  output channels.
* Pred: the merged feature (body + edge) guided by the edge probability goes through LCFI; its
  context and the merged feature are fused by a 3×3 convolution into the stage feature, which a 1×1
  convolution turns into the stage's glass logits. The last stage also takes the ASPP feature at
  stride 4 (as EBLNet's last cascade does).

Every stage has three heads: non-edge (2-class logits, trained with cross-entropy outside the edge
band), edge (1 logit, trained with the Dice loss) and merged (2-class logits, cross-entropy). The
paper names the blocks and their order, not every layer width; the widths here follow EBLNet
(256 channels, a 48-channel low-level skip) and are parameters of :class:`EBLCNet`.

Weights come only from local files (``pretrained=PATH``): a torchvision state dict read with
``torch.load(weights_only=True)`` or a ``.safetensors`` file; nothing is downloaded.
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from ..errors import FormatError, InputError, SourceError

__all__ = [
    "ASPP",
    "BACKBONES",
    "Backbone",
    "CBAM",
    "EBLCNet",
    "LCFI",
    "Pipeline",
    "RDM",
    "StageOutputs",
    "count_parameters",
    "load_state_file",
]

#: ImageNet statistics the torchvision backbones were trained with (the model normalises inside).
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)

#: Backbone names and their output channels (layer1, layer2, layer3, layer4).
BACKBONES: dict[str, tuple[int, int, int, int]] = {
    "resnet18": (64, 128, 256, 512),
    "resnet50": (256, 512, 1024, 2048),
    "resnet101": (256, 512, 1024, 2048),
    "resnext101_32x8d": (256, 512, 1024, 2048),
    "mobilenet_v3_small": (16, 24, 48, 576),
    "mobilenet_v3_large": (24, 40, 112, 960),
}
#: MobileNetV3: indices of the feature blocks whose outputs are the four levels.
_MOBILE_TAPS = {"mobilenet_v3_small": (1, 3, 8, 12), "mobilenet_v3_large": (3, 6, 12, 16)}


def _cbr(
    cin: int, cout: int, kernel: Any = 3, padding: Any = 1, dilation: Any = 1, bias: bool = True
) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, 1, padding, dilation=dilation, bias=bias),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


def _up(x: Tensor, like: Tensor) -> Tensor:
    return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=True)


def _up_to(x: Tensor, size: Sequence[int]) -> Tensor:
    return F.interpolate(x, size=tuple(size), mode="bilinear", align_corners=True)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


# --------------------------------------------------------------------------------------------------
# attention and LCFI (GDNet)


class CBAM(nn.Module):
    """Channel then spatial attention in GDNet's form: the channel gate from the average-pooled
    feature (an MLP with a ``reduction`` bottleneck), the spatial gate from the channel mean (a 7×7
    convolution without bias and a batch norm)."""

    def __init__(self, channels: int, reduction: int = 16):
        super().__init__()
        if channels < reduction or channels % reduction:
            raise InputError(f"channels: expected a multiple of {reduction}, got {channels}")
        self.mlp = nn.Sequential(
            nn.Linear(channels, channels // reduction),
            nn.ReLU(inplace=True),
            nn.Linear(channels // reduction, channels),
        )
        self.spatial = nn.Sequential(nn.Conv2d(1, 1, 7, 1, 3, bias=False), nn.BatchNorm2d(1))

    def forward(self, x: Tensor) -> Tensor:
        w = self.mlp(x.mean(dim=(2, 3)))
        x = x * torch.sigmoid(w)[:, :, None, None]
        s = self.spatial(x.mean(dim=1, keepdim=True))
        return x * torch.sigmoid(s)


class _SeparableBranch(nn.Module):
    """One LCFI branch: k×1 → 1×k and 1×k → k×1 (dilated), concatenated and fused by a 3×3 conv."""

    def __init__(self, cin: int, cout: int, k: int, dilation: int):
        super().__init__()
        p = (k // 2) * dilation
        vertical = ((k, 1), (p, 0), (dilation, 1))
        horizontal = ((1, k), (0, p), (1, dilation))

        def sep(first: tuple[Any, Any, Any], second: tuple[Any, Any, Any]) -> nn.Sequential:
            return nn.Sequential(
                nn.Conv2d(cin, cout, first[0], 1, first[1], dilation=first[2]),
                nn.Conv2d(cout, cout, second[0], 1, second[1], dilation=second[2]),
                nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True),
            )

        self.vh = sep(vertical, horizontal)
        self.hv = sep(horizontal, vertical)
        self.fusion = _cbr(2 * cout, cout)

    def forward(self, x: Tensor) -> Tensor:
        return self.fusion(torch.cat((self.vh(x), self.hv(x)), 1))


class LCFI(nn.Module):
    """Large-field contextual feature integration (GDNet): ``channels`` in, ``channels / 4`` out.

    Each of the four branches reduces the input to ``C/4`` channels (3×3), the second to fourth
    branch also take the previous branch's output (branches chained), then runs the separable
    convolutions of size k = 3, 5, 7, 9 (dilation 1, 2, 3, 4) in both orders. The four outputs are
    concatenated, weighted by :class:`CBAM` and reduced to ``C/4`` channels. ``LCFI(256)`` has
    1,609,731 parameters, as GDNet's block.
    """

    KERNELS = (3, 5, 7, 9)

    def __init__(self, channels: int, dilations: Sequence[int] = (1, 2, 3, 4)):
        super().__init__()
        if channels < 16 or channels % 16:
            raise InputError(f"channels: expected a multiple of 16, got {channels}")
        if len(dilations) != 4 or any(int(d) < 1 for d in dilations):
            raise InputError(f"dilations: expected four values >= 1, got {tuple(dilations)}")
        self.channels = channels
        q = channels // 4
        self.reductions = nn.ModuleList(_cbr(channels, q) for _ in range(4))
        self.branches = nn.ModuleList(
            _SeparableBranch(q if i == 0 else 2 * q, q, k, int(d))
            for i, (k, d) in enumerate(zip(self.KERNELS, dilations, strict=True))
        )
        self.attention = CBAM(channels)
        self.out = _cbr(channels, q)

    def forward(self, x: Tensor) -> Tensor:
        outs: list[Tensor] = []
        for i, (red, br) in enumerate(zip(self.reductions, self.branches, strict=True)):
            r = red(x)
            outs.append(br(r if i == 0 else torch.cat((r, outs[-1]), 1)))
        return self.out(self.attention(torch.cat(outs, 1)))


# --------------------------------------------------------------------------------------------------
# RDM (EBLNet)


class RDM(nn.Module):
    """Refined differential module (EBLNet): splits a stage input into edge and non-edge features.

    ``forward(x, low, deep)``: ``x`` the stage input (``width`` channels, stride 8), ``low`` the
    reduced low-level feature (``skip`` channels, stride 4), ``deep`` a deeper backbone level
    (``deep_channels``). Returns ``(edge, body)``, both ``width`` channels at the stride of ``low``:
    ``edge = f([up(x), low])``, ``body = g([up(x) − edge, up(h(deep))])``.
    """

    def __init__(self, width: int = 256, skip: int = 48, deep_channels: int = 2048, groups: int = 8):
        super().__init__()
        if width % groups or (width + skip) % groups:
            raise InputError(f"width, skip: expected multiples of {groups}, got {width} and {skip}")
        self.edge = nn.Sequential(
            nn.Conv2d(width + skip, width, 3, 1, 1, groups=groups, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
        )
        self.deep = nn.Conv2d(deep_channels, skip, 1, bias=False)
        self.fuse = nn.Conv2d(width + skip, width, 1, bias=False)

    def forward(self, x: Tensor, low: Tensor, deep: Tensor) -> tuple[Tensor, Tensor]:
        up = _up(x, low)
        edge = self.edge(torch.cat((up, low), 1))
        body = self.fuse(torch.cat((up - edge, _up(self.deep(deep), low)), 1))
        return edge, body


class ASPP(nn.Module):
    """Atrous spatial pyramid pooling (DeepLabv3+): 1×1, three dilated 3×3 and an image-pooling
    branch, each ``out`` channels, concatenated (``5·out`` channels)."""

    def __init__(self, cin: int, out: int = 256, rates: Sequence[int] = (12, 24, 36)):
        super().__init__()
        self.branches = nn.ModuleList([_cbr(cin, out, 1, 0, bias=False)])
        for r in rates:
            self.branches.append(_cbr(cin, out, 3, int(r), int(r), bias=False))
        self.pool = _cbr(cin, out, 1, 0, bias=False)

    def forward(self, x: Tensor) -> Tensor:
        pooled = self.pool(x.mean(dim=(2, 3), keepdim=True)).expand(-1, -1, x.shape[2], x.shape[3])
        return torch.cat([b(x) for b in self.branches] + [pooled], 1)


# --------------------------------------------------------------------------------------------------
# backbones


def load_state_file(path: str | Path) -> dict[str, Tensor]:
    """Tensors of a local weights file: ``.safetensors``, else a torch file through
    ``torch.load(weights_only=True)`` (a state dict, or a dict holding one under ``state_dict``)."""
    p = Path(path)
    if not p.is_file():
        raise SourceError(f"weights: no such file: {p}")
    try:
        if p.suffix == ".safetensors":
            from safetensors.torch import load_file

            state: Any = load_file(str(p))
        else:
            state = torch.load(p, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, EOFError, OSError, RuntimeError, ValueError, KeyError, TypeError) as e:
        raise FormatError(f"weights: {p} is not a readable safetensors or torch weights file: {e}") from e
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict) or not all(isinstance(v, Tensor) for v in state.values()):
        raise FormatError(f"weights: {p} holds no state dict of tensors")
    return state


def _dilate_basic_layer(layer: Any, dilation: int, previous: int) -> None:
    """Output stride of a BasicBlock layer kept (stride 1), its 3×3 convolutions dilated instead."""
    for i, block in enumerate(layer):
        d1 = previous if i == 0 else dilation
        block.conv1.stride = (1, 1)
        block.conv1.dilation, block.conv1.padding = (d1, d1), (d1, d1)
        block.conv2.dilation, block.conv2.padding = (dilation, dilation), (dilation, dilation)
        if block.downsample is not None:
            block.downsample[0].stride = (1, 1)


class Backbone(nn.Module):
    """A torchvision trunk with the given output stride (default 8, MobileNetV3 16); ``forward``
    returns four levels at
    strides 4, 8 and (without dilation) 16, 32.

    ResNet / ResNeXt (output stride 8, 16 or 32): layers 3 and 4 trade their stride for dilation
    (torchvision's ``replace_stride_with_dilation``; for ResNet-18's basic blocks the same is done on
    the convolutions); the levels are the outputs of layers 1 to 4. MobileNetV3 (output stride 16 or
    32, torchvision's ``dilated``): the outputs of the last blocks at strides 4, 8, 16 and of the
    last layer. ``pretrained`` is a local file of torchvision's ImageNet weights for that
    architecture (its classifier is ignored).
    """

    def __init__(
        self, name: str = "resnet50", output_stride: int | None = None, pretrained: str | Path | None = None
    ):
        super().__init__()
        import torchvision.models as tvm

        if name not in BACKBONES:
            raise InputError(f"backbone: expected one of {sorted(BACKBONES)}, got {name!r}")
        mobile = name.startswith("mobilenet")
        if output_stride is None:
            output_stride = 16 if mobile else 8
        strides = (16, 32) if mobile else (8, 16, 32)
        if output_stride not in strides:
            raise InputError(f"output_stride: expected one of {strides} for {name}, got {output_stride}")
        self.name = name
        self.output_stride = output_stride
        self.channels = BACKBONES[name]
        head = "classifier." if mobile else "fc."
        net: Any  # a torchvision model, its layers patched below
        if mobile:
            ctor = tvm.mobilenet_v3_small if name == "mobilenet_v3_small" else tvm.mobilenet_v3_large
            net = ctor(weights=None, dilated=output_stride == 16)
            # torchvision builds MobileNetV3's batch norms with momentum 0.01 (its long ImageNet
            # schedule); 0.1, as everywhere else in the network, lets the running statistics follow
            # short fine-tuning runs
            for mod in net.modules():
                if isinstance(mod, nn.BatchNorm2d):
                    mod.momentum = 0.1
        elif name == "resnet18":
            net = tvm.resnet18(weights=None)
            if output_stride <= 16:
                _dilate_basic_layer(
                    net.layer4, 4 if output_stride == 8 else 2, 2 if output_stride == 8 else 1
                )
            if output_stride == 8:
                _dilate_basic_layer(net.layer3, 2, 1)
        else:
            dil = {8: [False, True, True], 16: [False, False, True], 32: [False, False, False]}[output_stride]
            ctor = {
                "resnet50": tvm.resnet50,
                "resnet101": tvm.resnet101,
                "resnext101_32x8d": tvm.resnext101_32x8d,
            }
            net = ctor[name](weights=None, replace_stride_with_dilation=dil)
        if pretrained is not None:
            state = {k: v for k, v in load_state_file(pretrained).items() if not k.startswith(head)}
            own = {k for k in net.state_dict() if not k.startswith(head)}
            missing, unexpected = sorted(own - state.keys()), sorted(state.keys() - own)
            if missing or unexpected:
                raise FormatError(
                    f"pretrained: {pretrained} does not hold {name} weights: {len(missing)} keys missing "
                    f"(e.g. {missing[:3]}), {len(unexpected)} unexpected (e.g. {unexpected[:3]})"
                )
            try:
                net.load_state_dict(state, strict=False)
            except RuntimeError as e:
                raise FormatError(
                    f"pretrained: {pretrained} has tensors of other shapes than {name}: {e}"
                ) from e
        self.taps: tuple[int, ...] = ()
        if mobile:
            self.features = net.features
            self.taps = _MOBILE_TAPS[name]
        else:
            self.stem = nn.Sequential(net.conv1, net.bn1, net.relu, net.maxpool)
            self.layer1, self.layer2, self.layer3, self.layer4 = (
                net.layer1,
                net.layer2,
                net.layer3,
                net.layer4,
            )

    def forward(self, x: Tensor) -> list[Tensor]:
        if self.taps:
            outs = []
            for i, layer in enumerate(self.features):
                x = layer(x)
                if i in self.taps:
                    outs.append(x)
            return outs
        x = self.stem(x)
        l1 = self.layer1(x)
        l2 = self.layer2(l1)
        l3 = self.layer3(l2)
        return [l1, l2, l3, self.layer4(l3)]


# --------------------------------------------------------------------------------------------------
# EBLCNet


@dataclass
class StageOutputs:
    """Logits at the input resolution, one entry per stage (first to last)."""

    final: list[Tensor]  #: (B, 2, H, W) merged prediction
    body: list[Tensor]  #: (B, 2, H, W) non-edge prediction
    edge: list[Tensor]  #: (B, 1, H, W) edge prediction


class _Stage(nn.Module):
    def __init__(self, width: int, skip: int, deep_channels: int, last: bool):
        super().__init__()
        self.rdm = RDM(width, skip, deep_channels)
        self.body_head = nn.Sequential(_cbr(width, width, bias=False), nn.Conv2d(width, 2, 1, bias=False))
        self.edge_pre = _cbr(width, width, bias=False)
        self.edge_out = nn.Conv2d(width, 1, 1, bias=False)
        self.lcfi = LCFI(width)
        cin = width + width // 4 + (width if last else 0)
        pre: list[nn.Module] = [_cbr(cin, width, bias=False)]
        if last:
            pre.append(_cbr(width, width, bias=False))
        self.pred_pre = nn.Sequential(*pre)
        self.pred_out = nn.Conv2d(width, 2, 1, bias=False)
        self.last = last

    def forward(
        self, x: Tensor, low: Tensor, deep: Tensor, aspp_fine: Tensor
    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        edge, body = self.rdm(x, low, deep)
        body_logit = self.body_head(body)
        edge_logit = self.edge_out(self.edge_pre(edge))
        merged = body + edge
        # the edge probability guides the context block (not trained through this path, as EBLNet)
        guide = torch.sigmoid(edge_logit.detach())
        ctx = self.lcfi(merged * (1.0 + guide))
        parts = [merged, ctx] + ([aspp_fine] if self.last else [])
        feat = self.pred_pre(torch.cat(parts, 1))
        return feat, self.pred_out(feat), body_logit, edge_logit


class EBLCNet(nn.Module):
    """EBLCNet with ``stages`` serial RDM → LCFI → Pred stages on a dilated backbone.

    ``backbone``: a name of :data:`BACKBONES` or a :class:`Backbone`. The model takes RGB images as
    float (B, 3, H, W) in [0, 1] (ImageNet normalisation is done inside) of any size;
    ``forward`` returns :class:`StageOutputs`, :meth:`probability` the glass probability
    (B, H, W) of the last stage.
    """

    mean: Tensor
    std: Tensor

    def __init__(
        self,
        backbone: str | Backbone = "resnet50",
        stages: int = 2,
        width: int = 256,
        skip: int = 48,
        output_stride: int | None = None,
        pretrained: str | Path | None = None,
    ):
        super().__init__()
        if not 1 <= int(stages) <= 4:
            raise InputError(f"stages: expected 1 to 4, got {stages}")
        if width < 16 or width % 16:
            raise InputError(f"width: expected a multiple of 16, got {width}")
        if isinstance(backbone, str):
            backbone = Backbone(backbone, output_stride=output_stride, pretrained=pretrained)
        self.backbone = backbone
        self.stages = int(stages)
        self.width = width
        ch = backbone.channels
        # ASPP rates scale with the stride of the deepest feature (6, 12, 18 at stride 16)
        k = 16 // backbone.output_stride if backbone.output_stride <= 16 else 1
        rates = (6 * k, 12 * k, 18 * k) if backbone.output_stride <= 16 else (3, 6, 9)
        self.aspp = ASPP(ch[3], width, rates)
        self.aspp_reduce = nn.Conv2d(5 * width, width, 1, bias=False)
        self.low = nn.Conv2d(ch[0], skip, 1, bias=False)
        deep = [ch[3], ch[2], ch[1], ch[0]]
        self.blocks = nn.ModuleList(
            _Stage(width, skip, deep[i], last=i == self.stages - 1) for i in range(self.stages)
        )
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, x: Tensor) -> StageOutputs:
        if x.ndim != 4 or x.shape[1] != 3:
            raise InputError(f"x: expected (B, 3, H, W), got {tuple(x.shape)}")
        size = x.shape[-2:]
        feats = self.backbone((x - self.mean) / self.std)
        aspp = self.aspp_reduce(self.aspp(feats[3]))
        low = self.low(feats[0])
        aspp_fine = _up(aspp, low)
        out = StageOutputs([], [], [])
        inp = aspp
        for i, block in enumerate(self.blocks):
            feat, final, body, edge = block(inp, low, feats[3 - i], aspp_fine)
            out.final.append(_up_to(final, size))
            out.body.append(_up_to(body, size))
            out.edge.append(_up_to(edge, size))
            inp = F.interpolate(feat, size=aspp.shape[-2:], mode="bilinear", align_corners=True)
        return out

    def logits(self, x: Tensor) -> Tensor:
        """(B, 2, H, W) logits of the last stage's merged prediction."""
        return self.forward(x).final[-1]

    def probability(self, x: Tensor) -> Tensor:
        """(B, H, W) glass probability of the last stage."""
        return torch.softmax(self.logits(x), dim=1)[:, 1]


class Pipeline(nn.Module):
    """The network as ``glassrs seg export`` writes it: (B, 3, H, W) float in [0, 1] → (B, H, W)
    glass probability of the last stage (softmax of its two-class logits)."""

    def __init__(self, model: EBLCNet):
        super().__init__()
        self.model = model

    def forward(self, x: Tensor) -> Tensor:
        return self.model.probability(x)
