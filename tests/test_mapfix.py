"""``glassrs mapfix`` and ``glassrs coverage`` end to end on files: the simulator's glass partition
(see test_depth_supplement) written as a map_server LiDAR map, an RGB-D folder (16-bit PNG depth in
mm, PNG masks, TUM poses, camera.yaml) and a true map; the coverage metrics before and after."""

from __future__ import annotations

import json

import numpy as np
import pytest
from glassrs import sim as gs
from glassrs.cli import main
from glassrs.trajectory import write_tum
from test_depth_supplement import camera_views, lidar_map, scene, true_map


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    pytest.importorskip("PIL")
    from glassrs import depth as gd
    from PIL import Image

    root = tmp_path_factory.mktemp("mapfix")
    sc = scene()
    lidar = lidar_map(sc)
    lidar.save(root / "lidar.yaml")
    true_map(lidar.data.shape).save(root / "truth.yaml")
    src = root / "run"
    (src / "depth").mkdir(parents=True)
    (src / "masks").mkdir()
    cam = gs.default_depth_camera()
    (src / "camera.yaml").write_text(
        "".join(f"{k}: {cam[k]}\n" for k in ("width", "height", "fx", "fy", "cx", "cy"))
        + "depth_scale: 0.001\n"
    )
    views = camera_views()
    for k, t in enumerate(views):
        img = sc.simulate_depth(t, seed=k)
        gd.write_depth(src / "depth" / f"{k:04d}.png", img.depth_m)  # float m → uint16 mm
        Image.fromarray(img.glass_mask * 255).save(src / "masks" / f"{k:04d}.png")
    write_tum(src / "poses.txt", np.arange(len(views), dtype=float), np.array(views))
    return root


def test_mapfix_then_coverage_metrics(files, capsys):
    root = files
    assert (
        main(
            [
                "mapfix",
                "--map",
                str(root / "lidar.yaml"),
                "--rgbd",
                str(root / "run"),
                "--masks",
                str(root / "run" / "masks"),
                "--out",
                str(root / "fixed"),
            ]
        )
        == 0
    )
    report = json.loads((root / "fixed" / "mapfix.json").read_text())
    assert report["images"] == 15 and report["cells_added"] > 100
    for name, yaml in (("before", root / "lidar.yaml"), ("after", root / "fixed" / "map.yaml")):
        assert (
            main(
                [
                    "coverage",
                    "--map",
                    str(yaml),
                    "--truth",
                    str(root / "truth.yaml"),
                    "--out",
                    str(root / name),
                    "--start",
                    "1.0",
                    "1.0",
                ]
            )
            == 0
        )
        assert (root / name / "coverage.png").stat().st_size > 1000
        tum = np.loadtxt(root / name / "path.tum")
        assert tum.shape[1] == 8
    out = capsys.readouterr().out
    assert "WCR" in out and "GOR" in out
    before = json.loads((root / "before" / "metrics.json").read_text())
    after = json.loads((root / "after" / "metrics.json").read_text())
    assert before["CP"] is True and before["WCR"] > 30.0
    assert after["CP"] is False and after["WCR"] <= 1.0
    assert after["OPN"] > before["OPN"]


def test_mapfix_errors_are_clear(files, capsys):
    root = files
    # a masks folder without the images' files
    empty = root / "nomasks"
    empty.mkdir(exist_ok=True)
    assert (
        main(
            [
                "mapfix",
                "--map",
                str(root / "lidar.yaml"),
                "--rgbd",
                str(root / "run"),
                "--masks",
                str(empty),
                "--out",
                str(root / "x"),
            ]
        )
        == 1
    )
    assert "--masks" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # --masks or --seg is required
        main(
            [
                "mapfix",
                "--map",
                str(root / "lidar.yaml"),
                "--rgbd",
                str(root / "run"),
                "--out",
                str(root / "x"),
            ]
        )
