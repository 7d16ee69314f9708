"""Segmentation metrics (numpy only) on the hand-computed fixture and on empty-mask cases.

Fixture: a 10×10 truth with the top-left 5×5 set; a prediction of 0.8 on the top-left 5×7 block and
0.2 elsewhere. By hand: TP 25, FP 10, FN 0, TN 65 → IoU 25/35, pixel accuracy 0.90, recall 1,
BER 100·(1 − ½(1 + 65/75)) = 6.6667; MAE 10/100 on the normalised map (26/100 raw); max-F at
P = 25/35, R = 1: 1.3·P / (0.3·P + 1) = 13/17 = 0.7647059 (the reference table prints 0.764707).
"""

import math

import glassrs
import numpy as np
import pytest
from glassrs.seg import metrics as M


def fixture():
    gt = np.zeros((10, 10), bool)
    gt[:5, :5] = True
    pred = np.full((10, 10), 0.2)
    pred[:5, :7] = 0.8
    return pred, gt


def test_fixture_values():
    pred, gt = fixture()
    assert M.confusion(pred, gt) == (25, 10, 0, 65)
    assert M.iou(pred, gt) == pytest.approx(0.714286, abs=1e-6)
    assert M.pixel_accuracy(pred, gt) == pytest.approx(0.90, abs=1e-12)
    assert M.recall(pred, gt) == pytest.approx(1.0, abs=1e-12)
    assert M.ber(pred, gt) == pytest.approx(6.6667, abs=1e-4)
    assert M.mae(pred, gt) == pytest.approx(0.10, abs=1e-12)
    assert M.mae(pred, gt, normalised=False) == pytest.approx(0.26, abs=1e-12)
    assert M.max_f(pred, gt) == pytest.approx(13 / 17, abs=1e-12)
    assert M.max_f(pred, gt) == pytest.approx(0.764707, abs=2e-6)


@pytest.mark.parametrize("protocol", ["mean", "pooled"])
def test_fixture_both_protocols(protocol):
    pred, gt = fixture()
    # two copies, one as a uint8 probability PNG would hold it and a 0/255 mask
    s = M.evaluate([pred, np.round(pred * 255).astype(np.uint8)], [gt, gt.astype(np.uint8) * 255], protocol)
    assert s.protocol == protocol and s.images == 2
    assert s.iou == pytest.approx(0.714286, abs=1e-6)
    assert s.pixel_accuracy == pytest.approx(0.90)
    assert s.recall == pytest.approx(1.0)
    assert s.ber == pytest.approx(6.6667, abs=1e-4)
    assert s.mae == pytest.approx(0.10)
    assert s.max_f == pytest.approx(13 / 17, abs=1e-12)


def test_protocols_differ_on_unequal_images():
    # image A: the fixture (IoU 25/35); image B: 2×2 glass, predicted 2×4 → IoU 4/8
    pred_a, gt_a = fixture()
    gt_b = np.zeros((10, 10), bool)
    gt_b[:2, :2] = True
    pred_b = np.zeros((10, 10))
    pred_b[:2, :4] = 1.0
    mean = M.evaluate([pred_a, pred_b], [gt_a, gt_b], "mean")
    pooled = M.evaluate([pred_a, pred_b], [gt_a, gt_b], "pooled")
    assert mean.iou == pytest.approx((25 / 35 + 4 / 8) / 2)
    assert pooled.iou == pytest.approx((25 + 4) / (35 + 8))
    # BER pooled: TPR 29/29, TNR (65 + 92) / (75 + 96)
    assert pooled.ber == pytest.approx(100 * (1 - 0.5 * (1 + 157 / 171)))
    assert mean.ber == pytest.approx((100 * (1 - 0.5 * (1 + 65 / 75)) + 100 * (1 - 0.5 * (1 + 92 / 96))) / 2)
    # max-F pooled at the one useful threshold: P = 29/43, R = 1
    p = 29 / 43
    assert pooled.max_f == pytest.approx(1.3 * p / (0.3 * p + 1))
    fa, fb = 1.3 * (25 / 35) / (0.3 * 25 / 35 + 1), 1.3 * 0.5 / (0.3 * 0.5 + 1)
    assert mean.max_f == pytest.approx((fa + fb) / 2)


def test_max_f_picks_the_best_of_256_thresholds():
    # a graded map: glass pixels at 0.9, background at 0.1 … 0.6; the best threshold sits above 0.6
    gt = np.zeros((4, 4), bool)
    gt[0] = True
    pred = np.array([[0.9] * 4, [0.6] * 4, [0.3] * 4, [0.1] * 4])
    assert M.max_f(pred, gt) == pytest.approx(1.0)
    # threshold 0 counts every pixel: P = 1/4 at the floor
    assert M.max_f(np.full((4, 4), 0.0), gt) == pytest.approx(1.3 * 0.25 / (0.3 * 0.25 + 1))


def test_empty_truth_and_prediction():
    empty = np.zeros((6, 6), bool)
    zero = np.zeros((6, 6))
    assert M.iou(zero, empty) == 1.0
    assert math.isnan(M.recall(zero, empty))
    assert math.isnan(M.max_f(zero, empty))
    assert M.ber(zero, empty) == 0.0  # only background, all right
    assert M.pixel_accuracy(zero, empty) == 1.0
    assert M.mae(zero, empty) == 0.0


def test_empty_truth_with_false_positives():
    empty = np.zeros((4, 5), bool)
    pred = np.zeros((4, 5))
    pred[0, :2] = 0.9
    assert M.iou(pred, empty) == 0.0
    assert M.ber(pred, empty) == pytest.approx(100 * 2 / 20)
    assert M.mae(pred, empty) == pytest.approx(2 / 20)


def test_missed_glass_everywhere():
    gt = np.ones((3, 3), bool)
    pred = np.zeros((3, 3))
    assert M.iou(pred, gt) == 0.0 and M.recall(pred, gt) == 0.0
    assert M.ber(pred, gt) == 100.0
    # a constant map is not stretched: MAE of an all-zero map is the glass share
    assert M.mae(pred, gt) == 1.0
    assert M.max_f(pred, gt) == pytest.approx(1.0)  # threshold 0 takes every pixel: P = R = 1


def test_mean_skips_undefined_images():
    pred, gt = fixture()
    ev = M.SegmentationEvaluator()
    ev.update(pred, gt)
    ev.update(np.zeros((10, 10)), np.zeros((10, 10), bool))
    s = ev.scores("mean")
    assert s.counted["recall"] == 1 and s.counted["iou"] == 2 and s.counted["max_f"] == 1
    assert s.recall == 1.0
    assert s.iou == pytest.approx((25 / 35 + 1.0) / 2)
    assert s.max_f == pytest.approx(13 / 17, abs=1e-12)
    assert len(ev.per_image()) == 2


def test_bad_input_is_an_input_error():
    pred, gt = fixture()
    with pytest.raises(glassrs.InputError, match="shape"):
        M.iou(pred, gt[:5])
    with pytest.raises(glassrs.InputError, match=r"\[0, 1\]"):
        M.iou(pred * 2, gt)
    with pytest.raises(glassrs.InputError, match="NaN"):
        M.iou(np.full((10, 10), np.nan), gt)
    with pytest.raises(glassrs.InputError, match="protocol"):
        M.evaluate([pred], [gt], "median")
    with pytest.raises(glassrs.InputError, match="as many"):
        M.evaluate([pred, pred], [gt])
    with pytest.raises(glassrs.InputError, match="no image"):
        M.SegmentationEvaluator().scores()
    with pytest.raises(glassrs.InputError, match=r"\(H, W\)"):
        M.iou(pred[None], gt[None])


def test_metrics_import_without_torch():
    import subprocess
    import sys

    code = "import sys; sys.modules['torch'] = None; import glassrs.seg, glassrs.seg.metrics; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
