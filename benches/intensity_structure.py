"""Intensity + local-structure detector (Ye et al. 2023): figures on the simulator's scene families
and the speed bench against a straightforward numpy + scipy implementation of the same steps.

    python benches/intensity_structure.py eval  [--seeds 1000:1010] [--frames 20] [--sensor VLP-16]
                                                [--ablation none|no_intensity|no_structure] [--set k=v ...]
    python benches/intensity_structure.py distance [--seeds 1000:1040]
    python benches/intensity_structure.py bench [--frames 20]

Protocol of ``eval`` (per frame, pooled over the families): a pane is *present* in a frame when a
beam meets it within DistanceThreshold (truth ``glass_range_m`` < 2 m) and it is *recognised* when
the detector labels at least one of its beams GLASS or BEHIND_GLASS. R_f = frames with a present
pane recognised / frames with a present pane; R_g = panes (draw, pane id) recognised in some frame /
panes present in some frame; R_c = flagged returns that the truth labels GLASS or BEHIND_GLASS /
flagged returns. Through-glass: BEHIND_GLASS returns of present panes that are flagged. False
alarms: flagged returns / returns on the glass-free ``hard_negatives`` family. RMSD: reconstructed
BEHIND_GLASS returns against the true pane distance along the beam.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from typing import Any

import glassrs.sim as sim
import numpy as np
from glassrs.detect.intensity_structure import IntensityStructureDetector


def _seeds(s: str) -> list[int]:
    a, b = s.split(":")
    return list(range(int(a), int(b)))


def _parse_set(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for it in items:
        k, v = it.split("=", 1)
        if v in ("true", "false"):
            out[k] = v == "true"
        elif v.isdigit():
            out[k] = int(v)
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def evaluate(
    seeds: list[int],
    frames: int,
    sensor: str,
    overrides: dict[str, Any],
    families: list[str] | None = None,
    use_poses: bool = True,
) -> dict[str, Any]:
    fams = families or sim.family_names()
    per_family: dict[str, dict[str, float]] = {}
    tot = defaultdict(float)
    panes_present: set[tuple[str, int, int]] = set()
    panes_found: set[tuple[str, int, int]] = set()
    sq_err: list[np.ndarray] = []
    for fam in fams:
        acc = defaultdict(float)
        for seed in seeds:
            fd = sim.family(fam, seed)
            fr, tr = fd.simulate(sensor, frames=frames)
            det = IntensityStructureDetector(**overrides)
            for k, f in enumerate(fr):
                d = det.detect(f, tr.poses[k] if use_poses else None)
                lab, pane = tr.labels[k], tr.pane_id[k]
                gr = tr.glass_range_m[k]
                flagged = (d.labels == 2) | (d.labels == 3)
                truth = (lab == 2) | (lab == 3)
                near = np.isfinite(gr) & (gr < 2.0) & (pane >= 0)
                present = set(np.unique(pane[near]).tolist())
                hit = set(np.unique(pane[flagged & (pane >= 0)]).tolist())
                acc["flagged"] += flagged.sum()
                acc["correct"] += (flagged & truth).sum()
                acc["returns"] += np.isfinite(d.raw_range_m).sum()
                if present:
                    acc["frames_glass"] += 1
                    acc["frames_found"] += bool(present & hit)
                    for p in present:
                        panes_present.add((fam, seed, p))
                        if p in hit:
                            panes_found.add((fam, seed, p))
                    beh = (lab == 3) & near
                    acc["behind"] += beh.sum()
                    acc["behind_found"] += (beh & flagged).sum()
                rec = d.reconstructed & (lab == 3) & np.isfinite(gr)
                if rec.any():
                    e = (d.range_m[rec] - gr[rec]).astype(np.float64)
                    sq_err.append(e * e)
                    acc["rec"] += rec.sum()
                acc["frames"] += 1
        per_family[fam] = dict(acc)
        for k2, v in acc.items():
            tot[k2] += v
    se = np.concatenate(sq_err) if sq_err else np.zeros(0)

    def pct(a: float, b: float) -> float:
        return 100.0 * a / b if b else float("nan")

    fams_out = {}
    for fam, a in per_family.items():
        fams_out[fam] = {
            "R_f": pct(a.get("frames_found", 0), a.get("frames_glass", 0)),
            "R_c": pct(a.get("correct", 0), a.get("flagged", 0)),
            "through": pct(a.get("behind_found", 0), a.get("behind", 0)),
            "flag_share": pct(a.get("flagged", 0), a.get("returns", 0)),
            "frames_glass": a.get("frames_glass", 0),
        }
    return {
        "R_f": pct(tot["frames_found"], tot["frames_glass"]),
        "R_g": pct(len(panes_found), len(panes_present)),
        "R_c": pct(tot["correct"], tot["flagged"]),
        "through": pct(tot["behind_found"], tot["behind"]),
        "rmsd_m": float(np.sqrt(se.mean())) if se.size else float("nan"),
        "reconstructed": int(se.size),
        "frames": int(tot["frames"]),
        "frames_glass": int(tot["frames_glass"]),
        "panes": len(panes_present),
        "families": fams_out,
    }


def _print(res: dict[str, Any]) -> None:
    print(
        f"R_f {res['R_f']:.2f} %  R_g {res['R_g']:.2f} %  R_c {res['R_c']:.2f} %  through-glass "
        f"{res['through']:.2f} %  RMSD {1000 * res['rmsd_m']:.1f} mm ({res['reconstructed']} pts)  "
        f"frames {res['frames']} with glass {res['frames_glass']}  panes {res['panes']}"
    )
    for fam, a in res["families"].items():
        print(
            f"  {fam:24s} R_f {a['R_f']:6.2f}  R_c {a['R_c']:6.2f}  through {a['through']:6.2f}  "
            f"flagged {a['flag_share']:.3f} % of returns  ({int(a['frames_glass'])} glass frames)"
        )


def distance_table(seeds: list[int], sensor: str, overrides: dict[str, Any]) -> None:
    """The paper's Table III: a framed pane of a glass parapet (1.1 m tall, 1.2–2 m wide, yawed
    by up to ±8°) square to the sensor at 0.5, 0.75, 1.25 and 1.5 m, an atrium wall 6 m behind;
    one draw per seed (pane size, yaw, offset, physics seed), 5 frames each."""
    print("distance  y'-size of the glass returns  R_f      R_g      R_c")
    for dist in (0.5, 0.75, 1.25, 1.5):
        fr_found = fr_tot = 0
        panes = found = 0
        flagged = correct = 0
        sizes = []
        for seed in seeds:
            rng = np.random.default_rng(seed)
            w = rng.uniform(1.2, 2.0)
            yaw = np.radians(rng.uniform(-8, 8))
            off = rng.uniform(-0.3, 0.3)
            c = np.array([dist, off])
            t = np.array([-np.sin(yaw), np.cos(yaw)]) * w / 2
            b = sim.SceneBuilder(f"table3_{dist}_{seed}").room([-3, -4], [dist + 6, 4], height=3.0)
            b.pane(c - t, c + t, height=1.1, base=0.0, frame=0.05)
            b.sensor([0.0, 0.0, 0.6])
            scene = b.build()
            fr, tr = scene.simulate(sensor, frames=5, seed=seed)
            det = IntensityStructureDetector(**overrides)
            got = False
            for k, f in enumerate(fr):
                d = det.detect(f)
                lab, pane = tr.labels[k], tr.pane_id[k]
                fl = (d.labels == 2) | (d.labels == 3)
                truth = (lab == 2) | (lab == 3)
                flagged += int(fl.sum())
                correct += int((fl & truth).sum())
                fr_tot += 1
                hit = bool((fl & (pane == 0)).any())
                fr_found += hit
                got |= hit
                spec = (d.labels == 2) & (np.asarray(f.intensity) >= 40)
                if spec.any():
                    z = np.asarray(f.z)[spec]
                    sizes.append(1000 * float(z.max() - z.min()))
            panes += 1
            found += got
        size = float(np.median(sizes)) if sizes else float("nan")
        print(
            f"{dist:5.2f} m   {size:6.0f} mm                     "
            f"{100 * fr_found / fr_tot:6.2f}%  {100 * found / panes:6.2f}%  "
            f"{100 * correct / max(flagged, 1):6.2f}%"
        )


def _reference(frame: Any, cfg: dict[str, Any]) -> int:
    """The same steps as the core's per-frame pass, written the straightforward way with numpy and
    scipy (a cKDTree for the cone suppression and the cylinder sub-clouds, numpy.gradient for the
    divergence): returns the number of accepted peaks."""
    from scipy.spatial import cKDTree

    rng = np.asarray(frame.range, np.float64).ravel()
    it = np.asarray(frame.intensity, np.float64).ravel()
    xyz = np.stack([np.asarray(frame.x).ravel(), np.asarray(frame.y).ravel(), np.asarray(frame.z).ravel()], 1)
    ok = np.isfinite(rng)
    pts, rg, ii = xyz[ok].astype(np.float64), rng[ok], it[ok]
    cand = np.where((rg < cfg["distance_threshold_m"]) & (ii > cfg["intensity_threshold"]))[0]
    cand = cand[np.argsort(-ii[cand], kind="stable")]
    dirs = pts[cand] / rg[cand, None]
    cos_half = np.cos(np.radians(cfg["range_threshold_deg"] / 2))
    kept: list[int] = []
    for j in range(len(cand)):
        if not kept or np.max(dirs[kept] @ dirs[j]) < cos_half:
            kept.append(j)
    tree = cKDTree(pts)
    r, h2, cell = cfg["radius_m"], cfg["height_m"] / 2, cfg["cell_m"]
    accepted = 0
    for j in kept:
        i = cand[j]
        p = pts[i]
        n = p / np.linalg.norm(p)
        xa = np.cross(n, [0.0, 0.0, 1.0])
        xa /= np.linalg.norm(xa)
        ya = np.cross(xa, n)
        nb = np.asarray(tree.query_ball_point(p, np.hypot(r, h2)))
        v = pts[nb] - p
        lx, ly, lz = v @ xa, v @ ya, v @ (-n)
        m = (np.abs(lz) <= h2) & (lx**2 + ly**2 <= r * r)
        lx, ly, sub_i = lx[m], ly[m], ii[nb[m]]
        k = int(np.ceil(r / cell))
        g = 2 * k + 1
        ci = np.floor(lx / cell + k + 0.5).astype(int)
        cj = np.floor(ly / cell + k + 0.5).astype(int)
        inside = (ci >= 0) & (cj >= 0) & (ci < g) & (cj < g)
        s = np.zeros((g, g))
        c = np.zeros((g, g))
        np.add.at(s, (ci[inside], cj[inside]), sub_i[inside])
        np.add.at(c, (ci[inside], cj[inside]), 1)
        grid = np.where(c > 0, s / np.maximum(c, 1), 0.0)
        gx, gy = np.gradient(grid)
        div = -(np.gradient(gx, axis=0) + np.gradient(gy, axis=1))[k, k]
        if div < cfg["div_threshold"]:
            continue
        ang = np.degrees(np.arctan2(ly, lx)) % 360
        hist = np.bincount((ang // (360 / cfg["sectors"])).astype(int), minlength=cfg["sectors"])
        d = np.hypot(lx, ly)
        if (
            cfg["min_dispersion_m2"] <= d.var() <= cfg["max_dispersion_m2"]
            and hist.sum() >= cfg["min_points"]
        ):
            accepted += 1
    return accepted


def bench(frames: int) -> None:
    """Per-frame time of the whole detector (one thread) against the numpy + scipy reference of
    the same steps, on VLP-16 frames of the glass parapet scene (the paper's experiment)."""
    import os

    fr, _ = sim.scene("glass_parapet").simulate("VLP-16", frames=frames, seed=1)
    det = IntensityStructureDetector()
    cfg = dict(det.config)
    for f in fr[:3]:
        det.detect(f)
    reps = 5
    t0 = time.perf_counter()
    for _ in range(reps):
        for f in fr:
            det.detect(f)
    t_core = (time.perf_counter() - t0) / (reps * len(fr))
    t0 = time.perf_counter()
    for f in fr:
        _reference(f, cfg)
    t_ref = (time.perf_counter() - t0) / len(fr)
    print(
        f"glass_parapet VLP-16, {len(fr)} frames, "
        f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', '-')}: "
        f"glassrs {1000 * t_core:.3f} ms/frame, numpy+scipy {1000 * t_ref:.2f} ms/frame, "
        f"ratio {t_ref / t_core:.1f}x"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["eval", "distance", "bench"])
    ap.add_argument("--seeds", default="1000:1010")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--sensor", default="VLP-16")
    ap.add_argument("--ablation", choices=["none", "no_intensity", "no_structure"], default="none")
    ap.add_argument("--families", default=None, help="comma-separated family names (default: all)")
    ap.add_argument("--set", nargs="*", default=[], help="config overrides k=v")
    a = ap.parse_args(argv)
    ov = _parse_set(a.set)
    if a.ablation == "no_intensity":
        ov["use_intensity"] = False
    elif a.ablation == "no_structure":
        ov["use_structure"] = False
    fams = a.families.split(",") if a.families else None
    if a.mode == "eval":
        t0 = time.perf_counter()
        res = evaluate(_seeds(a.seeds), a.frames, a.sensor, ov, fams)
        _print(res)
        print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    elif a.mode == "distance":
        distance_table(_seeds(a.seeds), a.sensor, ov)
    else:
        bench(a.frames)
    return 0


if __name__ == "__main__":
    sys.exit(main())
