"""EBLCNet learns for real: over-fitting real GDD pairs; checkpoints, resume and the Segmenter."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchvision")
pytest.importorskip("PIL")

import glassrs  # noqa: E402
from glassrs.seg import Segmenter  # noqa: E402
from glassrs.seg import metrics as M  # noqa: E402
from glassrs.seg.data import SegFolder, find_pairs, read_image, read_mask  # noqa: E402
from glassrs.seg.train import ModelConfig, TrainConfig, load_checkpoint, save_checkpoint, train  # noqa: E402

SMALL = {"backbone": "resnet18", "width": 32, "skip": 16, "output_stride": 16}


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def gdd_pairs(shared_data, n):
    return find_pairs(shared_data("gdd_train"))[:n]


def test_folder_layouts(shared_data):
    gdd = find_pairs(shared_data("gdd_glass_subset"))
    assert len(gdd) == 23 and all(p.image.suffix == ".jpg" and p.mask.suffix == ".png" for p in gdd)
    msd = find_pairs(shared_data("msd_mirrornet"))  # flat: NAME.jpg beside NAME.png
    assert len(msd) == 10 and {p.image.parent for p in msd} == {p.mask.parent for p in msd}
    m = read_mask(msd[0].mask)
    assert m.dtype == bool and m.shape == read_image(msd[0].image).shape[:2] and 0 < m.mean() < 1


def test_folder_errors(tmp_path):
    with pytest.raises(glassrs.SourceError, match="no such folder"):
        find_pairs(tmp_path / "absent")
    (tmp_path / "a.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    with pytest.raises(glassrs.SourceError, match="no image/mask pairs"):
        find_pairs(tmp_path)
    (tmp_path / "a.png").write_bytes(b"junk")
    ds = SegFolder(find_pairs(tmp_path), 32)
    with pytest.raises(glassrs.FormatError, match="not a readable image"):
        ds[0]


def test_overfits_real_gdd_pairs(shared_data, tmp_path):
    """Four real GDD pairs at 128 px: the loss falls by more than 80 % and the training IoU passes 0.9."""
    pairs = gdd_pairs(shared_data, 4)
    cfg = TrainConfig(
        model=ModelConfig(stages=1, input_size=128, **SMALL),
        iterations=40,
        batch=4,
        lr=0.02,
        flip=False,
        blur=False,
        cache=True,
        checkpoint_every=0,
    )
    model, res = train(pairs, cfg, tmp_path / "run", progress=None)
    first, last = np.mean(res.losses[:3]), np.mean(res.losses[-3:])
    assert last < 0.2 * first, (first, last)
    ds = SegFolder(pairs, 128, train=False)
    ev = M.SegmentationEvaluator()
    with torch.no_grad():
        for i in range(len(ds)):
            x, m = ds[i]
            ev.update(model.probability(x[None])[0].numpy(), m.numpy() > 0.5)
    assert ev.scores("pooled").iou > 0.9 and ev.scores("mean").iou > 0.9
    # the checkpoint through Segmenter, at the images' own resolution
    seg = Segmenter.load(tmp_path / "run")
    assert seg.size == 128
    ev2 = M.SegmentationEvaluator()
    for p in pairs[:2]:
        rgb = read_image(p.image)
        prob = seg.predict(rgb)
        assert prob.dtype == np.float32 and prob.shape == rgb.shape[:2]
        ev2.update(prob, read_mask(p.mask))
    assert ev2.scores("pooled").iou > 0.85


def _tiny_cfg(iterations, **kw):
    return TrainConfig(
        model=ModelConfig(stages=2, input_size=48, **SMALL), iterations=iterations, batch=2, **kw
    )


def test_resume_continues_the_same_run(shared_data, tmp_path):
    pairs = gdd_pairs(shared_data, 2)
    straight, _ = train(pairs, _tiny_cfg(4, checkpoint_every=0), tmp_path / "a", progress=None)
    # Ctrl-C after two iterations leaves a checkpoint of them
    with pytest.raises(KeyboardInterrupt):
        train(
            pairs, _tiny_cfg(4, checkpoint_every=0), tmp_path / "b", progress=None, on_iteration=_stop_at(2)
        )
    assert json.loads((tmp_path / "b" / "config.json").read_text())["iteration"] == 2
    resumed, res = train(pairs, _tiny_cfg(4), tmp_path / "b", resume=True, progress=None)
    assert res.iterations == 4 and len(res.losses) == 2
    for (k, a), b in zip(straight.state_dict().items(), resumed.state_dict().values(), strict=True):
        assert torch.allclose(a.float(), b.float(), atol=1e-5), k
    with pytest.raises(glassrs.InputError, match="already has 4"):
        train(pairs, _tiny_cfg(4), tmp_path / "b", resume=True, progress=None)


def test_loader_workers_augment_as_the_main_process(shared_data):
    pairs = gdd_pairs(shared_data, 3)
    a, ra = train(pairs, _tiny_cfg(3, checkpoint_every=0), None, progress=None)
    b, rb = train(pairs, _tiny_cfg(3, checkpoint_every=0, workers=2), None, progress=None)
    assert ra.losses == rb.losses
    for (k, x), y in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert torch.equal(x, y), k


def _stop_at(n):
    def cb(it, loss, parts):
        if it == n:
            raise KeyboardInterrupt

    return cb


def test_progress_line_has_loss_and_speed(shared_data):
    import io

    buf = io.StringIO()
    train(gdd_pairs(shared_data, 2), _tiny_cfg(10), None, progress=buf)
    lines = buf.getvalue().strip().splitlines()
    assert lines and "loss" in lines[-1] and "img/s" in lines[-1] and "10/10" in lines[-1]


def test_checkpoint_errors(tmp_path):
    from glassrs.seg.models import EBLCNet

    cfg = ModelConfig(stages=1, input_size=32, **SMALL)
    m = EBLCNet(cfg.backbone, 1, width=32, skip=16, output_stride=16)
    save_checkpoint(m, tmp_path / "ok", cfg)
    model, got, d = load_checkpoint(tmp_path / "ok")
    assert got == cfg and not model.training
    with pytest.raises(glassrs.SourceError, match="config.json"):
        load_checkpoint(tmp_path)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.json").write_text("{nope")
    with pytest.raises(glassrs.FormatError, match="not JSON"):
        load_checkpoint(tmp_path / "bad")
    # weights of another width than the config says
    d["model"]["width"] = 48
    (tmp_path / "ok" / "config.json").write_text(json.dumps(d))
    with pytest.raises(glassrs.FormatError, match="does not match"):
        load_checkpoint(tmp_path / "ok")
    with pytest.raises(glassrs.InputError, match="uint8"):
        Segmenter(m, cfg).predict(np.zeros((40, 40, 3), np.float32))
    with pytest.raises(glassrs.InputError, match=r"\(H, W, 3\)"):
        Segmenter(m, cfg).predict(np.zeros((40, 40), np.uint8))
