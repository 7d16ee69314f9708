"""Point clouds ⇄ frames: organising against a known frame, PointCloud2 layouts, bad input."""

import glassrs
import numpy as np
import pytest
from glassrs.io import pointcloud as pc
from hypothesis import given, settings
from hypothesis import strategies as st

VLP16_IDS_EL = np.array([-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15], np.float32)


def known_frame(columns=360, seed=0, nan_share=0.1):
    """A VLP-16-like frame (rings by elevation) with azimuths at bin centres and random ranges."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5, 80, (16, columns)).astype(np.float32)
    r[rng.random(r.shape) < nan_share] = np.nan
    az = (np.arange(columns) + 0.5) * 360.0 / columns
    el = np.arange(-15, 16, 2, dtype=np.float32)
    inten = rng.integers(0, 256, r.shape).astype(np.float32)
    t = np.broadcast_to(np.arange(columns, dtype=np.float32) * 5.5e-5, r.shape)
    return glassrs.Frame(r, az, el, intensity=inten, time_offset=t, timestamp=7.25)


def assert_same_frame(a, b, range_rtol=1e-6):
    assert a.shape == b.shape
    np.testing.assert_array_equal(np.isnan(a.range), np.isnan(b.range))
    np.testing.assert_allclose(a.range, b.range, rtol=range_rtol)
    for k in ("x", "y", "z"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    ok = np.isfinite(a.range)
    np.testing.assert_array_equal(a.intensity[ok], b.intensity[ok])
    np.testing.assert_array_equal(a.time_offset[ok], b.time_offset[ok])
    np.testing.assert_allclose(a.azimuth_deg, b.azimuth_deg, atol=1e-3)
    np.testing.assert_allclose(a.elevation_deg, b.elevation_deg, atol=1e-3)


def test_organise_a_shuffled_cloud_recovers_the_frame():
    f = known_frame()
    cloud = pc.frame_to_cloud(f)
    assert cloud.size == f.valid_points
    np.random.default_rng(1).shuffle(cloud)
    g, rep = pc.organize(cloud, columns=360, timestamp=f.timestamp)
    assert_same_frame(f, g)
    assert g.timestamp == 7.25
    assert not rep["reordered"] and rep["duplicates"] == 0 and rep["placed"] == f.valid_points
    # the range equals |xyz| of the stored point (the analytic definition), not the source's float
    np.testing.assert_allclose(g.range, np.sqrt(g.x**2 + g.y**2 + g.z**2), rtol=1e-6)


def test_interleaved_laser_ids_are_ordered_by_elevation():
    f = known_frame(columns=180)
    cloud = pc.frame_to_cloud(f)
    # relabel rows with VLP-16 laser ids: row of elevation e gets the id whose table angle is e
    id_of_row = np.array([int(np.where(VLP16_IDS_EL == e)[0][0]) for e in f.elevation_deg])
    cloud["ring"] = id_of_row[cloud["ring"]]
    g, rep = pc.organize(cloud, columns=180)
    assert rep["reordered"]
    np.testing.assert_array_equal(rep["ring_of_row"], id_of_row)
    assert_same_frame(f, g)


def test_cloud_without_ring_uses_the_sensor_table():
    f = known_frame(columns=90)
    cloud = pc.frame_to_cloud(f, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("intensity", "f4")])
    with pytest.raises(glassrs.InputError, match="elevation table"):
        pc.organize(cloud, columns=90)
    g, rep = pc.organize(cloud, columns=90, sensor="VLP-16")
    assert rep["unmatched"] == 0
    assert_same_frame_no_time(f, g)


def assert_same_frame_no_time(a, b):
    np.testing.assert_array_equal(np.isnan(a.range), np.isnan(b.range))
    np.testing.assert_allclose(a.range, b.range, rtol=1e-6)
    np.testing.assert_array_equal(a.x, b.x)


def test_organised_cloud_keeps_its_layout():
    f = known_frame(columns=100)
    grid = pc.frame_to_cloud(f, organized=True)
    assert grid.shape == (16, 100)
    g = pc.cloud_to_frame(grid)
    assert_same_frame(f, g)


def test_duplicate_cell_rule():
    # two points in one 0.2° cell, 1 m and 2 m: one layer keeps the nearer, two layers keep both
    dt = np.dtype([("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "u2")])
    pts = np.array([(2, 0, 0, 0), (1, 0, 0, 0), (3, 0, 0, 1)], dt)
    f, rep = pc.organize(pts, rings=2)
    assert f.range[0, 0] == 1 and rep["duplicates"] == 1
    f2, rep2 = pc.organize(pts, rings=2, returns=2)
    assert f2.layer(1)["range"][0, 0] == 2 and rep2["duplicates"] == 0
    assert np.isnan(f2.layer(1)["range"][1, 0])


def test_nan_points_are_no_return_and_bad_rings_fail():
    dt = np.dtype([("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "u2")])
    pts = np.array([(np.nan, 0, 0, 0), (1, 0, 0, 0)], dt)
    f, rep = pc.organize(pts, rings=16)
    assert rep["no_return"] == 1 and f.valid_points == 1
    pts["ring"][1] = 16
    with pytest.raises(glassrs.InputError, match=r"ring\[1\]"):
        pc.organize(pts, rings=16)
    signed = np.array([(1, 0, 0, -1)], [("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "i2")])
    with pytest.raises(glassrs.InputError, match="ring"):
        pc.organize(signed, rings=16)


@pytest.mark.parametrize(
    "fields, match",
    [
        ([("x", "u1"), ("y", "f4"), ("z", "f4"), ("ring", "u2")], "field 'x'"),
        ([("x", "f4"), ("y", "f4"), ("z", "f4"), ("ring", "f4")], "field 'ring'"),
        ([("x", "f4"), ("y", "f4"), ("ring", "u2")], "'z' is missing"),
        ([("x", "f4", (2,)), ("y", "f4"), ("z", "f4"), ("ring", "u2")], "field 'x'"),
    ],
)
def test_wrong_field_types_are_input_errors(fields, match):
    with pytest.raises(glassrs.InputError, match=match):
        pc.organize(np.zeros(3, fields), rings=16)


def test_not_a_structured_array():
    with pytest.raises(glassrs.InputError, match="structured"):
        pc.organize(np.zeros((3, 3)))


@st.composite
def layouts(draw):
    """A random PointCloud2 point layout: field order, gaps, trailing padding, types, endianness."""
    names = draw(st.permutations(["x", "y", "z", "intensity", "ring", "time"]))
    ftype = {
        "x": "f4",
        "y": "f4",
        "z": "f4",
        "intensity": draw(st.sampled_from(["f4", "f8", "u1", "u2"])),
        "ring": draw(st.sampled_from(["u2", "u1", "i4", "u4"])),
        "time": draw(st.sampled_from(["f4", "f8"])),
    }
    if draw(st.booleans()):
        for k in ("x", "y", "z"):
            ftype[k] = "f8"
    order = draw(st.sampled_from(["<", ">"]))
    off, offsets = 0, []
    for n in names:
        off += draw(st.integers(0, 5))  # padding, possibly unaligned
        offsets.append(off)
        off += np.dtype(ftype[n]).itemsize
    itemsize = off + draw(st.integers(0, 9))
    dt = np.dtype(
        {
            "names": list(names),
            "formats": [order + ftype[n] for n in names],
            "offsets": offsets,
            "itemsize": itemsize,
        }
    )
    return dt


@settings(max_examples=40, deadline=None)
@given(layouts(), st.integers(0, 2**16), st.booleans(), st.integers(0, 13))
def test_pointcloud2_round_trip_random_layouts(dt, seed, organised, row_pad):
    f = known_frame(columns=72, seed=seed)
    pcl2 = pc.frame_to_pointcloud2(f, dtype=dt, organized=organised)
    assert pcl2["point_step"] == dt.itemsize
    # pad each row like drivers that align rows (row_step > width * point_step)
    h, w, step = pcl2["height"], pcl2["width"], pcl2["point_step"]
    raw = np.frombuffer(pcl2["data"], np.uint8).reshape(h, w * step)
    padded = np.zeros((h, w * step + row_pad), np.uint8)
    padded[:, : w * step] = raw
    msg = dict(pcl2, data=padded.tobytes(), row_step=w * step + row_pad)
    view = pc.cloud_from_pointcloud2(msg)
    assert view.shape == (h, w) and view.dtype == dt
    assert not view.flags.owndata  # a view of the message buffer, not a copy
    g = pc.frame_from_pointcloud2(msg, columns=72, timestamp=f.timestamp)
    np.testing.assert_array_equal(np.isnan(f.range), np.isnan(g.range))
    np.testing.assert_allclose(g.range, f.range, rtol=1e-6)
    np.testing.assert_array_equal(g.x, f.x)
    if dt["intensity"].kind == "f":
        np.testing.assert_array_equal(g.intensity[np.isfinite(g.range)], f.intensity[np.isfinite(f.range)])


def test_pointcloud2_field_tuples_and_velodyne_layout():
    f = known_frame(columns=36)
    p = pc.frame_to_pointcloud2(f)
    names = [(x.name, x.offset, x.datatype) for x in p["fields"]]
    assert names == [
        ("x", 0, 7),
        ("y", 4, 7),
        ("z", 8, 7),
        ("intensity", 16, 7),
        ("ring", 20, 4),
        ("time", 24, 7),
    ]
    assert p["point_step"] == 32 and p["height"] == 1 and not p["is_bigendian"]


@pytest.mark.parametrize(
    "change, err, match",
    [
        (dict(point_step=8), glassrs.FormatError, "point_step"),
        (dict(row_step=10), glassrs.FormatError, "row_step"),
        (dict(data=b"\0" * 10), glassrs.FormatError, "data holds"),
        (dict(fields=[("x", 0, 9, 1)]), glassrs.FormatError, "datatype 9"),
        (dict(fields=[("x", 0, 7, 1), ("x", 4, 7, 1)]), glassrs.FormatError, "twice"),
    ],
)
def test_broken_pointcloud2_is_a_format_error(change, err, match):
    p = pc.frame_to_pointcloud2(known_frame(columns=36))
    with pytest.raises(err, match=match):
        pc.cloud_from_pointcloud2(dict(p, **change))
    with pytest.raises(glassrs.InputError, match="data"):
        pc.cloud_from_pointcloud2({k: v for k, v in p.items() if k != "data"})


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["x", "y", "z", "ring", "intensity", "t"]),
            st.integers(-4, 40),
            st.integers(0, 10),
            st.integers(-1, 3),
        ),
        max_size=6,
    ),
    st.integers(-2, 48),
    st.integers(-8, 400),
    st.integers(-1, 4),
    st.integers(-1, 12),
    st.binary(max_size=600),
    st.booleans(),
)
def test_random_pointcloud2_messages_never_crash(fields, point_step, row_step, height, width, data, big):
    msg = dict(
        fields=fields,
        point_step=point_step,
        row_step=row_step,
        height=height,
        width=width,
        data=data,
        is_bigendian=big,
    )
    try:
        pc.frame_from_pointcloud2(msg, sensor="VLP-16")
    except glassrs.GlassrsError:
        pass
