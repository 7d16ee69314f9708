"""map_server files: the real yaml / pgm files read as nav2 reads them (checked against the formulas
on pixels parsed here with numpy), their broken `image:` paths, round trips, costmap values,
keepout masks."""

import shutil
import warnings

import glassrs
import numpy as np
import pytest
import yaml
from glassrs.maps import OccupancyMap, load_map, save_keepout


def numpy_pgm(path):
    """An independent P5 reader (header tokens, then the raw bytes)."""
    b = path.read_bytes()
    tokens, pos = [], 2
    while len(tokens) < 3:
        while b[pos : pos + 1].isspace():
            pos += 1
        if b[pos : pos + 1] == b"#":
            pos = b.index(b"\n", pos)
            continue
        end = pos
        while b[end : end + 1].isdigit():
            end += 1
        tokens.append(int(b[pos:end]))
        pos = end
    w, h, _ = tokens
    return np.frombuffer(b[pos + 1 : pos + 1 + w * h], np.uint8).reshape(h, w)


def nav2_values(img, mode, negate, occ, free):
    shade = img / 255.0
    p = shade if negate else 1.0 - shade
    out = np.full(img.shape, -1, np.int8)
    if mode == "raw":
        return np.where(img <= 100, img, -1).astype(np.int8)[::-1]
    out[p > occ] = 100
    out[p < free] = 0
    if mode == "scale":
        mid = (p >= free) & (p <= occ)
        out[mid] = np.round(100 * (p[mid] - free) / (occ - free)).astype(np.int8)
    return out[::-1]  # first image row = top; data row 0 = bottom


@pytest.mark.parametrize("name", ["map_office_raw.yaml", "map_office.yaml"])
def test_real_yaml_with_a_foreign_image_path(shared_data, name):
    y = shared_data("maps_tb3_office", name)
    spec = yaml.safe_load(y.read_text())
    assert spec["image"].startswith("/home/")  # another machine's path
    with pytest.warns(UserWarning, match="beside the yaml"):
        m = load_map(y)
    img = numpy_pgm(y.parent / spec["image"].rsplit("/", 1)[1])
    want = nav2_values(img, "trinary", False, spec["occupied_thresh"], spec["free_thresh"])
    np.testing.assert_array_equal(m.data, want)
    assert m.resolution == spec["resolution"] and m.origin == tuple(spec["origin"])
    assert m.data.dtype == np.int8 and m.data.shape == img.shape
    if name == "map_office_raw.yaml":
        # a SLAM map's three saver values: 0 → 100, 254 → 0, 205 → unknown
        assert set(np.unique(m.data)) == {-1, 0, 100}
        assert (m.data[::-1][img == 205] == -1).all() and (m.data[::-1][img == 0] == 100).all()


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
@pytest.mark.parametrize("negate", [0, 1])
def test_modes_on_the_hand_edited_willow_map(shared_data, tmp_path, mode, negate):
    pgm = shared_data("maps_willow", "willow-full-0.05.pgm")
    shutil.copy(pgm, tmp_path / "willow.pgm")
    (tmp_path / "willow.yaml").write_text(
        f"image: willow.pgm\nresolution: 0.05\norigin: [-1.5, 2.0, 0.0]\nnegate: {negate}\n"
        f"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {mode}\n"
    )
    m = load_map(tmp_path / "willow.yaml")
    want = nav2_values(numpy_pgm(pgm), mode, negate, 0.65, 0.196)
    np.testing.assert_array_equal(m.data, want)
    # round trip through map_saver's encoding: the same cells come back
    out = m.save(tmp_path / "copy.yaml")
    back = load_map(out)
    if mode == "trinary":
        np.testing.assert_array_equal(back.data, m.data)
    elif mode == "scale":
        # the saver writes p = v/100 and the loader rescales between the thresholds: occupied and
        # free cells come back, the values between move (and −1 needs an alpha channel)
        for v in (0, 100):
            np.testing.assert_array_equal(back.data[m.data == v], v)
    else:
        np.testing.assert_array_equal(back.data, m.data)
    assert yaml.safe_load(out.read_text())["image"] == "copy.pgm"


def test_round_trip_of_the_real_raw_map(shared_data, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_map(shared_data("maps_tb3_office", "map_office_raw.yaml"))
    out = m.save(tmp_path / "m.yaml")
    back = load_map(out)
    np.testing.assert_array_equal(back.data, m.data)
    assert back.origin == m.origin and back.resolution == m.resolution
    # the saved pixels are the original pixels (0 / 205 / 254)
    orig = numpy_pgm(shared_data("maps_tb3_office", "map_office_raw.pgm"))
    np.testing.assert_array_equal(numpy_pgm(tmp_path / "m.pgm"), orig)


def test_costmap_keepout_and_errors(tmp_path):
    data = np.array([[-1, 0, 50], [100, 99, 0]], np.int8)
    m = OccupancyMap(data, 0.1, (1.0, 2.0, 0.0))
    # nav2 static layer: 255 unknown, 254 lethal, scaled 254·v/100 between
    np.testing.assert_array_equal(m.costmap(), [[255, 0, 127], [254, 251, 0]])
    np.testing.assert_array_equal(m.costmap(trinary=True), [[255, 0, 0], [254, 0, 0]])
    glass = np.array([[False, False, True], [True, False, False]])
    y = save_keepout(tmp_path / "keepout.yaml", m, glass)
    k = load_map(y)
    np.testing.assert_array_equal(k.data, np.where(glass, 100, 0))
    assert k.origin == m.origin and yaml.safe_load(y.read_text())["mode"] == "trinary"
    with pytest.raises(glassrs.InputError):
        save_keepout(tmp_path / "k2.yaml", m, glass[:1])
    (tmp_path / "bad.yaml").write_text("image: nothing.pgm\nresolution: 0.05\n")
    with pytest.raises(glassrs.SourceError):
        load_map(tmp_path / "bad.yaml")
    (tmp_path / "t.pgm").write_bytes(b"P5\n2 2\n255\n\x00")
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.05\n")
    with pytest.raises(glassrs.FormatError):
        load_map(tmp_path / "t.yaml")
    (tmp_path / "t.yaml").write_text("image: t.pgm\n")
    with pytest.raises(glassrs.FormatError, match="resolution"):
        load_map(tmp_path / "t.yaml")
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.05\nmode: ternary\n")
    with pytest.raises(glassrs.FormatError, match="mode"):
        load_map(tmp_path / "t.yaml")
    (tmp_path / "t.yaml").write_text("[1, 2")
    with pytest.raises(glassrs.FormatError):
        load_map(tmp_path / "t.yaml")
