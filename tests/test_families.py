"""Scene families: each family's truth against its own geometry (ray–pane intersections computed
here from the scene file, independently of the simulator's ray caster), the documented ranges of
its dimensions and physics, and distinct scenes for tuning and reporting seeds."""

from __future__ import annotations

import json

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest

L = glassrs.Label
FAMILIES = sim.family_names()


def _sheets(o: dict) -> list[dict]:
    """The glass sheets of one pane object as flat slabs: (a, b) ends, left normal offset,
    thickness, z range — the layout the scene file documents (docs/sim.md)."""
    out = []
    if o["kind"] == "pane":
        a, b = np.array(o["from"], float), np.array(o["to"], float)
        t, base, h = o.get("thickness", 0.006), o.get("base", 0.0), o["height"]
        glazing, gap, frame = o.get("glazing", 1), o.get("gap", 0.016), o.get("frame")
        ln = np.linalg.norm(b - a)
        d = (b - a) / ln
        s0, s1, z0, z1 = 0.0, ln, base, base + h
        if frame is not None:
            s0, s1, z0, z1 = frame, ln - frame, base + frame, base + h - frame
        for k in range(glazing):
            out.append(dict(a=a + d * s0, b=a + d * s1, off=k * (t + gap), t=t, z0=z0, z1=z1))
    elif o["kind"] == "curved_pane":
        c = np.array(o["center"], float)
        r, n, t = o["radius"], o.get("segments", 24), o.get("thickness", 0.006)
        a0, a1 = np.radians(o["start_deg"]), np.radians(o["end_deg"])
        for i in range(n):
            t0, t1 = a0 + (a1 - a0) * i / n, a0 + (a1 - a0) * (i + 1) / n
            out.append(
                dict(
                    a=c + r * np.array([np.cos(t0), np.sin(t0)]),
                    b=c + r * np.array([np.cos(t1), np.sin(t1)]),
                    off=0.0,
                    t=t,
                    z0=o.get("base", 0.0),
                    z1=o.get("base", 0.0) + o["height"],
                    facet=True,
                )
            )
    return out


def _pane_hits(spec: dict, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest ray–sheet intersection per ray (distance, pane id) and whether it lies within 2 cm
    of a sheet's edge (ambiguous: skipped by the test)."""
    best = np.full(len(dirs), np.inf)
    pid = np.full(len(dirs), -1)
    edge = np.zeros(len(dirs), bool)
    pane = -1
    for o in spec["object"]:
        sheets = _sheets(o)
        if not sheets:
            continue
        pane += 1
        for s in sheets:
            a, b = s["a"], s["b"]
            ln = np.linalg.norm(b - a)
            u = (b - a) / ln
            nrm = np.array([-u[1], u[0]])
            for face in (-0.5, 0.5):
                p0 = a + nrm * (s["off"] + face * s["t"])
                den = dirs[:, :2] @ nrm
                with np.errstate(divide="ignore", invalid="ignore"):
                    tt = ((p0 - origin[:2]) @ nrm) / den
                q = origin + tt[:, None] * dirs
                along = (q[:, :2] - p0) @ u
                ok = (tt > 0) & np.isfinite(tt)
                m = 0.02
                inside = ok & (along >= 0) & (along <= ln) & (q[:, 2] >= s["z0"]) & (q[:, 2] <= s["z1"])
                near = (
                    ok
                    & (along >= -m)
                    & (along <= ln + m)
                    & (q[:, 2] >= s["z0"] - m)
                    & (q[:, 2] <= s["z1"] + m)
                )
                rim = near & ~(
                    (along >= m) & (along <= ln - m) & (q[:, 2] >= s["z0"] + m) & (q[:, 2] <= s["z1"] - m)
                )
                if s.get("facet"):
                    rim = near & ((q[:, 2] < s["z0"] + m) | (q[:, 2] > s["z1"] - m))
                    if s is sheets[0]:
                        rim |= near & (along < m)
                    if s is sheets[-1]:
                        rim |= near & (along > ln - m)
                edge |= rim & (tt < best + 0.05)
                closer = inside & (tt < best)
                best[closer] = tt[closer]
                pid[closer] = pane
    return best, pid, edge


@pytest.mark.parametrize("name", [f for f in FAMILIES if f != "hard_negatives"])
def test_truth_matches_the_geometry(name):
    checked = agree = glass_seen = 0
    for seed in (7, 1004):
        fam = sim.family(name, seed)
        spec = json.loads(fam.scene.to_json())
        frames, truth = fam.simulate("VLP-16", frames=3)
        assert fam.scene.pane_count == sum(1 for o in spec["object"] if _sheets(o))
        rng = np.random.default_rng(seed)
        for i, f in enumerate(frames):
            x, y, z = (np.asarray(a, np.float64).ravel() for a in (f.x, f.y, f.z))
            r = np.sqrt(x * x + y * y + z * z)
            ok = np.flatnonzero(np.isfinite(r) & (r > 0))
            pick = rng.choice(ok, size=min(3000, ok.size), replace=False)
            # the glass beams too, so every family checks many of them
            tl = truth.labels[i].ravel()
            g = ok[np.isin(tl[ok], [L.GLASS, L.BEHIND_GLASS])]
            pick = np.unique(np.concatenate([pick, rng.choice(g, size=min(3000, g.size), replace=False)]))
            pose = truth.poses[i]
            d_s = np.stack([x[pick], y[pick], z[pick]], 1) / r[pick, None]
            d_w = d_s @ pose[:3, :3].T
            t_p, pid, edge = _pane_hits(spec, pose[:3, 3], d_w)
            tg = truth.glass_range_m[i].ravel()[pick].astype(np.float64)
            tp_id = truth.pane_id[i].ravel()[pick]
            tt = truth.true_range_m[i].ravel()[pick].astype(np.float64)
            # the pane is met when it lies before the first opaque surface
            expect = np.isfinite(t_p) & ~(tt < t_p - 0.03)
            use = ~edge & ~(np.abs(tt - t_p) < 0.03)
            checked += int(use.sum())
            same = np.where(
                expect,
                np.isfinite(tg) & (np.abs(tg - t_p) < 0.02) & (tp_id == pid),
                np.isnan(tg) & (tp_id == -1),
            )
            agree += int((same & use).sum())
            glass_seen += int((use & expect).sum())
            lab = truth.labels[i].ravel()[pick]
            # labels: a beam that met a pane returns GLASS or BEHIND_GLASS, never OPAQUE
            met = use & expect
            assert not np.any(lab[met] == L.OPAQUE)
            assert not np.any(np.isin(lab[use & ~expect], [L.GLASS, L.BEHIND_GLASS]))
    assert glass_seen > 200, f"{name}: too few beams meet glass ({glass_seen})"
    assert agree == checked, f"{name}: {checked - agree} of {checked} beams disagree with the geometry"


def test_hard_negatives_have_no_glass():
    for seed in (3, 1003):
        fam = sim.family("hard_negatives", seed)
        assert fam.scene.pane_count == 0 and not fam.flanked
        _, truth = fam.simulate("VLP-16", frames=2)
        assert not np.isin(truth.labels, [L.GLASS, L.BEHIND_GLASS, L.REFLECTION]).any()
        assert (truth.labels == L.OPAQUE).mean() > 0.9


def _panes(spec: dict) -> list[dict]:
    return [o for o in spec["object"] if o["kind"] in ("pane", "curved_pane")]


def _len(o: dict) -> float:
    return float(np.hypot(o["to"][0] - o["from"][0], o["to"][1] - o["from"][1]))


def test_dimensions_come_from_the_documented_ranges():
    for seed in list(range(0, 6)) + list(range(1000, 1006)):
        cw = _panes(json.loads(sim.family("curtain_wall", seed).scene.to_json()))
        widths = [_len(o) for o in cw]
        assert min(widths) >= 0.8 - 0.16 and max(widths) <= 1.6 + 1e-9, widths
        for o in cw:
            if o.get("glazing", 1) == 2:
                assert 0.006 <= o["gap"] <= 0.024
        fam = sim.family("freestanding_partition", seed)
        (p,) = _panes(json.loads(fam.scene.to_json()))
        u = np.subtract(p["to"], p["from"]) / _len(p)
        w = fam.waypoints[1] - fam.waypoints[0]
        ang = np.degrees(np.arccos(abs(u @ w) / np.linalg.norm(w)))
        assert 15 - 3 <= ang <= 75 + 3, ang  # the walk bends by at most ±0.3 m over ≥ 6 m
        assert 1.5 <= _len(p) <= 4.0 and p.get("glazing", 1) in (1, 2)
        if p.get("glazing", 1) == 2:
            assert 0.006 <= p["gap"] <= 0.024
        # the walk passes the partition, never through it
        t = np.linspace(0, 1, 200)[:, None]
        walk = fam.waypoints[0] + t * w
        pts = np.asarray(p["from"]) + t * (np.asarray(p["to"]) - np.asarray(p["from"]))
        assert np.min(np.linalg.norm(walk[:, None] - pts[None], axis=2)) > 0.5
        (c,) = _panes(json.loads(sim.family("curved_glass", seed).scene.to_json()))
        assert c["kind"] == "curved_pane" and 1.0 <= c["radius"] <= 6.0
        for o in _panes(json.loads(sim.family("balustrade", seed).scene.to_json())):
            assert 0.9 <= o["height"] <= 1.1 and o.get("base", 0.0) <= 0.15


def test_physics_and_mounting_vary_inside_their_ranges():
    fams = [sim.family(n, s) for n in ("curtain_wall", "glass_door") for s in range(20)]
    ranges = {
        "vis_far_deg": (1.0, 2.0),
        "vis_a_deg": (10.6, 12.6),
        "glass_peak_gain": (1.5, 2.55),
        "internal_transmittance": (0.7, 0.95),
        "transmission_deviation_mrad": (0.5, 2.0),
    }
    for k, (lo, hi) in ranges.items():
        v = np.array([f.physics[k] for f in fams])
        assert v.min() >= lo and v.max() <= hi, k
        assert v.max() - v.min() > 0.5 * (hi - lo), f"{k} hardly varies"
    for k, (lo, hi) in {"range_noise_m": (0.003, 0.01), "detect_threshold": (0.002, 0.015)}.items():
        v = np.array([f.sensor_params[k] for f in fams])
        assert v.min() >= lo and v.max() <= hi and v.max() - v.min() > 0.5 * (hi - lo), k
    for k, (lo, hi) in {"height_m": (0.4, 1.2), "pitch_deg": (-2, 2), "speed_mps": (0.3, 1.5)}.items():
        v = np.array([f.mounting[k] for f in fams])
        assert v.min() >= lo and v.max() <= hi and v.max() - v.min() > 0.5 * (hi - lo), k
    # the walk's poses carry the mounting
    f = fams[3]
    ts, poses = f.trajectory(20)
    assert np.allclose(poses[:, 2, 3], f.mounting["height_m"])
    fwd = poses[:, :3, 0]
    pitch = -np.degrees(np.arcsin(fwd[:, 2]))
    assert np.allclose(pitch, f.mounting["pitch_deg"], atol=1e-6)
    step = np.linalg.norm(np.diff(poses[:, :2, 3], axis=0), axis=1)
    assert np.allclose(step[:3], f.mounting["speed_mps"] * 0.1, atol=1e-9)


def test_tuning_and_reporting_seeds_give_different_scenes():
    for name in FAMILIES:
        texts = [sim.family(name, s).scene.to_json() for s in (*range(0, 5), *range(1000, 1005))]
        bodies = [json.dumps(json.loads(t)["object"]) for t in texts]
        assert len(set(bodies)) == len(bodies), name
        # and the same seed gives the same scene
        assert sim.family(name, 1000).scene.to_json() == texts[5]


def test_bad_names_and_seeds():
    with pytest.raises(glassrs.InputError, match="family.*curtain_wall"):
        sim.family("igloo", 0)
    with pytest.raises(glassrs.InputError, match="seed"):
        sim.family("glass_door", -1)
    with pytest.raises(glassrs.InputError, match="frames"):
        sim.family("glass_door", 0).trajectory(-2)


def _seg_dist(p: np.ndarray, a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    t = np.clip(((p - a) @ d) / (d @ d), 0, 1)
    return float(np.linalg.norm(p - (a + t[:, None] * d), axis=1).min())


def test_the_walk_keeps_clear_of_panes_and_walls():
    for name in FAMILIES:
        for seed in (*range(0, 30), *range(1000, 1015)):
            fam = sim.family(name, seed)
            wp = fam.waypoints
            walk = np.concatenate(
                [wp[i] + np.linspace(0, 1, 60)[:, None] * (wp[i + 1] - wp[i]) for i in range(len(wp) - 1)]
            )
            for o in json.loads(fam.scene.to_json())["object"]:
                # panes and walls the sensor could walk into (not the walls above doors)
                if o["kind"] == "pane" or (o["kind"] == "wall" and o.get("base", 0.0) < 1.5):
                    d = _seg_dist(walk, o["from"], o["to"])
                    assert d > 0.35, f"{name} seed {seed}: the walk passes {d:.2f} m from a {o['kind']}"
