"""The paper's three experiments on the simulator's scenes (glass wall at 3 m, double glazing at 2 m,
two panes at 2 m and 4 m with objects 2.5–12 m behind), with the paper's Table 1 and Table 2 metrics
against the simulator's ground truth. The threshold is calibrated on random rooms (seeds 100–102), the
scenes are evaluated with other seeds (noise and the scene's path)."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import Label

sim = pytest.importorskip("glassrs.sim")
from glassrs.detect.ring_variance import RingVarianceDetector, calibrate  # noqa: E402

SCENES = ["office_glass_wall", "double_glazing", "two_panes"]
CAL_SEEDS = (100, 101, 102)
BEYOND_M = 0.1
TEST_SEEDS = (7, 8)


def metrics(dets, truth):
    lab = np.stack([d.labels for d in dets])
    rng = np.stack([d.range_m for d in dets])
    g = truth.labels == Label.BEHIND_GLASS
    other = np.isin(truth.labels, [Label.OPAQUE, Label.GLASS, Label.REFLECTION]) & np.isfinite(truth.range_m)
    hit = lab == Label.BEHIND_GLASS
    # through-glass returns more than 0.1 m (about 3x the VLP-16's typical range accuracy) behind the
    # pane: the nearer ones (the floor at a pane's foot, a frame just behind its edge) cannot be told
    # from a return on the pane and fall into the pane's own map cell
    beyond = g & (truth.range_m - truth.glass_range_m > BEYOND_M)
    both = g & hit & np.isfinite(truth.glass_range_m)
    rmsd = float(np.sqrt(np.mean((rng[both] - truth.glass_range_m[both]) ** 2))) if both.any() else np.nan
    return {
        "glass_points": int(g.sum()),
        "other_points": int(other.sum()),
        "detected": float(hit[g].mean()) if g.any() else np.nan,
        "detected_beyond": float(hit[beyond].mean()) if beyond.any() else np.nan,
        "rejected": float((~hit[other]).mean()),
        "rmsd_m": rmsd,
    }


@pytest.fixture(scope="module")
def config():
    frames, labels = [], []
    for s in CAL_SEEDS:
        fr, truth = sim.random_scene(s).simulate(frames=2, seed=s)
        frames += fr
        labels += list(truth.labels)
    cfg, cal = calibrate(frames, labels)
    return cfg


def run_scene(name, cfg, seed):
    frames, truth = sim.scene(name).simulate(frames=3, seed=seed)
    dets = RingVarianceDetector(cfg).detect_many(frames)
    return metrics(dets, truth)


@pytest.mark.parametrize("name", SCENES)
def test_paper_experiments(config, name):
    rows = [run_scene(name, config, s) for s in TEST_SEEDS]
    m = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    print(f"\n{name}: {m}")
    assert m["glass_points"] > 0
    # paper: 96.2 % detected, RMSD 0.0429 m; the goal is >= 98 % on both rates and <= 0.02 m
    assert m["detected"] >= 0.98, m
    assert m["detected_beyond"] >= 0.98, m
    assert m["rejected"] >= 0.98, m
    assert m["rmsd_m"] <= 0.02, m
    assert m["detected"] >= REACHED[name]["detected"], m
    assert not m["rmsd_m"] > REACHED[name]["rmsd_m"], m  # NaN when nothing was detected


# Levels reached (seeds 7, 8; see docs/ring_variance.md), asserted with some margin. Of all
# through-glass returns 99.2-99.6 % are detected, including the part of the opening's reveal seen
# through the pane just beyond a span's end; the rest lie within a few cm of the pane (floor at its
# foot, frame behind its edge) or on a ring that meets the pane directly. The RMSD goal (<= 0.02 m)
# is met on every scene (seeds 7, 8: 0.009, 0.009, 0.003 m): the panes are set back from the wall
# face around them (frameless in a 10 cm wall, or in a frame), and the corrected ranges are put on
# the wall face shifted by the pane's depth, from direct pane returns or from where the opening's
# reveal dims behind the pane.
REACHED = {
    "office_glass_wall": {"detected": 0.985, "rmsd_m": 0.02},
    "double_glazing": {"detected": 0.985, "rmsd_m": 0.02},
    "two_panes": {"detected": 0.985, "rmsd_m": 0.02},
}


def test_grid_on_the_office_scene(config):
    """Occupancy grid of the glass-wall office, raw vs corrected, against the true pane cells (the
    simulator's true first-pane point of every beam that met glass)."""
    from glassrs.maps import grid_from_frames

    frames, truth = sim.scene("office_glass_wall").simulate(frames=3, seed=9)
    dets = RingVarianceDetector(config).detect_many(frames)
    poses = list(truth.poses)
    kw = dict(resolution=0.05, z_band=(0.1, 2.0))
    raw = grid_from_frames(frames, poses, **kw)
    x0, y0 = raw.origin
    h, w = raw.shape
    bounds = (x0, y0, x0 + w * 0.05, y0 + h * 0.05)
    cor = grid_from_frames(frames, poses, points=[d.points for d in dets], bounds=bounds, **kw)
    cells = set()
    for f, pose, gr in zip(frames, truth.poses, truth.glass_range_m, strict=True):
        ok = np.isfinite(gr) & np.isfinite(np.asarray(f.range))
        scale = np.where(ok, gr / np.where(ok, np.asarray(f.range), 1.0), np.nan)
        p = np.stack(
            [
                np.asarray(f.x)[ok] * scale[ok],
                np.asarray(f.y)[ok] * scale[ok],
                np.asarray(f.z)[ok] * scale[ok],
                np.ones(ok.sum()),
            ]
        )
        wp = pose @ p
        for xw, yw, zw in wp[:3].T:
            c = raw.cell(xw, yw)
            if c is not None and 0.1 <= zw <= 2.0:
                cells.add(c)
    assert cells
    idx = tuple(np.array(sorted(cells)).T)
    p_raw, p_cor = raw.probability()[idx], cor.probability()[idx]
    raw_free, raw_occ, cor_occ = (p_raw < 0.25).mean(), (p_raw > 0.65).mean(), (p_cor > 0.65).mean()
    print(f"\npane cells {len(cells)}: raw free {raw_free:.2f}, raw occupied {raw_occ:.2f},", end=" ")
    print(f"corrected occupied {cor_occ:.2f}")
    # with raw data the pane is mostly cleared; the correction marks part of it occupied (as far as
    # the filter detects the pane, see the detection rates above)
    assert raw_free > 0.5 and cor_occ > raw_occ
