"""Exact ray casting and grid traversal on the real maps, against a brute-force segment test over
every occupied cell (numpy slab test, float64)."""

import warnings

import glassrs
import numpy as np
import pytest
from glassrs.maps import OccupancyGrid, OccupancyMap, load_map

REAL = [
    ("maps_tb3_office", "map_office_raw.yaml"),
    ("maps_tb3_office", "map_office.yaml"),
    ("maps_willow", "willow-full-0.05.pgm"),
    ("maps_freiburg", "intel.pgm"),
    ("maps_freiburg", "csail.pgm"),
]


def real_map(shared_data, folder, name):
    p = shared_data(folder, name)
    if p.suffix == ".yaml":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_map(p)
    # no yaml: 0.05 m and the origin at (−3, −2) (any geometry serves the comparison)
    px, mx = glassrs._core.read_pgm(p)
    data = glassrs._core.pgm_to_occupancy(px, mx, free_thresh=0.196)
    return OccupancyMap(data, 0.05, (-3.0, -2.0, 0.0))


def brute_entry(m, x0, y0, dx, dy, max_t):
    """Smallest entry distance over the occupied cells' boxes of rays (x0, y0) + t (dx, dy), t in
    [0, max_t] (world units; the map's origin has no yaw)."""
    i, j = np.nonzero(m.occupied)
    lo_x = m.origin[0] + j * m.resolution
    lo_y = m.origin[1] + i * m.resolution
    out = np.full(len(dx), max_t)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(len(dx)):
            ax = (lo_x - x0) / dx[k]
            bx = (lo_x + m.resolution - x0) / dx[k]
            ay = (lo_y - y0) / dy[k]
            by = (lo_y + m.resolution - y0) / dy[k]
            t0 = np.maximum(np.maximum(np.minimum(ax, bx), np.minimum(ay, by)), 0.0)
            t1 = np.minimum(np.minimum(np.maximum(ax, bx), np.maximum(ay, by)), max_t)
            hit = t0 < t1
            if hit.any():
                out[k] = min(max_t, t0[hit].min())
    return out


@pytest.mark.parametrize("folder,name", REAL)
def test_ranges_match_brute_force_on_real_maps(shared_data, folder, name):
    m = real_map(shared_data, folder, name)
    rng = np.random.default_rng(7)
    free = np.argwhere(m.free)
    cells = free[rng.integers(len(free), size=6)]
    poses = np.column_stack(
        [
            m.origin[0] + (cells[:, 1] + rng.random(6)) * m.resolution,
            m.origin[1] + (cells[:, 0] + rng.random(6)) * m.resolution,
            rng.uniform(-np.pi, np.pi, 6),
        ]
    )
    angles = np.linspace(-np.pi, np.pi, 60, endpoint=False) + 0.0123
    got = m.raycast(poses, angles, 25.0)
    assert got.shape == (6, 60) and got.dtype == np.float32
    for p, row in zip(poses, got, strict=True):
        th = p[2] + angles
        want = brute_entry(m, p[0], p[1], np.cos(th), np.sin(th), 25.0)
        np.testing.assert_allclose(row, want, rtol=0, atol=2e-6)
    assert (got < 25.0).mean() > 0.15  # many beams hit a wall (poses may lie outside a building)


@pytest.mark.parametrize("folder,name", REAL[:3])
def test_traversal_is_the_set_of_crossed_cells(shared_data, folder, name):
    m = real_map(shared_data, folder, name)
    g = OccupancyGrid(m.resolution, m.origin[:2], m.width, m.height)
    rng = np.random.default_rng(3)
    ext = np.array([m.width, m.height]) * m.resolution
    for _ in range(40):
        a = np.array(m.origin[:2]) + rng.random(2) * ext
        b = a + rng.normal(size=2) * 3.0
        cells = g.traverse(a[0], a[1], b[0], b[1])
        # brute force: every cell whose box the segment meets over a positive length
        lo = np.floor((np.minimum(a, b) - np.array(m.origin[:2])) / m.resolution).astype(int) - 1
        hi = np.floor((np.maximum(a, b) - np.array(m.origin[:2])) / m.resolution).astype(int) + 1
        jj, ii = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        jj, ii = jj.ravel(), ii.ravel()
        inside = (ii >= 0) & (jj >= 0) & (ii < m.height) & (jj < m.width)
        jj, ii = jj[inside], ii[inside]
        d = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            bx0 = m.origin[0] + jj * m.resolution
            by0 = m.origin[1] + ii * m.resolution
            ax_, bx_ = (bx0 - a[0]) / d[0], (bx0 + m.resolution - a[0]) / d[0]
            ay_, by_ = (by0 - a[1]) / d[1], (by0 + m.resolution - a[1]) / d[1]
            t0 = np.maximum(np.maximum(np.minimum(ax_, bx_), np.minimum(ay_, by_)), 0.0)
            t1 = np.minimum(np.minimum(np.maximum(ax_, bx_), np.maximum(ay_, by_)), 1.0)
        want = {(int(i), int(j)) for i, j in zip(ii[t0 < t1], jj[t0 < t1], strict=True)}
        assert {tuple(c) for c in cells.tolist()} == want
        assert len(cells) == len(want)  # each once
        if len(cells) > 1:  # 4-connected, in order
            assert (np.abs(np.diff(cells, axis=0)).sum(1) == 1).all()
        # the range along the segment's direction: the entry of its first occupied cell
        occ = m.occupied[cells[:, 0], cells[:, 1]] if len(cells) else np.zeros(0, bool)
        length = float(np.hypot(*d))
        r = m.raycast([[a[0], a[1], np.arctan2(d[1], d[0])]], [0.0], length)[0, 0]
        if occ.any():
            i, j = cells[np.argmax(occ)]
            k = np.flatnonzero((ii == i) & (jj == j))[0]
            assert r == pytest.approx(t0[k] * length, abs=2e-6)
        else:
            assert r == pytest.approx(length, abs=2e-6)


def test_rotated_origin_and_bad_input():
    data = np.zeros((20, 30), np.int8)
    data[10, 25] = 100
    m = OccupancyMap(data, 0.1, (0.0, 0.0, 0.0))
    r = m.raycast([[0.55, 1.05, 0.0]], [0.0, np.pi], 10.0)
    np.testing.assert_allclose(r, [[1.95, 10.0]], atol=1e-6)
    # the same map turned by 90° about the world origin: the beam turned with it
    rot = OccupancyMap(data, 0.1, (0.0, 0.0, np.pi / 2))
    np.testing.assert_allclose(rot.raycast([[-1.05, 0.55, np.pi / 2]], [0.0], 10.0), [[1.95]], atol=1e-6)
    with pytest.raises(glassrs.InputError):
        m.raycast([[0.0, 0.0]], [0.0], 10.0)
    with pytest.raises(glassrs.InputError):
        m.raycast([[0.0, 0.0, 0.0]], [0.0], -1.0)
    with pytest.raises(glassrs.InputError):
        m.raycast([[0.0, np.nan, 0.0]], [0.0], 1.0)
    with pytest.raises(glassrs.InputError):
        OccupancyMap(np.zeros((0, 3), np.int8), 0.1)
