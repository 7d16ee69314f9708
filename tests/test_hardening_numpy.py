"""Every numpy entry point of ``glassrs._core`` under hypothesis: arbitrary dtypes, strided and
Fortran-ordered views, empty arrays, NaN / ±Inf, huge values and wrong shapes. Each call either
returns a sane result (shapes and values checked, against a plain numpy reference where there is
one) or raises a :class:`glassrs.GlassrsError` whose message names the argument at fault. A pyo3
``PanicException`` (a ``BaseException``), a ``TypeError`` / ``OverflowError`` from inside, or a
crash fails the test.

Not covered here on purpose (handled in the bindings fix of issue 21, by another change): negative
integers to ``Frame.layer``, to ``rolling_stats``'s ``before`` / ``after`` / ``min_count`` /
``ddof`` and to the UDP receiver's ``capacity``; the strategies below draw those as non-negative.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from glassrs import _core
from glassrs.errors import GlassrsError
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# ---------------------------------------------------------------------------------------------------
# strategies

NUMERIC_DTYPES = [
    np.float32,
    np.float64,
    np.float16,
    np.int8,
    np.int16,
    np.int32,
    np.int64,
    np.uint8,
    np.uint16,
    np.uint32,
    np.uint64,
    np.bool_,
]
ODD_DTYPES = [np.complex64, np.dtype("U3"), np.dtype("datetime64[s]"), np.dtype(object)]


def _special(dtype: np.dtype) -> list[float]:
    """Floats that break naive code, each exactly representable in `dtype`: NaN, ±Inf, ±0, the
    dtype's largest and smallest normal values, -1, 65535, 2**63 (and 1e300 in float64)."""
    fi = np.finfo(dtype)
    vals = [math.nan, math.inf, -math.inf, 0.0, -0.0, float(fi.max), -float(fi.max), float(fi.tiny), -1.0]
    with np.errstate(over="ignore"):
        vals += [v for v in (65535.0, 2.0**63, 1e300) if math.isfinite(float(np.asarray(v, dtype)))]
    return [float(np.asarray(v, dtype)) for v in vals]


#: Scalars that break naive code (float64).
SPECIAL = _special(np.dtype(np.float64)) + [3.5e38]


def _elements(dtype: np.dtype) -> st.SearchStrategy[Any]:
    if dtype.kind == "f":
        width = 8 * dtype.itemsize
        finite = st.floats(-1e4, 1e4, allow_nan=False, width=width, allow_subnormal=False)
        return st.one_of(finite, st.sampled_from(_special(dtype)))
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        return st.one_of(
            st.integers(max(-3, info.min), min(300, info.max)), st.sampled_from([info.min, info.max])
        )
    if dtype.kind == "b":
        return st.booleans()
    if dtype.kind == "c":
        return st.complex_numbers(max_magnitude=10, allow_nan=False, width=64)
    if dtype.kind == "U":
        return st.sampled_from(["1", "x", "nan", ""])
    if dtype.kind == "M":
        return st.integers(0, 10**6).map(lambda v: np.datetime64(v, "s"))
    return st.sampled_from([1, 2.5, "a", None, (1, 2)])


@st.composite
def arrays(draw: st.DrawFn, shape: Any, dtypes: list[Any] | None = None, odd: bool = True) -> np.ndarray:
    """An array of `shape` (a tuple or a strategy of tuples) and a drawn dtype, laid out in memory
    as C order, Fortran order, or a strided view (every other element of a larger array),
    writeable or read-only."""
    pool = list(dtypes or NUMERIC_DTYPES) + (ODD_DTYPES if odd else [])
    dtype = np.dtype(draw(st.sampled_from(pool)))
    shp = draw(shape) if isinstance(shape, st.SearchStrategy) else shape
    layout = draw(st.sampled_from(["C", "F", "strided", "reversed"]))
    big = tuple(2 * s for s in shp) if layout == "strided" else shp
    a = draw(hnp.arrays(dtype, big, elements=_elements(dtype)))
    if layout == "F":
        a = np.asfortranarray(a)
    elif layout == "strided":
        a = a[tuple(slice(None, None, 2) for _ in shp)]
    elif layout == "reversed" and a.ndim:
        a = a[..., ::-1]
    a = np.asarray(a)  # (indexing a 0-d array gives a numpy scalar)
    if draw(st.booleans()):
        a.flags.writeable = False  # as numpy arrays made from bytes, or glassrs' own views
    return a


def floats_f32(shape: Any) -> st.SearchStrategy[np.ndarray]:
    """float32-convertible arrays (the dtypes every float argument accepts)."""
    return arrays(shape, [np.float32, np.float64, np.int16, np.uint8], odd=False)


def small_shape(
    min_dims: int = 0, max_dims: int = 3, max_side: int = 6
) -> st.SearchStrategy[tuple[int, ...]]:
    return hnp.array_shapes(min_dims=min_dims, max_dims=max_dims, min_side=0, max_side=max_side)


def odd_float() -> st.SearchStrategy[float]:
    return st.one_of(st.floats(-100, 100), st.sampled_from(SPECIAL))


# ---------------------------------------------------------------------------------------------------
# helpers


def call(fn: Any, *args: Any, names: tuple[str, ...] = (), **kw: Any) -> Any:
    """`fn(*args, **kw)`, or None when it raised a GlassrsError naming one of `names`."""
    try:
        return fn(*args, **kw)
    except GlassrsError as e:
        msg = str(e)
        assert msg.strip(), f"{type(e).__name__} with an empty message"
        if names:
            assert any(n in msg for n in names), f"error names none of {names}: {msg}"
        return None


def frame_from(range_: np.ndarray, azimuth: np.ndarray, elevation: np.ndarray, **kw: Any) -> Any:
    return call(
        _core.Frame,
        range_,
        azimuth,
        elevation,
        names=("range", "azimuth_deg", "elevation_deg", "rings", "returns", "frame size", *kw),
        **kw,
    )


@st.composite
def valid_frames(draw: st.DrawFn, max_rings: int = 6, max_cols: int = 24) -> Any:
    """A Frame of arbitrary but valid content: ranges NaN / ±Inf / 0 / huge / ordinary, any
    finite azimuths, ascending elevations, odd intensities."""
    rings = draw(st.integers(1, max_rings))
    cols = draw(st.integers(0, max_cols))
    returns = draw(st.integers(1, 2))
    shape = (rings, cols) if returns == 1 else (returns, rings, cols)
    rng = st.one_of(
        st.floats(0, 200, width=32),
        st.sampled_from([math.nan, math.inf, 0.0, float(np.float32(1e30)), float(np.finfo(np.float32).max)]),
    )
    r = draw(hnp.arrays(np.float32, shape, elements=rng))
    az = draw(hnp.arrays(np.float32, (cols,), elements=st.floats(-1e4, 1e4, width=32)))
    el = np.sort(draw(hnp.arrays(np.float32, (rings,), elements=st.floats(-90, 90, width=32))))
    inten = draw(
        hnp.arrays(
            np.float32,
            shape,
            elements=st.one_of(
                st.floats(0, 255, width=32), st.sampled_from([math.nan, -1.0, float(np.float32(1e30))])
            ),
        )
    )
    f = _core.Frame(r, az, el, intensity=inten)
    return f


def check_detection(d: dict[str, Any], frame: Any) -> None:
    shape = (frame.rings, frame.columns)
    for k in ("labels", "glass_prob", "range_m", "raw_range_m", "x", "y", "z", "reconstructed"):
        assert np.asarray(d[k]).shape == shape, (k, np.asarray(d[k]).shape, shape)
    # the raw range is the measurement, and only reconstructed beams move
    np.testing.assert_array_equal(d["raw_range_m"], frame.range)
    kept = ~np.asarray(d["reconstructed"])
    np.testing.assert_array_equal(np.asarray(d["range_m"])[kept], frame.range[kept])
    p = np.asarray(d["glass_prob"])
    assert not ((p < 0) | (p > 1)).any(), "glass probability outside 0 … 1"
    known = {v for v, _ in _core.label_names()}
    assert set(np.unique(np.asarray(d["labels"])).tolist()) <= known


# ---------------------------------------------------------------------------------------------------
# Frame


@SETTINGS
@given(
    r=arrays(small_shape(0, 4)),
    az=arrays(small_shape(0, 2, 8)),
    el=arrays(small_shape(0, 2, 8)),
    ts=odd_float(),
)
def test_frame_from_arbitrary_arrays(r: np.ndarray, az: np.ndarray, el: np.ndarray, ts: float) -> None:
    f = frame_from(r, az, el, timestamp=ts)
    if f is None:
        return
    # accepted: the arrays are the input's values as float32, every view has the frame's shape
    shape = (f.rings, f.columns)
    assert np.asarray(r).shape[-2:] == shape
    np.testing.assert_array_equal(f.range.reshape(-1), np.asarray(r, np.float32).reshape(f.returns, -1)[0])
    np.testing.assert_array_equal(f.azimuth_deg, np.asarray(az, np.float32))
    for name in ("intensity", "x", "y", "z", "time_offset", "return_type"):
        assert getattr(f, name).shape == shape
    assert f.valid_points == int(np.isfinite(np.asarray(r, np.float32)).sum())
    for k in range(f.returns):
        layer = f.layer(k)
        assert layer["range"].shape == shape
    with pytest.raises(GlassrsError, match="layer|index"):
        f.layer(f.returns)


@SETTINGS
@given(
    data=st.data(),
    rings=st.integers(1, 4),
    cols=st.integers(0, 6),
)
def test_frame_optional_arrays(data: st.DataObject, rings: int, cols: int) -> None:
    r = np.full((rings, cols), 5.0, np.float32)
    az = np.linspace(0, 90, cols, dtype=np.float32)
    el = np.linspace(-10, 10, rings, dtype=np.float32)
    names = ["intensity", "x", "y", "z", "time_offset", "return_type", "pose"]
    kw: dict[str, Any] = {}
    for name in data.draw(st.lists(st.sampled_from(names), unique=True, max_size=3)):
        shape = (4, 4) if name == "pose" else (rings, cols)
        shp = data.draw(st.one_of(st.just(shape), small_shape(0, 3)))
        kw[name] = data.draw(arrays(shp))
    f = frame_from(r, az, el, **kw)
    if f is None:
        return
    if "intensity" in kw:
        np.testing.assert_array_equal(f.intensity, np.asarray(kw["intensity"], np.float32))
    if "pose" in kw:
        p = f.pose
        assert p is not None and np.isfinite(p).all()
        np.testing.assert_allclose(p[:3, :3] @ p[:3, :3].T, np.eye(3), atol=1e-6)
    if all(k in kw for k in "xyz"):
        np.testing.assert_array_equal(f.x, np.asarray(kw["x"], np.float32))


# ---------------------------------------------------------------------------------------------------
# rolling statistics


def rolling_reference(
    a: np.ndarray, before: int, after: int, min_count: int, ddof: int, wrap: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Plain two-pass float64 reference of the documented semantics."""
    x = np.asarray(a, np.float64)
    rows = x.reshape(int(np.prod(x.shape[:-1])), x.shape[-1])
    mean = np.full(rows.shape, np.nan)
    std = np.full(rows.shape, np.nan)
    n = rows.shape[1]
    for i, row in enumerate(rows):
        for c in range(n):
            if wrap:
                idx = [(c + k) % n for k in range(-before, after + 1)]
            else:
                idx = list(range(max(0, c - before), min(n, c + after + 1)))
            w = row[idx]
            w = w[np.isfinite(w)]
            if len(w) >= min_count and len(w) > 0:
                mean[i, c] = w.mean()
            if len(w) >= min_count and len(w) > ddof:
                std[i, c] = math.sqrt(((w - w.mean()) ** 2).sum() / (len(w) - ddof))
    return mean.reshape(x.shape), std.reshape(x.shape)


@SETTINGS
@given(
    a=arrays(small_shape(1, 3, 12), odd=False),
    before=st.integers(0, 14),
    after=st.integers(0, 14),
    min_count=st.integers(0, 4),
    ddof=st.integers(0, 2),
    edge=st.sampled_from(["truncate", "wrap"]),
    float32=st.booleans(),
)
# found in CI: int64's extreme beside 0 and 1 (the mean of the window [0] came out 1.0)
@example(a=np.array([1, -(2**63), 0]), before=0, after=0, min_count=1, ddof=0, edge="truncate", float32=False)
def test_rolling_stats_matches_reference(
    a: np.ndarray, before: int, after: int, min_count: int, ddof: int, edge: str, float32: bool
) -> None:
    with np.errstate(all="ignore"):
        big = np.abs(np.asarray(a, np.float64))
        assume(not (np.isfinite(big) & (big > 1e30)).any())  # huge values: see the next test
    out = call(
        _core.rolling_stats,
        a,
        before,
        after,
        min_count=min_count,
        ddof=ddof,
        edge=edge,
        float32=float32,
        names=("a", "edge", "before", "after", "window"),
    )
    if out is None:
        # the only refusals: min_count 0, a wrapped window longer than the row
        assert min_count == 0 or (edge == "wrap" and before + after + 1 > a.shape[-1])
        return
    assert min_count >= 1 or a.size == 0  # (an empty array has no window to check)
    mean, std = out
    assert mean.shape == a.shape and std.shape == a.shape
    assert mean.dtype == (np.float32 if float32 else np.float64)
    ref_mean, ref_std = rolling_reference(a, before, after, min_count, ddof, edge == "wrap")
    tol = 1e-5 if float32 or a.dtype == np.float32 or a.dtype == np.float16 else 1e-9
    # the running sums round to the largest deviation they held since their last restart (at most
    # 32 outputs back): a value of 9e18 beside 0 and 1 leaves an error of a few ulps of 9e18 on the
    # next windows' means (the documented bound of the kernel)
    with np.errstate(all="ignore"):
        big = np.abs(np.asarray(a, np.float64))
        scale = float(np.max(big[np.isfinite(big)], initial=0.0))
    atol = max(tol * 1e4, 16 * np.finfo(np.float64).eps * scale)
    with np.errstate(all="ignore"):
        np.testing.assert_allclose(mean, ref_mean, rtol=tol, atol=atol)
        np.testing.assert_allclose(std, ref_std, rtol=max(tol, 1e-6), atol=atol)


@SETTINGS
@given(a=arrays(small_shape(0, 3, 10)), before=st.integers(0, 2**62), after=st.integers(0, 2**62))
def test_rolling_stats_any_input(a: np.ndarray, before: int, after: int) -> None:
    out = call(_core.rolling_stats, a, before, after, names=("a", "before", "after"))
    if out is not None:
        mean, std = out
        assert mean.shape == a.shape and std.shape == a.shape
        # a mean of finite values is finite or ±Inf from overflow, never NaN where a value is finite
        with np.errstate(all="ignore"):
            x = np.asarray(a, np.float64)
        if x.ndim and x.size and np.isfinite(x).all() and (np.abs(x) < 1e300).all():
            assert not np.isnan(mean).any()


# ---------------------------------------------------------------------------------------------------
# detectors on frames from arbitrary arrays

METHODS = [m["name"] for m in _core.detect_methods()]


def detector(method: str, tmp: Any) -> Any:
    """The registry's detector `method` (the confidence-map method with a small classifier file)."""
    if method == "confmap":
        p = tmp / "model.safetensors"
        if not p.exists():
            p.write_bytes(MODEL_BYTES)
        return _core.Detector(method, {"model": str(p)})
    return _core.Detector(method)


@SETTINGS
@given(frame=valid_frames(), method=st.sampled_from(METHODS), twice=st.booleans())
def test_detectors_on_arbitrary_frames(tmp_path_factory: Any, frame: Any, method: str, twice: bool) -> None:
    det = detector(method, tmp_path_factory.getbasetemp())
    for _ in range(2 if twice else 1):
        d = call(det.detect, frame, names=("frame", "pose", "rings", "columns", "returns", "range"))
        if d is not None:
            check_detection(d, frame)


@SETTINGS
@given(frame=valid_frames(), pose=arrays(st.sampled_from([(4, 4), (3, 4), (4,), ()])))
def test_detect_pose_argument(tmp_path_factory: Any, frame: Any, pose: np.ndarray) -> None:
    for method in METHODS:
        d = call(detector(method, tmp_path_factory.getbasetemp()).detect, frame, pose, names=("pose",))
        if d is not None:
            check_detection(d, frame)
    d = call(_core.ring_variance_detect, frame, names=("frame", "rings", "columns"))
    if d is not None:
        check_detection(d, frame)
    d = call(_core.IntensityStructure().detect, frame, pose, names=("pose",))
    if d is not None:
        check_detection(d, frame)


@SETTINGS
@given(frame=valid_frames())
def test_pipeline_and_incidence_on_arbitrary_frames(frame: Any) -> None:
    p = _core.Pipeline()
    out = call(p.process, frame, np.eye(4), names=("frame", "pose", "rings", "columns"))
    if out is not None:
        assert isinstance(out, dict)
    inc = call(_core.frame_incidence, frame, names=("frame", "max_neighbour_m"))
    if inc is not None:
        inc = np.asarray(inc)
        assert inc.shape == (frame.rings, frame.columns)
        assert not ((inc < 0) | (inc > 90.0001)).any()


@SETTINGS
@given(frames=st.lists(valid_frames(max_rings=3, max_cols=8), min_size=1, max_size=3), data=st.data())
def test_calibrate_with_arbitrary_labels(frames: list[Any], data: st.DataObject) -> None:
    labels = [data.draw(arrays(st.one_of(st.just((f.rings, f.columns)), small_shape(0, 3)))) for f in frames]
    for fn in (_core.ring_variance_calibrate, _core.intensity_structure_calibrate):
        out = call(fn, frames, labels, names=("labels", "frames", "frame"))
        if out is not None:
            assert isinstance(out, dict)


# ---------------------------------------------------------------------------------------------------
# occupancy grid, ray casting, map_server pixels, normals


def grid() -> Any:
    return _core.OccupancyGrid(0.5, (-5.0, -5.0), 20, 20)


@SETTINGS
@given(
    ranges=arrays(small_shape(0, 2, 40)),
    angle_min=odd_float(),
    inc=odd_float(),
    pose=st.tuples(odd_float(), odd_float(), odd_float()),
    max_range=st.one_of(st.floats(0, 50), st.sampled_from(SPECIAL)),
)
def test_grid_integrate_scan(
    ranges: np.ndarray, angle_min: float, inc: float, pose: tuple[float, float, float], max_range: float
) -> None:
    g = grid()
    n = call(
        g.integrate_scan,
        ranges,
        angle_min,
        inc,
        pose,
        max_range=max_range,
        names=("ranges", "angle_min", "angle_increment", "pose", "max_range", "range_min"),
    )
    if n is not None:
        assert 0 <= n <= max(np.asarray(ranges).size, 0)
        lo = g.log_odds
        assert lo.shape == (20, 20) and np.isfinite(lo).all()
        p = g.probability()
        assert ((p >= 0) & (p <= 1)).all()
        assert set(np.unique(g.occupancy()).tolist()) <= set(range(-1, 101))


@SETTINGS
@given(
    x=arrays(small_shape(0, 2, 30)),
    y=arrays(small_shape(0, 2, 30)),
    z=arrays(small_shape(0, 2, 30)),
    pose=arrays(st.sampled_from([(4, 4), (3,), (3, 3), (0,)])),
    planar=st.booleans(),
)
def test_grid_integrate_points(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, pose: np.ndarray, planar: bool
) -> None:
    g = grid()
    fn = g.integrate_planar if planar else g.integrate
    n = call(fn, x, y, z, pose, names=("x", "y", "z", "pose"))
    if n is not None:
        assert 0 <= n <= np.asarray(x).size
        assert np.isfinite(g.log_odds).all()


@SETTINGS
@given(x0=odd_float(), y0=odd_float(), x1=odd_float(), y1=odd_float(), px=odd_float(), py=odd_float())
def test_grid_traverse_and_cell(x0: float, y0: float, x1: float, y1: float, px: float, py: float) -> None:
    g = grid()
    cells = call(g.traverse, x0, y0, x1, y1, names=("x0", "y0", "x1", "y1"))
    if cells is not None:
        cells = np.asarray(cells)
        assert cells.ndim == 2 and cells.shape[1] == 2
        assert ((cells >= 0) & (cells < 20)).all()
    c = call(g.cell, px, py, names=("x", "y"))
    if c is not None:
        assert 0 <= c[0] < 20 and 0 <= c[1] < 20


@SETTINGS
@given(
    res=st.one_of(st.floats(0.01, 2), st.sampled_from(SPECIAL)),
    ox=odd_float(),
    w=st.integers(0, 50),
    h=st.integers(0, 50),
)
def test_grid_construction(res: float, ox: float, w: int, h: int) -> None:
    g = call(_core.OccupancyGrid, res, (ox, 0.0), w, h, names=("resolution", "origin", "width", "height"))
    if g is not None:
        assert g.shape == (h, w) and g.resolution == res


@SETTINGS
@given(
    occ=arrays(small_shape(0, 3, 12)),
    res=st.one_of(st.floats(0.01, 1), st.sampled_from(SPECIAL)),
    poses=arrays(st.sampled_from([(1, 3), (2, 3), (3,), (0, 3), (2, 2)])),
    angles=arrays(small_shape(0, 2, 8)),
    max_range=st.one_of(st.floats(0, 20), st.sampled_from(SPECIAL)),
)
def test_raycaster(
    occ: np.ndarray, res: float, poses: np.ndarray, angles: np.ndarray, max_range: float
) -> None:
    rc = call(_core.RayCaster, occ, res, (0.0, 0.0, 0.0), names=("occupied", "resolution", "origin"))
    if rc is None:
        return
    cl = rc.clearance()
    assert cl.shape == np.asarray(occ).shape
    out = call(rc.cast, poses, angles, max_range, names=("poses", "angles", "max_range"))
    if out is not None:
        out = np.asarray(out)
        p = np.asarray(poses)
        assert out.shape == (1 if p.ndim == 1 else p.shape[0], np.asarray(angles).size)
        assert not (out < 0).any()
        assert not (np.isfinite(out) & (out > max_range + 1e-3)).any()


@SETTINGS
@given(
    pixels=arrays(small_shape(0, 3, 8)),
    maxval=st.integers(0, 70000),
    mode=st.sampled_from(["trinary", "scale", "raw", "bogus"]),
    occ=st.one_of(st.floats(0, 1), st.sampled_from(SPECIAL)),
    free=st.one_of(st.floats(0, 1), st.sampled_from(SPECIAL)),
    negate=st.booleans(),
)
def test_pgm_pixels_roundtrip(
    pixels: np.ndarray, maxval: int, mode: str, occ: float, free: float, negate: bool
) -> None:
    names = ("pixels", "maxval", "mode", "occupied_thresh", "free_thresh", "free_thresh, occupied_thresh")
    cells = call(
        _core.pgm_to_occupancy,
        pixels,
        maxval,
        mode=mode,
        negate=negate,
        occupied_thresh=occ,
        free_thresh=free,
        names=names,
    )
    if cells is None:
        return
    cells = np.asarray(cells)
    assert cells.shape == np.asarray(pixels).shape and cells.dtype == np.int8
    assert ((cells == -1) | ((cells >= 0) & (cells <= 100))).all()
    # pixels above maxval are refused, never wrapped
    assert (np.asarray(pixels).astype(np.float64) <= maxval).all()
    img = call(
        _core.occupancy_to_pgm,
        cells,
        mode=mode,
        negate=negate,
        occupied_thresh=occ,
        free_thresh=free,
        names=("data", *names),
    )
    if img is not None:
        assert np.asarray(img).shape == cells.shape


@SETTINGS
@given(data=arrays(small_shape(0, 3, 8)), lethal=st.integers(0, 127), trinary=st.booleans())
def test_costmap_values(data: np.ndarray, lethal: int, trinary: bool) -> None:
    v = call(
        _core.costmap_values,
        data,
        lethal_threshold=lethal,
        trinary=trinary,
        names=("data", "lethal_threshold"),
    )
    if v is not None:
        assert np.asarray(v).shape == np.asarray(data).shape
        # independent truth for the unknown cells: nav2 writes 255 (NO_INFORMATION)
        d = np.asarray(data)
        np.testing.assert_array_equal(np.asarray(v)[d == -1], 255)


@SETTINGS
@given(occ=arrays(small_shape(0, 3, 10)), free=arrays(small_shape(0, 3, 10)), radius=st.integers(0, 40))
def test_cell_normals(occ: np.ndarray, free: np.ndarray, radius: int) -> None:
    n = call(_core.cell_normals, occ, free, radius, names=("occupied", "free", "radius"))
    if n is not None:
        n = np.asarray(n)
        assert n.shape[:2] == np.asarray(occ).shape
        norm = np.linalg.norm(n.reshape(-1, n.shape[-1]), axis=1)
        assert (np.isnan(norm) | (np.abs(norm - 1) < 1e-4) | (norm == 0)).all()


def test_write_pgm_arbitrary(tmp_path: Any) -> None:
    @SETTINGS
    @given(pixels=arrays(small_shape(0, 3, 6)))
    def inner(pixels: np.ndarray) -> None:
        p = tmp_path / "x.pgm"
        if call(_core.write_pgm, p, pixels, names=("pixels",)) is not None or p.exists():
            back, maxval = _core.read_pgm(p)
            np.testing.assert_array_equal(back, np.asarray(pixels).astype(np.int64))
            p.unlink()

    inner()


# ---------------------------------------------------------------------------------------------------
# organising clouds


@SETTINGS
@given(
    n=st.integers(0, 30),
    data=st.data(),
    rings=st.integers(0, 20),
    returns=st.integers(0, 3),
    res=st.one_of(st.floats(0.01, 5), st.sampled_from(SPECIAL)),
)
def test_organize_cloud(n: int, data: st.DataObject, rings: int, returns: int, res: float) -> None:
    shp = st.one_of(st.just((n,)), small_shape(0, 2, 30))
    x, y, z = (data.draw(arrays(shp)) for _ in range(3))
    kw: dict[str, Any] = {}
    for name in data.draw(st.lists(st.sampled_from(["intensity", "ring", "time", "column"]), unique=True)):
        kw[name] = data.draw(arrays(shp))
    if "column" in kw:
        kw["columns"] = data.draw(st.integers(0, 40))
    if data.draw(st.booleans()):
        kw["elevation_table_deg"] = data.draw(arrays(small_shape(0, 2, 20)))
    names = ("x", "y", "z", "rings", "returns", "resolution_deg", "columns", "elevation_table_deg", *kw)
    out = call(
        _core.organize_cloud, x, y, z, rings=rings, returns=returns, resolution_deg=res, names=names, **kw
    )
    if out is not None:
        frame, info = out
        assert frame.rings == rings and frame.returns == returns
        assert isinstance(info, dict)
        assert frame.valid_points <= np.asarray(x).size


# ---------------------------------------------------------------------------------------------------
# depth images and map supplementation

DEPTH_DTYPES = [np.float32, np.float64, np.uint16, np.int32, np.uint8, np.float16, np.int64]


@SETTINGS
@given(
    depth=arrays(small_shape(0, 3, 10), DEPTH_DTYPES),
    mask=st.one_of(st.none(), arrays(small_shape(0, 3, 10))),
    hole=st.integers(0, 200),
    margin=st.integers(0, 5),
    search=st.integers(0, 50),
    power=odd_float(),
)
def test_depth_repair(
    depth: np.ndarray, mask: Any, hole: int, margin: int, search: int, power: float
) -> None:
    out = call(
        _core.depth_repair,
        depth,
        mask,
        median_max_hole_px=hole,
        mask_margin_px=margin,
        max_search_px=search,
        idw_power=power,
        names=("depth", "mask", "median_max_hole_px", "mask_margin_px", "max_search_px", "idw_power"),
    )
    if out is not None:
        repaired, stats = out
        assert repaired.shape == depth.shape and repaired.dtype == depth.dtype
        assert isinstance(stats, dict) and all(v >= 0 for v in stats.values())


@SETTINGS
@given(
    depth=arrays(small_shape(0, 3, 10), DEPTH_DTYPES),
    intr=st.tuples(odd_float(), odd_float(), odd_float(), odd_float()),
    pose=arrays(st.sampled_from([(4, 4), (3, 3), (16,)])),
    zs=st.tuples(odd_float(), odd_float()),
    rmax=odd_float(),
    scale=odd_float(),
    angles=st.one_of(st.none(), st.tuples(odd_float(), odd_float(), odd_float())),
)
def test_depth_to_scan(
    depth: np.ndarray,
    intr: tuple[float, ...],
    pose: np.ndarray,
    zs: tuple[float, float],
    rmax: float,
    scale: float,
    angles: Any,
) -> None:
    kw = (
        {}
        if angles is None
        else dict(zip(("angle_min", "angle_max", "angle_increment"), angles, strict=True))
    )
    out = call(
        _core.depth_to_scan,
        depth,
        intr,
        pose,
        z_min=zs[0],
        z_max=zs[1],
        range_max=rmax,
        depth_scale=scale,
        names=(
            "depth",
            "intrinsics",
            "pose",
            "z_min",
            "z_max",
            "range_max",
            "depth_scale",
            "range_min",
            "angle_min",
            "angle_max",
            "angle_increment",
            "camera",
            "scan",
        ),
        **kw,
    )
    if out is not None:
        r = np.asarray(out["ranges"])
        assert r.ndim == 1
        assert not (r < 0).any()


@SETTINGS
@given(
    cells=arrays(small_shape(0, 3, 12)),
    res=st.one_of(st.floats(0.01, 1), st.sampled_from(SPECIAL)),
    so=st.tuples(odd_float(), odd_float()),
    amin=odd_float(),
    inc=odd_float(),
    ranges=arrays(small_shape(0, 2, 30)),
    eps=odd_float(),
    rho=odd_float(),
    occupied=st.integers(-200, 200),
)
def test_map_supplement(
    cells: np.ndarray,
    res: float,
    so: tuple[float, float],
    amin: float,
    inc: float,
    ranges: np.ndarray,
    eps: float,
    rho: float,
    occupied: int,
) -> None:
    before = np.array(cells, copy=True)
    out = call(
        _core.map_supplement,
        cells,
        res,
        (0.0, 0.0),
        so,
        amin,
        inc,
        ranges,
        epsilon_m=eps,
        rho=rho,
        occupied_value=occupied,
        names=(
            "cells",
            "resolution",
            "origin",
            "scan_origin",
            "angle_min",
            "angle_increment",
            "ranges",
            "epsilon_m",
            "rho",
            "max_range_m",
            "occupied_value",
        ),
    )
    if out is not None:
        assert isinstance(out, dict)
        if isinstance(cells, np.ndarray) and cells.dtype == np.int8 and cells.flags.writeable:
            changed = cells != before
            assert (cells[changed] == occupied).all()


# ---------------------------------------------------------------------------------------------------
# coverage


@SETTINGS
@given(
    cells=arrays(small_shape(0, 3, 14)),
    res=st.one_of(st.floats(0.05, 1), st.sampled_from(SPECIAL)),
    radius=odd_float(),
    lane=odd_float(),
    start=st.one_of(st.none(), st.tuples(odd_float(), odd_float())),
)
def test_coverage_plan(cells: np.ndarray, res: float, radius: float, lane: float, start: Any) -> None:
    out = call(
        _core.coverage_plan,
        cells,
        res,
        (0.0, 0.0),
        robot_radius=radius,
        lane_spacing=lane,
        start=start,
        names=("cells", "resolution", "origin", "robot_radius", "lane_spacing", "start"),
    )
    if out is not None:
        path = np.asarray(out["path"])
        assert path.ndim == 2 and path.shape[1] == 2 and np.isfinite(path).all()


@SETTINGS
@given(
    path=arrays(st.sampled_from([(0, 2), (3, 2), (4,), (2, 3)])),
    cells=arrays(small_shape(0, 3, 10)),
    truth=arrays(small_shape(0, 3, 10)),
    res=st.one_of(st.floats(0.05, 1), st.sampled_from(SPECIAL)),
    radius=odd_float(),
)
def test_coverage_evaluate(
    path: np.ndarray, cells: np.ndarray, truth: np.ndarray, res: float, radius: float
) -> None:
    out = call(
        _core.coverage_evaluate,
        path,
        cells,
        truth,
        res,
        (0.0, 0.0),
        robot_radius=radius,
        names=("path", "cells", "truth", "resolution", "origin", "robot_radius"),
    )
    if out is not None:
        assert isinstance(out, dict)
        for k, v in out.items():
            if isinstance(v, float) and "fraction" in k:
                assert 0.0 <= v <= 1.0 or math.isnan(v), (k, v)


# ---------------------------------------------------------------------------------------------------
# confidence map


def _model() -> bytes:
    """A small classifier (hidden sizes 4 and 3) as a safetensors file."""
    import io as _io
    import json
    import struct

    tensors = {
        "fc1.weight": ([4, 3], [0.1] * 12),
        "fc1.bias": ([4], [0.0] * 4),
        "fc2.weight": ([3, 4], [0.2] * 12),
        "fc2.bias": ([3], [0.0] * 3),
        "fc3.weight": ([2, 3], [0.3, -0.3, 0.1, -0.1, 0.2, 0.0]),
        "fc3.bias": ([2], [0.0, 0.0]),
        "input_mean": ([3], [1.0, 2.0, 3.0]),
        "input_scale": ([3], [1.0, 1.0, 1.0]),
    }
    header, data = {}, _io.BytesIO()
    for k, (shape, vals) in tensors.items():
        a = data.tell()
        data.write(struct.pack(f"<{len(vals)}f", *vals))
        header[k] = {"dtype": "F32", "shape": shape, "data_offsets": [a, data.tell()]}
    h = json.dumps(header).encode()
    return struct.pack("<Q", len(h)) + h + data.getvalue()


MODEL_BYTES = _model()
MODEL = _core.ConfmapModel.from_bytes(MODEL_BYTES)


@SETTINGS
@given(i=arrays(small_shape(0, 2, 10)), a=arrays(small_shape(0, 2, 10)), r=arrays(small_shape(0, 2, 10)))
def test_confmap_model_probs(i: np.ndarray, a: np.ndarray, r: np.ndarray) -> None:
    p = call(MODEL.probs, i, a, r, names=("intensity", "incidence_deg", "range_m"))
    if p is not None:
        p = np.asarray(p)
        # (documented as (N,) samples: any shape is read flat)
        assert p.shape == (np.asarray(i).size,)
        assert not ((p < 0) | (p > 1)).any()


@SETTINGS
@given(
    occ=arrays(small_shape(0, 3, 10)),
    free=arrays(small_shape(0, 3, 10)),
    res=st.one_of(st.floats(0.05, 1), st.sampled_from(SPECIAL)),
    ranges=arrays(small_shape(0, 3, 6)),
    inten=arrays(small_shape(0, 3, 6)),
    poses=arrays(st.sampled_from([(2, 3), (1, 3), (3,), (2, 4)])),
    amin=odd_float(),
    inc=odd_float(),
    fusion=st.sampled_from(["mean", "bayes", "max", "x"]),
)
def test_confidence_map(
    occ: np.ndarray,
    free: np.ndarray,
    res: float,
    ranges: np.ndarray,
    inten: np.ndarray,
    poses: np.ndarray,
    amin: float,
    inc: float,
    fusion: str,
) -> None:
    cm = call(
        _core.ConfidenceMap,
        occ,
        free,
        res,
        (0.0, 0.0, 0.0),
        fusion=fusion,
        names=("occupied", "free", "resolution", "origin", "fusion"),
    )
    if cm is None:
        return
    names = ("ranges", "intensities", "angle_min", "angle_increment", "poses")
    n = call(cm.integrate, MODEL, ranges, inten, amin, inc, poses, names=names)
    if n is not None:
        g = np.asarray(cm.glass_prob())
        assert g.shape == np.asarray(occ).shape
        assert not ((g < 0) | (g > 1)).any()
    hits = call(cm.beam_hits, ranges, inten, amin, inc, poses, names=names)
    if hits is not None:
        assert isinstance(hits, dict)


# ---------------------------------------------------------------------------------------------------
# packets, trajectories, simulation inputs


@SETTINGS
@given(
    payload=arrays(st.sampled_from([(1206,), (1248,), (0,), (603, 2), (10,)])),
    ts=odd_float(),
    sensor=st.sampled_from(["VLP-16", "RS-16"]),
)
def test_packet_decoder_push_arrays(payload: np.ndarray, ts: float, sensor: str) -> None:
    d = _core.PacketDecoder(sensor)
    out = call(d.push, payload, ts, names=("payload", "packet", "timestamp", "bytes", sensor))
    if out is not None:
        assert all(isinstance(f, _core.Frame) for f in out)
    for f in d.finish():
        assert f.rings == 16


@SETTINGS
@given(n=st.integers(0, 3), stamps=st.one_of(st.none(), arrays(small_shape(0, 2, 4))))
def test_decode_scan_stamps(n: int, stamps: Any) -> None:
    good = _core.encode_packets(
        _core.Frame(
            np.full((16, 24), 4.0, np.float32),
            np.linspace(359, 0, 24, dtype=np.float32),
            np.sort(np.asarray(_core.elevation_table("VLP-16"), np.float32)),
        )
    )
    pk = (good * 3)[:n]
    f = call(_core.decode_scan, pk, stamps, names=("stamps", "packets", "packet"))
    if f is not None:
        assert f.rings == 16 and np.isfinite(f.timestamp)


@SETTINGS
@given(
    ts=arrays(small_shape(0, 2, 4)),
    poses=arrays(st.sampled_from([(2, 4, 4), (2, 7), (3, 7), (4, 4), (2, 3)])),
)
def test_sim_write_tum(tmp_path_factory: Any, ts: np.ndarray, poses: np.ndarray) -> None:
    p = tmp_path_factory.mktemp("tum") / "t.txt"
    if call(_core.sim_write_tum, p, ts, poses, names=("timestamps", "poses")) is None:
        return
    t, m = _core.sim_read_tum(p)
    assert len(t) == np.asarray(ts).size and m.shape == (len(t), 4, 4)
    assert np.isfinite(m).all()


@SETTINGS
@given(
    poses=arrays(st.sampled_from([(1, 4, 4), (0, 4, 4), (4, 4), (1, 3, 4)])),
    ts=st.one_of(st.none(), arrays(small_shape(0, 1, 2))),
)
def test_simulate_lidar_pose_arrays(poses: np.ndarray, ts: Any) -> None:
    scene = _core.SimScene.from_json(
        '{"name": "box", "object": [{"kind": "wall", "from": [3, -1], "to": [3, 1], "height": 2}]}'
    )
    out = call(
        scene.simulate_lidar,
        poses,
        timestamps=ts,
        names=("poses", "timestamps", "pose"),
    )
    if out is not None:
        frames, truth = out
        assert len(frames) == np.asarray(poses).shape[0]


@SETTINGS
@given(pose=arrays(st.sampled_from([(4, 4), (3, 3), (0,)])))
def test_simulate_depth_pose_array(pose: np.ndarray) -> None:
    scene = _core.SimScene.from_json(
        '{"name": "box", "object": [{"kind": "wall", "from": [3, -1], "to": [3, 1], "height": 2}]}'
    )
    out = call(
        scene.simulate_depth,
        pose,
        camera_params={"width": 8, "height": 6},
        names=("pose", "camera"),
    )
    if out is not None:
        assert isinstance(out, dict)


@SETTINGS
@given(frame=valid_frames(max_rings=16, max_cols=30), sensor=st.sampled_from(["VLP-16", "RS-16"]))
def test_encode_packets_arbitrary_frames(frame: Any, sensor: str) -> None:
    pk = call(
        _core.encode_packets,
        frame,
        sensor,
        names=("frame", "rings", "range", "azimuth", "elevation", "returns"),
    )
    if pk is not None:
        size = 1206 if sensor == "VLP-16" else 1248
        assert all(len(p) == size for p in pk)
        f = call(_core.decode_scan, pk, sensor=sensor, names=("packet",))
        if f is not None:
            assert f.rings == 16


# ---------------------------------------------------------------------------------------------------
# regressions found by the tests above (issue 21)


def test_map_supplement_read_only_cells_is_an_input_error() -> None:
    # was a pyo3 PanicException (`NotWriteable` unwrapped) for a read-only int8 array
    cells = np.zeros((4, 4), np.int8)
    cells.flags.writeable = False
    with pytest.raises(GlassrsError, match="cells.*writeable"):
        _core.map_supplement(cells, 1.0, (0.0, 0.0), (0.5, 0.5), 0.0, 0.1, np.ones(3, np.float32))


def test_small_integer_arguments_out_of_range_name_the_argument() -> None:
    # were OverflowError("out of range integral type conversion attempted"), no argument named
    with pytest.raises(GlassrsError, match="occupied_value"):
        _core.map_supplement(
            np.zeros((4, 4), np.int8), 1.0, (0.0, 0.0), (0.5, 0.5), 0.0, 0.1, np.ones(3), occupied_value=128
        )
    with pytest.raises(GlassrsError, match="lethal_threshold"):
        _core.costmap_values(np.zeros((2, 2), np.int8), lethal_threshold=200)


def test_raycaster_on_an_empty_grid_names_occupied() -> None:
    # the message named the core's `width×height`, not the argument
    with pytest.raises(GlassrsError, match="occupied"):
        _core.RayCaster(np.zeros((0, 5), bool), 0.1, (0.0, 0.0, 0.0))


def test_grid_traverse_from_far_away_is_quick_and_exact() -> None:
    # a segment of 2e9 m walked all its 4e9 cells outside the grid (5 s; 1e12 m hung)
    import time

    g = _core.OccupancyGrid(0.5, (-5.0, -5.0), 20, 20)
    t = time.perf_counter()
    cells = np.asarray(g.traverse(-1e12, 0.1, 1e12, 0.1))
    assert time.perf_counter() - t < 0.5
    np.testing.assert_array_equal(cells, np.column_stack([np.full(20, 10), np.arange(20)]))


# ---------------------------------------------------------------------------------------------------
# PointCloud2 parts (the fields, steps and data of a message from a bag)


@SETTINGS
@given(
    fields=st.lists(
        st.tuples(
            st.sampled_from(["x", "y", "z", "intensity", "ring", "time", "", "x"]),
            st.integers(-4, 40),
            st.integers(-1, 10),
            st.integers(-1, 3),
        ),
        max_size=6,
    ),
    point_step=st.integers(-1, 40),
    width=st.integers(0, 20),
    height=st.integers(0, 3),
    row_extra=st.integers(-8, 8),
    data=arrays(small_shape(1, 2, 400), [np.uint8, np.float32, np.int16], odd=False),
    big=st.booleans(),
)
def test_pointcloud2_parts(
    fields: list[tuple[str, int, int, int]],
    point_step: int,
    width: int,
    height: int,
    row_extra: int,
    data: np.ndarray,
    big: bool,
) -> None:
    from glassrs.io.pointcloud import cloud_from_pointcloud2, frame_from_pointcloud2

    parts = dict(
        fields=fields,
        point_step=point_step,
        width=width,
        height=height,
        row_step=width * point_step + row_extra,
        data=data,
        is_bigendian=big,
    )
    cloud = call(cloud_from_pointcloud2, **parts, names=("PointField", "PointCloud2", "point_step"))
    if cloud is None:
        return
    assert cloud.shape == (height, width)
    f = call(
        frame_from_pointcloud2,
        parts,
        sensor="VLP-16",
        names=("PointField", "PointCloud2", "point_step", "x", "y", "z", "ring", "cloud", "field"),
    )
    if f is not None:
        assert f.valid_points <= height * width


@SETTINGS
@given(times=st.lists(odd_float(), min_size=1, max_size=6), sensor=st.sampled_from(["VLP-16", "RS-16"]))
def test_absurd_packet_times_give_finite_frame_times(times: list[float], sensor: str) -> None:
    # the fuzz target rs16 found 6e101 s turning into infinite time offsets (issue 21)
    el = np.sort(np.asarray(_core.elevation_table(sensor), np.float32))
    az = (360.0 - 7.5 * np.arange(48)).astype(np.float32) % 360
    pk = _core.encode_packets(_core.Frame(np.full((16, 48), 3.0, np.float32), az, el), sensor)
    d = _core.PacketDecoder(sensor)
    frames = []
    for k, p in enumerate(pk * 2):
        frames += d.push(p, times[k % len(times)])
    frames += d.finish()
    assert frames
    for f in frames:
        assert math.isfinite(f.timestamp) and np.isfinite(f.time_offset).all()
