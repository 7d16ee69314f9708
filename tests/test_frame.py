"""The frame type: numpy round trips, zero-copy views, coordinates against the analytic formula."""

import glassrs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


def test_views_are_zero_copy_and_read_only():
    r = np.random.default_rng(0).uniform(0.5, 50, (16, 100)).astype(np.float32)
    f = glassrs.Frame(r, np.linspace(0, 359, 100), np.linspace(-15, 15, 16))
    a, b = f.range, f.range
    assert np.shares_memory(a, b)  # both views look at the frame's own buffer
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0] = 1.0
    np.testing.assert_array_equal(a, r)
    assert not np.shares_memory(a, r)  # the user's array is copied in, never aliased or altered


def test_xyz_matches_spherical_formula():
    rng = np.random.default_rng(1)
    az = np.sort(rng.uniform(0, 360, 50))
    el = np.sort(rng.uniform(-15, 15, 4))
    r = rng.uniform(0.5, 100, (4, 50))
    f = glassrs.Frame(r, az, el)
    ae, aa = np.deg2rad(el)[:, None], np.deg2rad(az)[None, :]
    np.testing.assert_allclose(f.x, r * np.cos(ae) * np.cos(aa), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(f.y, r * np.cos(ae) * np.sin(aa), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(f.z, r * np.sin(ae), rtol=1e-5, atol=1e-5)


def test_nan_is_no_return():
    r = np.full((2, 3), np.nan)
    r[0, 1] = 2.0
    f = glassrs.Frame(r, [0, 1, 2], [0, 1])
    assert f.valid_points == 1
    assert np.isnan(f.x[1, 1])


def test_dual_return_layers_and_pose():
    r = np.stack([np.full((2, 3), 2.0), np.full((2, 3), 3.0)])
    pose = np.eye(4)
    pose[:3, 3] = [1, 2, 3]
    f = glassrs.Frame(r, [0, 1, 2], [0, 1], pose=pose, timestamp=12.5)
    assert f.returns == 2 and f.range.shape == (2, 3)
    np.testing.assert_array_equal(f.layer(1)["range"], 3.0)
    np.testing.assert_array_equal(f.pose, pose)
    assert f.timestamp == 12.5
    with pytest.raises(glassrs.InputError, match="index"):
        f.layer(2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(range=np.ones((2, 3)), azimuth_deg=[0, 1], elevation_deg=[0, 1]), "azimuth_deg"),
        (dict(range=np.ones((2, 3)), azimuth_deg=[0, 1, 2], elevation_deg=[1, 0]), "elevation_deg"),
        (dict(range=np.ones(3), azimuth_deg=[0, 1, 2], elevation_deg=[0]), "range"),
        (dict(range=-np.ones((1, 3)), azimuth_deg=[0, 1, 2], elevation_deg=[0]), "range"),
        (dict(range=np.ones((1, 3)), azimuth_deg=[0, 1, 2], elevation_deg=[0], x=np.ones((1, 3))), "x, y, z"),
        (dict(range=np.ones((1, 3)), azimuth_deg=[0, 1, 2], elevation_deg=[0], pose=np.ones((4, 4))), "pose"),
        (
            dict(range=np.ones((1, 3)), azimuth_deg=[0, 1, 2], elevation_deg=[0], intensity=np.ones(3)),
            "intensity",
        ),
        (dict(range=[["a"]], azimuth_deg=[0], elevation_deg=[0]), "range"),
    ],
)
def test_bad_input_names_the_argument(kwargs, match):
    with pytest.raises(glassrs.InputError, match=match):
        glassrs.Frame(**kwargs)


@settings(max_examples=50, deadline=None)
@given(
    hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=20),
        elements=st.floats(0, 1e4) | st.just(np.nan),
    ),
    st.sampled_from([np.float16, np.float32, np.float64]),
)
def test_round_trip_any_float_dtype(r, dtype):
    rr = r.astype(dtype)
    rings, cols = rr.shape
    f = glassrs.Frame(rr, np.arange(cols, dtype=dtype), np.arange(rings, dtype=dtype))
    np.testing.assert_array_equal(f.range, rr.astype(np.float32))
    assert f.range.dtype == np.float32


def test_strided_input():
    big = np.arange(64, dtype=np.float64).reshape(8, 8)
    sub = big[::2, ::3]
    f = glassrs.Frame(sub, np.arange(sub.shape[1]), np.arange(sub.shape[0]))
    np.testing.assert_array_equal(f.range, sub)
