"""Rolling statistics against an independent float64 numpy reference (two-pass, per window)."""

import glassrs
import numpy as np
import pytest
from glassrs.stats import rolling_mean, rolling_mean_std, rolling_std
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp


def reference(a, before, after, min_count=1, ddof=0, edge="truncate"):
    """Two-pass float64 mean/std of each window's finite samples."""
    a = np.asarray(a, np.float64)
    a2 = a.reshape(-1, a.shape[-1])
    n = a2.shape[1]
    mean = np.full(a2.shape, np.nan)
    std = np.full(a2.shape, np.nan)
    for r in range(a2.shape[0]):
        for c in range(n):
            idx = np.arange(c - before, c + after + 1)
            if edge == "truncate":
                idx = idx[(idx >= 0) & (idx < n)]
            else:
                idx = idx % n
            v = a2[r, idx]
            v = v[np.isfinite(v)]
            if len(v) >= min_count:
                mean[r, c] = v.mean()
                if len(v) > ddof:
                    std[r, c] = v.std(ddof=ddof)
    return mean.reshape(a.shape), std.reshape(a.shape)


def check(a, before=5, after=5, **kw):
    m, s = rolling_mean_std(a, before, after, **kw)
    rm, rs = reference(a, before, after, **kw)
    np.testing.assert_array_equal(np.isnan(s), np.isnan(rs))
    np.testing.assert_array_equal(np.isnan(m), np.isnan(rm))
    scale = max(1.0, float(np.nanmax(np.abs(np.asarray(a, np.float64)))) if np.isfinite(a).any() else 1.0)
    np.testing.assert_allclose(s, rs, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(m, rm, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("edge", ["truncate", "wrap"])
def test_random_offset_and_nan_data(edge):
    rng = np.random.default_rng(0)
    a = rng.normal(0, 1, (4, 700)).astype(np.float32)
    check(a, edge=edge)
    check(a + np.float32(1000), edge=edge)  # offset: float32 running sums fail here
    b = (rng.uniform(0, 60, (3, 500))).astype(np.float64)
    b[rng.uniform(size=b.shape) < 0.2] = np.nan
    check(b, 3, 7, edge=edge, min_count=2)
    check(b, 0, 10, edge=edge, ddof=1, min_count=4)


def test_offset_accuracy_beats_float32_running_sums():
    """On 16 × 1800 float32 ranges offset by +1000, the error is at float64 rounding level."""
    rng = np.random.default_rng(1)
    a = (1000 + rng.normal(0, 0.05, (16, 1800))).astype(np.float32)
    s = rolling_std(a)
    _, rs = reference(a, 5, 5)
    assert np.nanmax(np.abs(s - rs)) < 1e-6 * 0.05


def test_dtypes_strides_and_shapes():
    rng = np.random.default_rng(2)
    big = rng.uniform(0, 10, (6, 40, 30))
    for a in (big[:, ::2, ::3], big[0, 0], big, big.astype(np.float16), big[1].astype(np.int64), big[0].T):
        check(a, 2, 3)
    assert rolling_std(big.astype(np.float32), dtype="float32").dtype == np.float32
    assert rolling_std(big.astype(np.float32)).dtype == np.float64
    out = rolling_std(big.astype(np.float32), dtype=np.float32)
    np.testing.assert_allclose(out, reference(big.astype(np.float32), 5, 5)[1], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(rolling_mean([1.0, 2.0, 3.0], 1, 1), [1.5, 2.0, 2.5])
    assert rolling_std(np.zeros((0, 5))).shape == (0, 5)


def test_edges_by_hand():
    a = np.array([1.0, 2.0, 4.0, 8.0])
    np.testing.assert_allclose(rolling_mean(a, 1, 1), [1.5, 7 / 3, 14 / 3, 6.0])
    np.testing.assert_allclose(rolling_mean(a, 1, 1, edge="wrap"), [11 / 3, 7 / 3, 14 / 3, 13 / 3])
    # a window longer than the row in truncate mode covers the whole row
    np.testing.assert_allclose(rolling_std(a, 10, 10), np.full(4, a.std()))


def test_nan_rows_and_min_count():
    a = np.full((2, 20), np.nan)
    a[1, ::4] = 5.0
    s = rolling_std(a, 2, 2, min_count=3)
    assert np.isnan(s).all()  # at most 2 finite samples in any window of 5
    s = rolling_std(a, 4, 4, min_count=2)
    assert np.isnan(s[0]).all() and np.nanmax(s[1]) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(a=np.ones(5), before=5, after=5, edge="wrap"), "window"),
        (dict(a=np.ones(5), edge="mirror"), "edge"),
        (dict(a=np.ones(5), min_count=0), "min_count"),
        (dict(a=np.float64(3.0)), "scalar"),
        (dict(a=[["x"]]), "float64"),
        (dict(a=np.ones(5), dtype="int32"), "dtype"),
    ],
)
def test_bad_input_is_input_error(kwargs, match):
    with pytest.raises(glassrs.InputError, match=match):
        rolling_std(**kwargs)


def test_negative_window_is_rejected():
    with pytest.raises(glassrs.InputError, match="before"):
        rolling_std(np.ones(5), -1, 2)
    with pytest.raises(glassrs.InputError, match="ddof"):
        rolling_std(np.ones(5), 1, 2, ddof=-1)


@settings(max_examples=60, deadline=None)
@given(
    hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=40),
        elements=st.floats(-1e3, 1e3) | st.just(np.nan),
    ),
    st.integers(0, 12),
    st.integers(0, 12),
    st.integers(1, 4),
    st.sampled_from(["truncate", "wrap"]),
)
def test_property_any_window_and_edge(a, before, after, min_count, edge):
    if edge == "wrap" and before + after + 1 > a.shape[-1]:
        with pytest.raises(glassrs.InputError):
            rolling_std(a, before, after, edge=edge)
        return
    check(a, before, after, min_count=min_count, edge=edge)
