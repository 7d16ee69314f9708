"""Depth repair and the planar scan on analytic images (truth known in closed form)."""

from __future__ import annotations

import glassrs
import numpy as np
import pytest
from glassrs import depth as gd
from glassrs.errors import InputError
from hypothesis import given, settings
from hypothesis import strategies as st


def _plane(h: int = 60, w: int = 80) -> np.ndarray:
    i, j = np.mgrid[:h, :w]
    return (1.2 + 0.004 * i + 0.006 * j).astype(np.float32)


def test_a_plane_is_restored_exactly_inside_the_mask():
    # both axis interpolations of Eq. 4 are exact on a plane linear in (row, column)
    d = _plane()
    m = np.zeros(d.shape, bool)
    m[10:45, 15:70] = True
    broken = d.copy()
    broken[m] = 3.0  # wrong through-glass depth
    broken[m & (np.arange(d.size).reshape(d.shape) % 3 == 0)] = 0  # and holes
    r = gd.repair(broken, m)
    assert r.dtype == np.float32
    np.testing.assert_allclose(r, d, atol=2e-6)


def test_eq4_by_hand_and_the_inverse_distance_option():
    d = np.full((5, 5), 9.0, np.float32)
    m = np.zeros((5, 5), bool)
    m[1:4, 2] = True
    m[1, 1:4] = True
    d[0, 2], d[4, 2], d[1, 0], d[1, 4] = 1.0, 3.0, 2.0, 4.0  # up 1 px, down 3 px, left 2, right 2
    dw, ds, da, dd = 1.0, 3.0, 2.0, 2.0
    want = ((da + dd) * (dw * 3.0 + ds * 1.0) / (dw + ds) + (dw + ds) * (dd * 2.0 + da * 4.0) / (da + dd)) / (
        dw + ds + da + dd
    )
    assert gd.repair(d, m)[1, 2] == pytest.approx(want, abs=1e-6)
    w = np.array([1 / dw, 1 / ds, 1 / da, 1 / dd]) ** 2
    idw = float((w * [1.0, 3.0, 2.0, 4.0]).sum() / w.sum())
    assert gd.repair(d, m, idw_power=2.0)[1, 2] == pytest.approx(idw, abs=1e-6)


def test_uint16_float64_and_int_keep_their_dtype():
    d = np.round(_plane() * 1000).astype(np.uint16)
    m = np.zeros(d.shape, np.uint8)
    m[20:30, 20:50] = 255
    for arr in (d, d.astype(np.int32), d.astype(np.float64) / 1000):
        bad = arr.copy()
        bad[m > 0] = 0
        r = gd.repair(bad, m)
        assert r.dtype == arr.dtype
        np.testing.assert_allclose(
            r.astype(float), arr.astype(float), atol=1.0 if arr.dtype != np.float64 else 2e-6
        )


def test_small_holes_median_large_holes_stay_unknown():
    d = np.full((40, 40), 1500, np.uint16)
    d[5, 5] = 0
    d[6, 5] = 0  # a 2-px defect
    d[20:32, 20:32] = 0  # 144 px: larger than the limit, outside any mask
    r, stats = gd.repair(d, None, median_max_hole_px=64, return_stats=True)
    assert r[5, 5] == 1500 and r[6, 5] == 1500
    assert (r[20:32, 20:32] == 0).all()  # no depth stays no depth (unknown, never invented)
    assert stats["median_filled"] == 2
    assert gd.repair(d, None, median_max_hole_px=0)[5, 5] == 0


def test_keep_glass_depth_refills_only_the_holes():
    d = _plane()
    m = np.zeros(d.shape, bool)
    m[10:40, 10:40] = True
    bad = d.copy()
    bad[m] += 0.5
    bad[20:25, 20:25] = 0
    r = gd.repair(bad, m, replace_glass_depth=False)
    np.testing.assert_array_equal(r[m & (bad > 0)], bad[m & (bad > 0)])
    assert (r[20:25, 20:25] > 0).all()


@settings(max_examples=25, deadline=None)
@given(
    h=st.integers(2, 40),
    w=st.integers(2, 40),
    seed=st.integers(0, 2**31),
    frac=st.floats(0.0, 1.0),
)
def test_random_images_never_crash_and_fill_within_the_boundary_range(h, w, seed, frac):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.5, 5.0, (h, w)).astype(np.float32)
    d[rng.random((h, w)) < frac * 0.5] = 0
    m = rng.random((h, w)) < frac
    r = gd.repair(d, m)
    valid = (d > 0) & ~m
    filled = m & (r > 0)
    if valid.any() and filled.any():
        # every fill is a convex combination of valid depths
        assert r[filled].min() >= d[valid].min() - 1e-5
        assert r[filled].max() <= d[valid].max() + 1e-5
    np.testing.assert_array_equal(r[valid], d[valid])
    if not valid.any():
        assert not filled.any()


def test_bad_input_is_a_clear_error():
    with pytest.raises(InputError, match="mask"):
        gd.repair(np.ones((4, 4), np.float32), np.ones((4, 5), bool))
    with pytest.raises(InputError, match="depth"):
        gd.repair(np.ones(4, np.float32))
    with pytest.raises(InputError, match="depth"):
        gd.repair(np.array([[-1, 2]], np.int64))
    with pytest.raises(InputError, match="median_max_hole_px"):
        gd.repair(np.ones((4, 4), np.float32), median_max_hole_px=-1)
    with pytest.raises(InputError, match="idw_power"):
        gd.repair(np.ones((4, 4), np.float32), idw_power=float("nan"))
    assert issubclass(InputError, glassrs.errors.GlassrsError)


def test_scan_of_a_wall_ahead_is_its_distance_per_bearing():
    cam = gd.CameraModel(64, 48, 60.0, 60.0, 31.5, 23.5)
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 2.0, 0.5]
    depth = np.full((48, 64), 3000, np.uint16)  # a wall 3 m along the optical axis
    s = gd.to_scan(depth, cam, pose, z_min=0.3, z_max=0.7, range_max=10.0)
    ok = np.isfinite(s.ranges)
    assert ok.sum() > 50
    np.testing.assert_allclose(s.ranges[ok], 3.0 / np.cos(s.angles[ok]), atol=0.02)
    pts = s.points()
    np.testing.assert_allclose(pts[:, 0], 4.0, atol=0.02)  # the wall x = 1 + 3
    holes = gd.to_scan(np.zeros_like(depth), cam, pose, z_min=0.3, z_max=0.7)
    assert np.isnan(holes.ranges).all()  # a hole is no reading, never free space


def test_cli_repair_png_npy_roundtrip(tmp_path):
    from glassrs.cli import main

    pytest.importorskip("PIL")
    d = np.round(_plane() * 1000).astype(np.uint16)
    m = np.zeros(d.shape, np.uint8)
    m[10:40, 10:60] = 255
    bad = d.copy()
    bad[m > 0] = 0
    gd.write_depth(tmp_path / "d.png", bad)
    from PIL import Image

    Image.fromarray(m).save(tmp_path / "m.png")
    assert (
        main(
            [
                "depth",
                "repair",
                str(tmp_path / "d.png"),
                "--mask",
                str(tmp_path / "m.png"),
                "--out",
                str(tmp_path / "o.png"),
            ]
        )
        == 0
    )
    out = gd.read_depth(tmp_path / "o.png")
    assert out.dtype == np.uint16
    assert np.abs(out.astype(int) - d).max() <= 1
    assert (
        main(
            [
                "depth",
                "repair",
                str(tmp_path / "d.png"),
                "--mask",
                str(tmp_path / "m.png"),
                "--out",
                str(tmp_path / "o.npy"),
            ]
        )
        == 0
    )
    np.testing.assert_array_equal(np.load(tmp_path / "o.npy"), out)
    # a mask of another size is a clear error, exit code 1
    Image.fromarray(m[:10]).save(tmp_path / "small.png")
    assert (
        main(
            [
                "depth",
                "repair",
                str(tmp_path / "d.png"),
                "--mask",
                str(tmp_path / "small.png"),
                "--out",
                str(tmp_path / "x.png"),
            ]
        )
        == 1
    )


def test_exr_roundtrip(tmp_path):
    pytest.importorskip("OpenEXR")
    d = _plane()
    gd.write_depth(tmp_path / "d.exr", d)
    np.testing.assert_allclose(gd.read_depth(tmp_path / "d.exr"), d, rtol=0, atol=0)
