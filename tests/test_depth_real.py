"""Depth repair on real RealSense D435 frames (ClearGrasp: transparent objects and the same scene with
opaque stand-ins) and on real Open3D RGB-D frames with valid depth masked out on purpose, beside
OpenCV's inpainting (Navier–Stokes, Telea) and an IP-Basic-style morphological fill on the same
input. Errors are inside the mask, against the reference depth."""

from __future__ import annotations

import numpy as np
import pytest
from glassrs import depth as gd

FRAMES = ("000000080", "000000123", "000000130")
# measured with the defaults (whole mask refilled from outside it): median, p90 error in mm
MEASURED = {"000000080": (90.1, 268.4), "000000123": (61.4, 106.0), "000000130": (58.0, 86.8)}


def ipbasic_fill(depth_m: np.ndarray, max_depth: float = 3.0) -> np.ndarray:
    """A fill in the manner of IP-Basic's fast mode (Ku et al. 2018): inverted depth, diamond
    dilation, closing, hole fills by 7×7 and 31×31 dilation, median and Gaussian blur."""
    cv2 = pytest.importorskip("cv2")
    d = depth_m.astype(np.float32).copy()
    v = d > 0.1
    d[v] = max_depth - d[v]
    diamond = np.array(
        [[0, 0, 1, 0, 0], [0, 1, 1, 1, 0], [1, 1, 1, 1, 1], [0, 1, 1, 1, 0], [0, 0, 1, 0, 0]], np.uint8
    )
    d = cv2.dilate(d, diamond)
    d = cv2.morphologyEx(d, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    for k in (7, 31):
        e = d < 0.1
        d[e] = cv2.dilate(d, np.ones((k, k), np.uint8))[e]
    for blur in (cv2.medianBlur(d, 5), cv2.GaussianBlur(d, (5, 5), 0)):
        v = d > 0.1
        d[v] = blur[v]
    v = d > 0.1
    d[v] = max_depth - d[v]
    d[~v] = 0
    return d


def _errors(x: np.ndarray, ref: np.ndarray, ev: np.ndarray) -> tuple[float, float, float]:
    e = np.abs(x.astype(np.float64) - ref)[ev]
    ok = x[ev] > 0
    return float(np.median(e[ok])), float(np.percentile(e[ok], 90)), float(ok.mean())


def _cleargrasp(data_path, name):
    pytest.importorskip("OpenEXR")
    pytest.importorskip("PIL")
    base = "cleargrasp_d435"
    t = gd.read_depth(data_path(base, f"{name}-transparent-depth-img.exr"))
    o = gd.read_depth(data_path(base, f"{name}-opaque-depth-img.exr"))
    m = gd.read_mask(data_path(base, f"{name}-mask.png"))
    t = np.where(np.isfinite(t), t, 0).astype(np.float32)
    return t, o, m


@pytest.mark.parametrize("name", FRAMES)
def test_cleargrasp_repair_inside_glass(shared_data, name):
    cv2 = pytest.importorskip("cv2")
    t, o, m = _cleargrasp(shared_data, name)
    ev = m & np.isfinite(o) & (o > 0)
    raw_med, _, raw_valid = _errors(t, o, ev)
    # the camera's own depth on glass: 22–75 % holes where the reference has depth, the rest
    # 1.1–4.8 cm off
    assert 0.2 < raw_valid < 0.8
    assert 0.010 < raw_med < 0.050

    r = gd.repair(t, m)
    med, p90, filled = _errors(r, o, ev)
    assert filled == 1.0  # every pixel of the mask gets a depth
    want_med, want_p90 = MEASURED[name]
    assert med * 1000 == pytest.approx(want_med, rel=0.1)
    assert p90 * 1000 == pytest.approx(want_p90, rel=0.1)

    # the peers on the same input: the mask and the holes are unknown, millimetres as uint16
    mm = np.round(np.where(m, 0, t) * 1000).astype(np.uint16)
    hole = (m | (t <= 0)).astype(np.uint8)
    ns = cv2.inpaint(mm, hole, 5, cv2.INPAINT_NS).astype(np.float32) / 1000
    ns_med, ns_p90, _ = _errors(ns, o, ev)
    ip = ipbasic_fill(np.where(m, 0, t))
    _, _, ip_filled = _errors(ip, o, ev)
    assert ip_filled < 0.7  # morphology does not reach the middle of large objects
    if name in ("000000123", "000000130"):
        # the tail: Eq. 4 beats Navier–Stokes at p90 (106 vs 112 mm, 87 vs 113 mm) but not at the
        # median (61 vs 21 mm, 58 vs 33 mm): the boundary of a standing object mixes the table in
        # front of it and the one behind it
        assert p90 < ns_p90
        assert med > ns_med
    else:
        # a large object: both within 10 % (median 90 vs 99 mm, p90 268 vs 256 mm)
        assert med < ns_med
        assert p90 == pytest.approx(ns_p90, rel=0.1)


def test_open3d_frames_with_valid_depth_masked_out(shared_data):
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("PIL")
    errs_ours, errs_ns = [], []
    for k in range(5):
        d = gd.read_depth(shared_data("open3d_rgbd", "depth", f"{k:05d}.png"))
        h, w = d.shape
        yy, xx = np.mgrid[:h, :w]
        m = np.zeros((h, w), bool)
        for cy, cx, ry, rx in ((150, 200, 60, 80), (300, 450, 70, 60), (360, 180, 40, 100)):
            m |= ((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 < 1
        ev = m & (d > 0)
        r = gd.repair(d, m)
        assert r.dtype == np.uint16 and (r[m] > 0).all()
        ns = cv2.inpaint(
            np.where(m, 0, d).astype(np.uint16), (m | (d == 0)).astype(np.uint8), 5, cv2.INPAINT_NS
        )
        errs_ours.append(np.abs(r.astype(float) - d)[ev])
        errs_ns.append(np.abs(ns.astype(float) - d)[ev])
    ours, ns_e = np.concatenate(errs_ours), np.concatenate(errs_ns)
    # measured (mm): ours median 114, p90 355; Navier–Stokes median 59, p90 405
    assert np.median(ours) == pytest.approx(114, rel=0.1)
    assert np.percentile(ours, 90) == pytest.approx(355, rel=0.1)
    assert np.percentile(ours, 90) < np.percentile(ns_e, 90)
    assert np.median(ours) > np.median(ns_e)
