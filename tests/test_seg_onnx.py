"""ONNX export of EBLCNet matches torch to 1e-4 on onnxruntime, at the training size and at others."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchvision")
pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

import glassrs  # noqa: E402
from glassrs.seg import OnnxSegmenter, Segmenter  # noqa: E402
from glassrs.seg.data import find_pairs, read_image  # noqa: E402
from glassrs.seg.models import EBLCNet  # noqa: E402
from glassrs.seg.onnx import export  # noqa: E402
from glassrs.seg.train import ModelConfig, save_checkpoint  # noqa: E402


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    cfg = ModelConfig(backbone="resnet18", stages=2, width=32, skip=16, output_stride=16, input_size=96)
    m = EBLCNet(cfg.backbone, cfg.stages, width=cfg.width, skip=cfg.skip, output_stride=cfg.output_stride)
    # a few training-mode passes give the batch norms non-trivial running statistics
    m.train()
    with torch.no_grad():
        for _ in range(3):
            m(torch.rand(2, 3, 64, 64))
    d = tmp_path_factory.mktemp("ckpt")
    save_checkpoint(m.eval(), d, cfg)
    return d


@pytest.fixture(scope="module")
def exported(checkpoint):
    return export(checkpoint, checkpoint / "m.onnx")


def test_export_matches_torch(checkpoint, exported):
    # export() itself runs onnxruntime against torch at 96×96 and at 97×131
    assert exported["max_abs_diff"] < 1e-4 and exported["size"] == 96
    sess = OnnxSegmenter.load(exported["path"])
    assert sess.size == 96 and sess.model_config["backbone"] == "resnet18"
    seg = Segmenter.load(checkpoint)
    # a batch of two at an odd size: the graph has dynamic batch, height and width
    x = np.random.default_rng(1).random((2, 3, 75, 101), dtype=np.float32)
    with torch.inference_mode():
        ref = seg.model.probability(torch.from_numpy(x)).numpy()
    assert np.abs(sess.run(x) - ref).max() < 1e-4


def test_onnx_segmenter_predicts_like_segmenter(checkpoint, exported, shared_data):
    sess = OnnxSegmenter.load(exported["path"], threads=1)
    seg = Segmenter.load(checkpoint)
    rgb = read_image(find_pairs(shared_data("msd_mirrornet"))[0].image)
    a, b = seg.predict(rgb), sess.predict(rgb)
    assert a.shape == b.shape == rgb.shape[:2] and b.dtype == np.float32
    assert np.abs(a - b).max() < 1e-4


def test_onnx_errors(tmp_path):
    with pytest.raises(glassrs.SourceError, match="no such file"):
        OnnxSegmenter.load(tmp_path / "absent.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"junk")
    with pytest.raises(glassrs.FormatError, match="not a loadable ONNX"):
        OnnxSegmenter.load(tmp_path / "junk.onnx")
