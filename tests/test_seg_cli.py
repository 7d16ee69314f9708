"""``glassrs seg``: eval against independently counted baselines, predict, bench, export."""

import importlib.util
import json

import numpy as np
import pytest
from glassrs.cli import main


def test_eval_background_baseline_on_gdd(shared_data, tmp_path, capsys):
    pytest.importorskip("PIL")
    from glassrs.seg.data import find_pairs, read_mask

    root = shared_data("gdd_glass_subset")
    masks = [read_mask(p.mask) for p in find_pairs(root)]
    glass = sum(int(m.sum()) for m in masks) / sum(m.size for m in masks)
    out = tmp_path / "bg.json"
    assert main(["seg", "eval", str(root), "--baseline", "background", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "per-image mean" in text and "pooled" in text and "original resolution" in text
    d = json.loads(out.read_text())
    # all background: IoU 0, recall 0, BER 50, pixel accuracy = the background share, MAE = glass share
    assert d["pooled"]["iou"] == 0 and d["pooled"]["recall"] == 0 and d["pooled"]["ber"] == 50
    assert d["pooled"]["pixel_accuracy"] == pytest.approx(1 - glass, abs=1e-12)
    assert d["pooled"]["mae"] == pytest.approx(glass, abs=1e-12)
    assert d["mean"]["pixel_accuracy"] == pytest.approx(np.mean([1 - m.mean() for m in masks]), abs=1e-12)


@pytest.fixture
def one_thread():
    torch = pytest.importorskip("torch")
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_train_predict_eval_export_bench(shared_data, tmp_path, capsys, one_thread):
    pytest.importorskip("torchvision")
    from PIL import Image

    data = shared_data("msd_mirrornet")
    run = tmp_path / "run"
    common = ["--backbone", "resnet18", "--width", "32", "--skip", "16", "--output-stride", "16"]
    argv = ["seg", "train", str(data), "--out", str(run), "--size", "48", "--batch", "2", "--iterations", "2"]
    assert main(argv + common + ["--limit", "4", "--quiet"]) == 0
    assert (run / "model.safetensors").is_file() and json.loads((run / "config.json").read_text())[
        "iteration"
    ] == 2
    assert "2 iterations" in capsys.readouterr().out

    masks = tmp_path / "masks"
    assert (
        main(
            [
                "seg",
                "predict",
                str(data / "1021.jpg"),
                str(data / "603.jpg"),
                "--model",
                str(run),
                "--out",
                str(masks),
            ]
        )
        == 0
    )
    im = Image.open(masks / "1021.png")
    assert im.mode == "L" and im.size == Image.open(data / "1021.jpg").size
    assert sorted(p.name for p in masks.iterdir()) == ["1021.png", "603.png"]

    assert (
        main(
            [
                "seg",
                "eval",
                str(data),
                "--model",
                str(run),
                "--limit",
                "2",
                "--resolution",
                "resized",
                "--protocol",
                "pooled",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "resized to 48×48" in text and "pooled" in text and "IoU" in text

    if importlib.util.find_spec("onnxruntime") and importlib.util.find_spec("onnx"):
        onnx_path = tmp_path / "m.onnx"
        assert main(["seg", "export", "--model", str(run), "--out", str(onnx_path)]) == 0
        text = capsys.readouterr().out
        diff = float(text.rsplit("=", 1)[1])
        assert diff < 1e-4
        assert main(["seg", "eval", str(data), "--model", str(onnx_path), "--limit", "2"]) == 0
        capsys.readouterr()

    assert (
        main(["seg", "bench", *common, "--size", "64", "--runs", "2", "--warmup", "1", "--stages", "1"]) == 0
    )
    text = capsys.readouterr().out
    assert "ms per 64×64 image" in text and "CPU" in text


def test_errors_are_reported(tmp_path, capsys):
    assert main(["seg", "eval", str(tmp_path), "--baseline", "background"]) == 1
    assert "no image/mask pairs" in capsys.readouterr().err
    assert main(["seg", "eval", str(tmp_path)]) == 1
    assert "exactly one" in capsys.readouterr().err
