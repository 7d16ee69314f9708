"""The (intensity, incidence, range) → glass classifier of Jiang et al.: an MLP 3 → 100 → 100 → 2
(ReLU, softmax), trained in torch with the paper's protocol (80 % of the samples to train, 20 % to
test); the weights and the input scaling go into one safetensors file that the core reads for
inference (no torch needed there)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import _core
from ..errors import InputError

__all__ = ["TrainResult", "load_model", "train", "FEATURES"]

FEATURES = ("intensity", "incidence_deg", "range_m")


def load_model(path: str | os.PathLike[str]) -> _core.ConfmapModel:
    """The classifier of a safetensors file, for inference in the core."""
    return _core.ConfmapModel.load(Path(path))


@dataclass
class TrainResult:
    """Accuracy on the held-out 20 % (``test_accuracy``) and on the training 80 %, the sizes, and
    the path the weights were written to."""

    test_accuracy: float
    train_accuracy: float
    n_train: int
    n_test: int
    glass_share: float
    path: Path
    test_index: npt.NDArray[np.int64]


def _torch() -> Any:
    try:
        import torch
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise InputError("confmap train needs torch: pip install 'glassrs[torch]'") from e
    return torch


def build_net(hidden: tuple[int, int] = (100, 100)) -> Any:
    torch = _torch()
    nn = torch.nn
    net = nn.Module()
    net.fc1 = nn.Linear(3, hidden[0])
    net.fc2 = nn.Linear(hidden[0], hidden[1])
    net.fc3 = nn.Linear(hidden[1], 2)
    return net


def forward(net: Any, x: Any) -> Any:
    torch = _torch()
    h = torch.relu(net.fc1(x))
    h = torch.relu(net.fc2(h))
    return net.fc3(h)  # logits; softmax output 1 = glass


def save_weights(path: str | os.PathLike[str], net: Any, mean: np.ndarray, scale: np.ndarray) -> Path:
    from safetensors.torch import save_file

    torch = _torch()
    t = {k: v.detach().to(torch.float32).contiguous().cpu() for k, v in net.state_dict().items()}
    t["input_mean"] = torch.tensor(np.asarray(mean, np.float32))
    t["input_scale"] = torch.tensor(np.asarray(scale, np.float32))
    p = Path(path)
    save_file(
        t,
        str(p),
        metadata={
            "format": "glassrs-confmap",
            "features": ",".join(FEATURES),
            "activation": "relu",
            "output": "softmax[1] = glass",
        },
    )
    return p


def train(
    samples: dict[str, npt.ArrayLike],
    out: str | os.PathLike[str],
    *,
    epochs: int = 20,
    batch: int = 512,
    lr: float = 2e-3,
    seed: int = 0,
    test_share: float = 0.2,
    hidden: tuple[int, int] = (100, 100),
) -> TrainResult:
    """Train on ``samples`` (``intensity``, ``incidence_deg``, ``range_m`` float (N,), ``label``
    (N,) 1 glass / 0 not): a seeded random 80/20 split, inputs standardised with the training part's
    mean and standard deviation, cross-entropy, Adam. Writes the safetensors file ``out``."""
    torch = _torch()
    x = np.column_stack([np.asarray(samples[k], np.float64) for k in FEATURES])
    y = np.asarray(samples["label"]).astype(np.int64)
    if x.shape[0] != y.shape[0] or x.shape[0] < 10:
        raise InputError(
            f"samples: expected ≥ 10 samples with one label each, got {x.shape[0]}, {y.shape[0]}"
        )
    ok = np.isfinite(x).all(1)
    x, y = x[ok], y[ok]
    if not set(np.unique(y)) <= {0, 1} or len(np.unique(y)) < 2:
        raise InputError(f"label: expected both classes 0 and 1, got {np.unique(y)}")
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(y))
    n_test = int(round(test_share * len(y)))
    te, tr = perm[:n_test], perm[n_test:]
    mean = x[tr].mean(0)
    scale = x[tr].std(0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    torch.manual_seed(seed)
    net = build_net(hidden)
    xt = torch.tensor(((x - mean) / scale).astype(np.float32))
    yt = torch.tensor(y)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
    loss_fn = torch.nn.CrossEntropyLoss()
    g = torch.Generator().manual_seed(seed)
    tr_t = torch.tensor(tr)
    for _ in range(epochs):
        order = tr_t[torch.randperm(len(tr_t), generator=g)]
        for k in range(0, len(order), batch):
            idx = order[k : k + batch]
            opt.zero_grad()
            loss = loss_fn(forward(net, xt[idx]), yt[idx])
            loss.backward()
            opt.step()
        sched.step()
    with torch.no_grad():
        pred = forward(net, xt).argmax(1).numpy()
    path = save_weights(out, net, mean, scale)
    return TrainResult(
        test_accuracy=float((pred[te] == y[te]).mean()) if n_test else float("nan"),
        train_accuracy=float((pred[tr] == y[tr]).mean()),
        n_train=len(tr),
        n_test=n_test,
        glass_share=float(y.mean()),
        path=path,
        test_index=np.flatnonzero(ok)[te],
    )


def torch_probs(path: str | os.PathLike[str], x: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """Glass probabilities of (N, 3) samples computed by torch from a weights file (the reference
    the core's inference is checked against)."""
    from safetensors.torch import load_file

    torch = _torch()
    t = load_file(str(path))
    hidden = (t["fc1.weight"].shape[0], t["fc2.weight"].shape[0])
    net = build_net(hidden)
    net.load_state_dict({k: v for k, v in t.items() if k.startswith("fc")})
    xs = (torch.tensor(np.asarray(x, np.float32)) - t["input_mean"]) / t["input_scale"]
    with torch.no_grad():
        return torch.softmax(forward(net, xs), 1)[:, 1].numpy()
