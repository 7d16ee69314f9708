"""The intensity + local-structure detector (Ye et al. 2023) against the simulator's ground truth:
framed panes found and reconstructed onto the true pane, glass-free scenes left alone, frameless
curved glass joined across frames with poses, the calibration, the CLI's npz and bad input."""

from __future__ import annotations

import glassrs
import glassrs.sim as sim
import numpy as np
import pytest
from glassrs import Label
from glassrs.detect import get, methods
from glassrs.detect.intensity_structure import (
    IntensityStructureConfig,
    IntensityStructureDetector,
    calibrate,
    load_config,
    save_config,
)
from glassrs.errors import InputError


def framed_pane(dist: float, seed: int, frame: float | None = 0.05) -> sim.Scene:
    """A 1.6 m wide, 1.1 m tall pane square to the sensor at ``dist``, a room wall 6 m behind."""
    b = sim.SceneBuilder(f"pane_{dist}_{seed}").room([-3, -4], [dist + 6, 4], height=3.0)
    b.pane([dist, -0.8], [dist, 0.8], height=1.1, base=0.0, frame=frame)
    b.sensor([0.0, 0.0, 0.6])
    return b.build()


def flagged(d) -> np.ndarray:
    return (d.labels == Label.GLASS) | (d.labels == Label.BEHIND_GLASS)


def test_registry_and_config_come_from_the_core():
    assert methods()["structure"]["module"] == "intensity_structure"
    cfg = IntensityStructureConfig()
    # the paper's thresholds (Ye et al. 2023, Sec. IV-A)
    assert (cfg.distance_threshold_m, cfg.intensity_threshold, cfg.range_threshold_deg) == (2.0, 80.0, 15.0)
    assert set(cfg) == set(glassrs._core.intensity_structure_defaults())
    with pytest.raises(InputError, match="no_such"):
        IntensityStructureConfig(no_such=1)
    with pytest.raises(InputError, match="radius_m"):
        IntensityStructureDetector(radius_m=-1.0)
    with pytest.raises(InputError, match="max_rim_share"):
        IntensityStructureDetector(max_rim_share=2.0)
    det = get("structure", cell_m=0.1)
    assert det.name == "structure" and det.config.cell_m == 0.1


@pytest.mark.parametrize("sensor", ["VLP-16", "RS-16"])
@pytest.mark.parametrize("dist", [0.75, 1.25, 1.5])
def test_framed_pane_is_found_and_reconstructed_onto_the_true_pane(dist, sensor):
    fr, tr = framed_pane(dist, 0).simulate(sensor, frames=3, seed=3)
    det = IntensityStructureDetector()
    found = 0
    err = []
    for k, f in enumerate(fr):
        d = det.detect(f)
        fl = flagged(d)
        truth = (tr.labels[k] == Label.GLASS) | (tr.labels[k] == Label.BEHIND_GLASS)
        found += bool((fl & (tr.pane_id[k] == 0)).any())
        # precision of the flagged beams against the truth
        assert (fl & truth).sum() >= 0.97 * fl.sum(), (fl.sum(), (fl & truth).sum())
        planes = d.extra["planes"]
        assert len(planes["ring"]) >= 1
        # the plane is the pane x = dist (normal +x, origin at the pane's distance)
        assert abs(planes["normal"][0][0]) > np.cos(np.radians(2.0))
        assert abs(planes["origin"][0][0] - dist) < 0.02
        rec = d.reconstructed
        assert (d.labels[rec] == Label.BEHIND_GLASS).all()
        assert np.array_equal(
            d.raw_range_m[np.isfinite(d.raw_range_m)], np.asarray(f.range)[np.isfinite(f.range)]
        )
        ok = rec & (tr.labels[k] == Label.BEHIND_GLASS)
        err.append(d.range_m[ok] - tr.glass_range_m[k][ok])
        # the corrected points lie on the beam at the corrected range
        r = np.sqrt(d.x[rec] ** 2 + d.y[rec] ** 2 + d.z[rec] ** 2)
        assert np.allclose(r, d.range_m[rec], atol=1e-4)
    assert found == len(fr)
    e = np.concatenate(err)
    assert e.size > 100
    rmsd = float(np.sqrt(np.mean(e**2)))
    assert rmsd < 0.03, rmsd


def test_no_glass_no_detections_on_hard_negatives():
    fam = sim.family("hard_negatives", 3)
    fr, tr = fam.simulate("VLP-16", frames=10)
    det = IntensityStructureDetector()
    n_flag = sum(int(flagged(det.detect(f, tr.poses[k])).sum()) for k, f in enumerate(fr))
    n_ret = sum(int(np.isfinite(np.asarray(f.range)).sum()) for f in fr)
    assert n_flag <= 0.01 * n_ret, n_flag / n_ret


def test_ablations_change_what_is_accepted():
    fr, tr = framed_pane(1.25, 1).simulate("VLP-16", frames=2, seed=1)
    base = IntensityStructureDetector().detect(fr[0])
    no_int = IntensityStructureDetector(use_intensity=False).detect(fr[0])
    no_str = IntensityStructureDetector(use_structure=False).detect(fr[0])
    st = base.extra["peaks"]["stage"]
    # without the intensity feature every return nearer than DistanceThreshold is a candidate
    r = np.asarray(fr[0].range)
    assert no_int.extra["candidates"] == int((np.isfinite(r) & (r < 2.0) & (r > 0)).sum())
    assert no_int.extra["candidates"] > base.extra["candidates"]
    # without the structure feature nothing fails at the structure stage
    assert (no_str.extra["peaks"]["stage"] != 1).all()
    assert (st == 2).sum() <= (no_str.extra["peaks"]["stage"] == 2).sum()


def test_curved_frameless_glass_is_joined_across_frames_with_poses():
    fam = sim.family("curved_glass", 2)
    fr, tr = fam.simulate("VLP-16", frames=30)
    det = IntensityStructureDetector()
    dets = det.detect_many(fr, list(tr.poses))
    s = det.store()
    assert len(s["plane_origin"]) >= 2
    rec = np.concatenate([d.reconstructed[tr.labels[k] == Label.BEHIND_GLASS] for k, d in enumerate(dets)])
    err = np.concatenate(
        [
            (d.range_m - tr.glass_range_m[k])[d.reconstructed & (tr.labels[k] == Label.BEHIND_GLASS)]
            for k, d in enumerate(dets)
        ]
    )
    if s["curve_points"].shape[0]:
        # the curves join stored origins: their ends are stored plane origins
        ends = s["curve_ends"]
        for c, (a, b) in enumerate(ends):
            assert np.allclose(s["curve_points"][c, 0], s["plane_origin"][a][:2])
            assert np.allclose(s["curve_points"][c, 2], s["plane_origin"][b][:2])
    assert rec.sum() > 0
    assert float(np.sqrt(np.mean(err**2))) < 0.03
    det.reset()
    assert len(det.store()["plane_origin"]) == 0


def test_calibration_puts_the_threshold_between_white_and_the_glass_peak(tmp_path):
    frames, labels = [], []
    for seed in range(3):
        fr, tr = framed_pane(1.0 + 0.3 * seed, seed).simulate("VLP-16", frames=2, seed=seed)
        frames += fr
        labels += list(tr.labels)
    cfg, cal = calibrate(frames, labels, sensor="VLP-16")
    # the VLP-16 scale: white diffuse = 100, the glass peak saturates near 255
    assert 100 < cfg.intensity_threshold < 255
    assert len(cal["glass_peaks"]) == len(frames)
    p = tmp_path / "structure.json"
    save_config(p, cfg, {"intensity_threshold": cfg.intensity_threshold})
    back = load_config(p)
    assert back == cfg and back.sensor == "VLP-16"
    with pytest.raises(InputError, match="labels"):
        calibrate(frames, labels[:-1])


def test_bad_input_raises_clear_errors():
    det = IntensityStructureDetector()
    f = glassrs.Frame(np.full((16, 100), 5.0), np.linspace(0, 20, 100), np.arange(-15, 16, 2))
    with pytest.raises(InputError, match="pose"):
        det.detect(f, np.eye(3))
    with pytest.raises(InputError, match="pose"):
        det.detect(f, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(InputError, match="poses"):
        det.detect_many([f, f], [None])
    # an empty frame: nothing found, nothing changed
    d = det.detect(glassrs.Frame(np.full((16, 100), np.nan), np.linspace(0, 20, 100), np.arange(-15, 16, 2)))
    assert (d.labels == Label.NONE).all() and not d.reconstructed.any()


def test_cli_writes_planes_and_curves(tmp_path):
    from glassrs.cli import main

    fam = sim.family("curved_glass", 2)
    fr, tr = fam.simulate("VLP-16", frames=12)
    src = tmp_path / "frames.npz"
    np.savez(
        src,
        range=np.stack([np.asarray(f.range) for f in fr]),
        intensity=np.stack([np.asarray(f.intensity) for f in fr]),
        azimuth_deg=np.stack([np.asarray(f.azimuth_deg) for f in fr]),
        elevation_deg=np.asarray(fr[0].elevation_deg),
        timestamp_s=tr.timestamp_s,
    )
    traj = tmp_path / "traj.txt"
    sim.write_tum(traj, tr.timestamp_s, tr.poses)
    out = tmp_path / "det.npz"
    assert (
        main(
            ["detect", str(src), "--method", "structure", "--poses", str(traj), "--out", str(out), "--quiet"]
        )
        == 0
    )
    z = np.load(out)
    assert z["labels"].shape == tr.labels.shape
    for k in ("plane_frame", "plane_origin", "plane_normal", "plane_x_axis", "plane_extent", "plane_framed"):
        assert k in z
    assert z["plane_origin"].shape[1] == 3 and z["plane_extent"].shape[1] == 4
    assert z["candidates"].shape == (len(fr),)
    assert "curve_points" in z and z["curve_points"].shape[1:] == (3, 2)
    assert len(z["plane_frame"]) > 0
    assert np.all(np.linalg.norm(z["plane_normal"], axis=1) > 0.999)
