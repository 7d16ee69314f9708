"""Labelled (intensity, incidence, range) samples of 16-line frames, for training the classifier
of the ``confmap`` method on a LiDAR: the frames of the simulator's scene families, through the
real packet path, labelled by the simulator's truth (1 for the pane's own returns, GLASS; 0 for
every other return, those that passed through glass included)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..errors import InputError
from ..labels import Label


def frame_samples(
    frames: Sequence[Any], labels: Sequence[np.ndarray], max_neighbour_m: float = 0.5
) -> dict[str, np.ndarray]:
    """Samples of frames and their (R, C) truth labels: the returns whose incidence the frame
    gives (a surface normal from its neighbours)."""
    if len(frames) != len(labels):
        raise InputError(f"labels: expected one array per frame ({len(frames)}), got {len(labels)}")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("intensity", "incidence_deg", "range_m", "label")}
    for f, lab in zip(frames, labels, strict=True):
        lab = np.asarray(lab)
        r = np.asarray(f.range)[:, : lab.shape[1]]
        if lab.shape != r.shape:
            raise InputError(f"labels: expected shape {r.shape} like the frame, got {lab.shape}")
        inc = np.asarray(_core.frame_incidence(f, max_neighbour_m))[:, : lab.shape[1]]
        ok = np.isfinite(r) & np.isfinite(inc) & (lab != Label.NONE)
        parts["intensity"].append(np.asarray(f.intensity)[:, : lab.shape[1]][ok])
        parts["incidence_deg"].append(inc[ok])
        parts["range_m"].append(r[ok])
        parts["label"].append((lab[ok] == Label.GLASS).astype(np.uint8))
    return {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}


def family_samples(
    families: Iterable[str], seeds: Iterable[int], frames: int = 20, sensor: str = "VLP-16"
) -> dict[str, np.ndarray]:
    """Samples of every (family, seed): the walk simulated, encoded to sensor packets and
    decoded (as ``glassrs eval`` does), labelled by the truth. Tune on seeds 0–99 only."""
    from .. import sim
    from ..eval import _decode

    out: dict[str, list[np.ndarray]] = {}
    for fam in families:
        for seed in seeds:
            draw = sim.family(fam, int(seed))
            sim_frames, truth = draw.simulate(sensor, frames=frames)
            s = frame_samples(_decode(sim_frames, sensor), list(truth.labels))
            for k, v in s.items():
                out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}
