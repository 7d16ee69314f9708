"""The ring-variance filter on analytic scenes with a known truth: a room whose wall at x = 3 m is
glass for |y| < 1.2 m, a corridor wall behind it at x = 7 m. Ranges of the 16 VLP-16 rings follow the
geometry exactly (range = horizontal distance / cos(elevation)); direct hits get the VLP-16 range
noise, through-glass returns a larger one and a lower intensity (DESIGN.md §4)."""

import subprocess
import sys

import glassrs
import numpy as np
import pytest
from glassrs import Label
from glassrs.detect import stack, write_npz
from glassrs.detect.ring_variance import (
    RingVarianceDetector,
    calibrate,
    load_config,
    save_config,
)

ELEV = np.arange(-15, 16, 2, dtype=np.float64)


def room(
    seed,
    *,
    cols=1800,
    rings=ELEV,
    pane=(3.0, 1.2),
    behind=7.0,
    glass_noise=0.05,
    intensity=True,
    dim_behind=8.0,
):
    """One frame; returns (frame, truth labels, true range to the pane)."""
    rng = np.random.default_rng(seed)
    az = np.arange(cols) * 360.0 / cols
    a = np.deg2rad(az)
    c, s = np.cos(a), np.sin(a)
    # box room: x in [-4, 3], y in [-3, 3]; rho to each wall along the beam
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 0, pane[0] / c, np.where(c < 0, -4.0 / c, np.inf))
        ty = np.where(s > 0, 3.0 / s, np.where(s < 0, -3.0 / s, np.inf))
    rho = np.minimum(tx, ty)
    hit_x = (tx <= ty) & (c > 0)
    y_at = pane[0] * np.tan(a)
    through = hit_x & (np.abs(y_at) < pane[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        rho_behind = np.where(c > 0, behind / c, np.inf)
    rho_obs = np.where(through, rho_behind, rho)
    ce = np.cos(np.deg2rad(rings))[:, None]
    r_true_pane = rho[None, :] / ce
    r = rho_obs[None, :] / ce
    sig_direct = 0.00135 * r + 0.00105
    noise = np.where(through[None, :], glass_noise, sig_direct)
    r = r + rng.normal(0, 1, r.shape) * noise
    labels = np.where(through[None, :], Label.BEHIND_GLASS, Label.OPAQUE).astype(np.uint8)
    labels = np.broadcast_to(labels, r.shape).copy()
    inten = np.where(through[None, :], dim_behind, 40.0) + rng.uniform(0, 4, r.shape)
    # a few lost returns
    lost = rng.uniform(size=r.shape) < 0.01
    r[lost] = np.nan
    labels[lost] = Label.NONE
    f = glassrs.Frame(
        r.astype(np.float32),
        az,
        rings,
        intensity=inten.astype(np.float32) if intensity else None,
        timestamp=float(seed),
    )
    return f, labels, np.broadcast_to(r_true_pane, r.shape)


def rates(det, labels, r_pane):
    g = labels == Label.BEHIND_GLASS
    o = (labels == Label.OPAQUE) | (labels == Label.GLASS)
    hit = det.labels == Label.BEHIND_GLASS
    detected = hit[g].mean()
    rejected = (~hit[o]).mean()
    both = g & hit
    rmsd = float(np.sqrt(np.mean((det.range_m[both] - r_pane[both]) ** 2)))
    return detected, rejected, rmsd


@pytest.fixture(scope="module")
def calibrated():
    frames, labels = zip(*[room(s)[:2] for s in (1, 2)], strict=True)
    cfg, cal = calibrate(frames, labels)
    return cfg, cal


def test_calibration_follows_eq3(calibrated):
    cfg, cal = calibrated
    assert cal["sigma_glass_m"] > 2 * cal["sigma_object_m"]
    assert cfg.threshold_m == pytest.approx(0.5 * (cal["sigma_glass_m"] + cal["sigma_object_m"]))


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_glass_wall_detected_and_corrected_on_unseen_seeds(calibrated, seed):
    cfg, _ = calibrated
    f, labels, r_pane = room(seed)
    det = RingVarianceDetector(cfg).detect(f)
    detected, rejected, rmsd = rates(det, labels, r_pane)
    assert detected >= 0.98 and rejected >= 0.98 and rmsd <= 0.02, (detected, rejected, rmsd)
    assert det.extra["edge"] == "wrap"  # the pane crosses azimuth 0: spans continue over the seam
    # no return stays NONE with zero probability; labels agree with glass_prob > 0.5
    assert (det.labels[np.isnan(det.raw_range_m)] == Label.NONE).all()
    valid = ~np.isnan(det.raw_range_m)
    np.testing.assert_array_equal(det.labels[valid] == Label.BEHIND_GLASS, det.glass_prob[valid] > 0.5)
    # raw kept, corrected never beyond raw, only through-glass points reconstructed
    np.testing.assert_array_equal(det.raw_range_m, f.range)
    assert (det.range_m[valid] <= det.raw_range_m[valid]).all()
    assert (det.labels[det.reconstructed] == Label.BEHIND_GLASS).all()
    # the profile width of each span is the pane's chord as seen from that ring (2 × 1.2 m)
    np.testing.assert_allclose(det.extra["spans"]["width_m"], 2.4, atol=0.1)


def test_paper_interpolation_mode_is_close_but_not_exact(calibrated):
    cfg, _ = calibrated
    f, labels, r_pane = room(21)
    det = RingVarianceDetector(cfg, correction="index").detect(f)
    detected, _, rmsd = rates(det, labels, r_pane)
    _, _, rmsd_beam = rates(RingVarianceDetector(cfg).detect(f), labels, r_pane)
    # linear in sample count is not linear along a flat pane (r = d / cos θ): 2.4 m of pane at 3 m
    assert detected >= 0.98 and 0.05 < rmsd < 0.3 and rmsd_beam < 0.02


def test_two_d_scan_without_intensity_uses_range_only(calibrated):
    cfg, _ = calibrated
    f, labels, r_pane = room(31, rings=np.array([0.0]), intensity=False)
    det = RingVarianceDetector(cfg).detect(f)
    assert det.extra["used_intensity"] is False
    detected, rejected, rmsd = rates(det, labels, r_pane)
    assert detected >= 0.98 and rejected >= 0.98 and rmsd <= 0.02
    # forcing intensity on a scan whose intensity is flat: no span can start
    det = RingVarianceDetector(cfg, intensity="use").detect(f)
    assert not (det.labels == Label.BEHIND_GLASS).any()


def test_partial_scan_is_truncated_and_open_spans_dropped(calibrated):
    cfg, _ = calibrated
    f, _, _ = room(41, cols=1800)
    # keep columns 0..299 (0°..60°): the pane (−21.8°..21.8°) is cut at the start
    part = glassrs.Frame(
        f.range[:, :300], f.azimuth_deg[:300], f.elevation_deg, intensity=f.intensity[:, :300]
    )
    det = RingVarianceDetector(cfg).detect(part)
    assert det.extra["edge"] == "truncate"
    assert not (det.labels == Label.BEHIND_GLASS).any()  # the span has no start inside the scan


def test_quiet_surfaces_behind_a_depth_edge_are_not_glass(calibrated):
    """Same room, but the 'pane' is an opening to a quiet wall as bright as the room's (no extra
    noise, no transmission loss): filter 2 finds the rise and fall, but neither the σ evidence nor
    the intensity ratio of a pane, so nothing is glass."""
    cfg, _ = calibrated
    f, _, _ = room(51, glass_noise=0.002, dim_behind=40.0)
    det = RingVarianceDetector(cfg).detect(f)
    assert (det.labels == Label.BEHIND_GLASS).mean() < 0.002


def test_all_nan_ring_and_bad_config():
    f, _, _ = room(61)
    r = np.array(f.range)
    r[3] = np.nan
    f2 = glassrs.Frame(r, f.azimuth_deg, f.elevation_deg, intensity=f.intensity)
    det = RingVarianceDetector().detect(f2)
    assert (det.labels[3] == Label.NONE).all() and (det.glass_prob[3] == 0).all()
    for bad in (dict(threshold_m=0.0), dict(edge="mirror"), dict(min_candidate_fraction=2.0)):
        with pytest.raises(glassrs.InputError):
            RingVarianceDetector(**bad).detect(f)
    with pytest.raises(glassrs.InputError, match="unknown"):
        RingVarianceDetector(window=3)
    with pytest.raises(glassrs.InputError, match="BEHIND_GLASS"):
        calibrate([f], [np.ones((16, 1800), np.uint8)])
    with pytest.raises(glassrs.InputError, match="labels"):
        calibrate([f], [np.ones((16, 10), np.uint8)])
    # a window longer than a short ring: truncated windows, a result for every return
    short = glassrs.Frame(np.full((1, 5), 2.0), np.arange(5.0), [0.0])
    assert (RingVarianceDetector().detect(short).labels == Label.OPAQUE).all()


def test_config_round_trip_and_npz_contract(tmp_path, calibrated):
    cfg, cal = calibrated
    p = tmp_path / "ring.json"
    save_config(p, cfg, cal)
    assert load_config(p) == cfg
    t = tmp_path / "ring.toml"
    t.write_text(f'method = "ring"\nthreshold_m = {cfg.threshold_m}\nsensor = "VLP-16"\n')
    assert load_config(t).threshold_m == cfg.threshold_m
    (tmp_path / "bad.json").write_text("[1, 2")
    with pytest.raises(glassrs.InputError):
        load_config(tmp_path / "bad.json")
    with pytest.raises(glassrs.SourceError):
        load_config(tmp_path / "missing.json")

    f1, _, _ = room(71, cols=1800)
    f2, _, _ = room(72, cols=1700)
    dets = RingVarianceDetector(cfg).detect_many([f1, f2])
    a = stack(dets)
    assert a["labels"].shape == (2, 16, 1800) and a["labels"].dtype == np.uint8
    assert a["glass_prob"].dtype == np.float32 and a["range_m"].dtype == np.float32
    assert a["azimuth_deg"].shape == (2, 1800) and a["elevation_deg"].shape == (16,)
    assert a["timestamp_s"].dtype == np.float64
    assert (a["labels"][1, :, 1700:] == Label.NONE).all() and np.isnan(a["range_m"][1, :, 1700:]).all()

    # the CLI on an npz of frames
    src = tmp_path / "frames.npz"
    np.savez(
        src,
        range=np.stack([f1.range, f1.range]),
        azimuth_deg=f1.azimuth_deg,
        elevation_deg=f1.elevation_deg,
        intensity=np.stack([f1.intensity, f1.intensity]),
    )
    out = tmp_path / "out.npz"
    res = subprocess.run(
        [sys.executable, "-m", "glassrs", "detect", str(src), "--config", str(p), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    z = np.load(out)
    np.testing.assert_array_equal(z["labels"][0], dets[0].labels)
    np.testing.assert_array_equal(z["raw_range_m"][0], f1.range)
    assert "frames" in res.stderr
    write_npz(tmp_path / "w.npz", dets)
    res = subprocess.run(
        [sys.executable, "-m", "glassrs", "detect", str(src), "--method", "nope", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode != 0
