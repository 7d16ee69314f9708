"""The occupancy grid: glass cells occupied with corrected data, free with raw; map_server files."""

import glassrs
import numpy as np
import pytest
from glassrs.detect.ring_variance import RingVarianceDetector, calibrate
from glassrs.maps import OccupancyGrid, grid_from_frames, pose_at, quat_to_matrix, read_tum
from test_ring_variance import room


def test_glass_is_occupied_only_with_corrected_data():
    frames, labels = zip(*[room(s)[:2] for s in (1, 2)], strict=True)
    cfg, _ = calibrate(frames, labels)
    f, _, _ = room(5)
    det = RingVarianceDetector(cfg).detect(f)
    pose = np.eye(4)
    pose[2, 3] = 0.0
    kw = dict(resolution=0.05, bounds=(-5.0, -4.0, 8.0, 4.0), z_band=(-1.0, 1.0))
    raw = grid_from_frames([f], [pose], **kw)
    cor = grid_from_frames([f], [pose], points=[det.points], **kw)
    # true occupancy of the pane: the plane x = 3 m, |y| < 1 m, lies on a cell boundary, so at each y
    # the pane is the pair of cells that touch it (just before and just beyond x = 3 m)
    ys = np.arange(-1.0, 1.0, 0.05)
    pane = [(raw.cell(3.0 - 0.01, y), raw.cell(3.0 + 0.01, y)) for y in ys]
    p_raw, p_cor = raw.probability(), cor.probability()
    raw_free = np.mean([p_raw[a] < 0.25 and p_raw[b] < 0.25 for a, b in pane])
    cor_occ = np.mean([p_cor[a] > 0.65 or p_cor[b] > 0.65 for a, b in pane])
    assert raw_free >= 0.95 and cor_occ >= 0.95, (raw_free, cor_occ)
    # the corridor wall behind the glass is seen only through it
    i, j = raw.cell(7.01, 0.0)
    assert p_raw[i, j] > 0.65 and p_cor[i, j] == pytest.approx(0.5)


def test_map_server_files(tmp_path):
    g = OccupancyGrid(0.1, (-1.0, -2.0), 40, 30)
    for _ in range(3):  # three rays: free cells reach p < 0.25
        g.integrate(np.array([2.0]), np.array([0.0]), np.array([0.0]), np.eye(4))
    g.save(tmp_path / "map", free_thresh=0.25)
    data = (tmp_path / "map.pgm").read_bytes()
    header = b"P5\n40 30\n255\n"
    assert data.startswith(header)
    img = np.frombuffer(data[len(header) :], np.uint8).reshape(30, 40)
    assert set(np.unique(img)) <= {0, 205, 254}
    i, j = g.cell(2.0, 0.0)  # row i counts from the bottom; the image's first row is the top
    assert img[29 - i, j] == 0 and img[29 - i, j - 5] == 254 and img[0, 0] == 205
    np.testing.assert_array_equal(img, g.trinary_image(0.65, 0.25))
    y = (tmp_path / "map.yaml").read_text()
    for line in (
        "image: map.pgm",
        "resolution: 0.1",
        "origin: [-1, -2, 0.0]",
        "negate: 0",
        "occupied_thresh: 0.65",
        "free_thresh: 0.25",
        "mode: trinary",
    ):
        assert line in y
    with pytest.raises(glassrs.InputError):
        g.save(tmp_path / "m2", free_thresh=0.9)
    with pytest.raises(glassrs.InputError):
        OccupancyGrid(-1.0, (0, 0), 10, 10)
    with pytest.raises(glassrs.InputError):
        g.integrate(np.ones(3), np.ones(2), np.ones(3), np.eye(4))


def test_tum_poses(tmp_path):
    p = tmp_path / "poses.txt"
    # 90° about z: qz = qw = sqrt(1/2)
    p.write_text(
        "# t tx ty tz qx qy qz qw\n0.0 1 2 0 0 0 0 1\n1.0 3 4 0 0 0 0.7071067811865476 0.7071067811865476\n"
    )
    t, poses = read_tum(p)
    np.testing.assert_array_equal(t, [0.0, 1.0])
    np.testing.assert_allclose(poses[1][:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(pose_at(t, poses, 0.9)[:3, 3], [3, 4, 0])
    # the sensor's ray from the posed origin: a point 1 m ahead lands 1 m along +y
    g = OccupancyGrid(0.1, (0.0, 0.0), 100, 100)
    pose = quat_to_matrix([3.02, 4.02, 0], [0, 0, 0.7071, 0.7071])  # off cell boundaries
    g.integrate(np.array([1.0]), np.array([0.0]), np.array([0.0]), pose)
    end = pose @ [1.0, 0.0, 0.0, 1.0]
    np.testing.assert_allclose(end[:2], [3.02, 5.02], atol=1e-6)
    i, j = g.cell(end[0], end[1])
    assert g.probability()[i, j] > 0.65
    (tmp_path / "bad.txt").write_text("0 1 2\n")
    with pytest.raises(glassrs.FormatError):
        read_tum(tmp_path / "bad.txt")
