"""Point-level metrics on hand-counted cases."""

import glassrs
import numpy as np
import pytest
from glassrs.metrics import point_metrics

L = glassrs.Label


def test_counts_by_hand():
    truth = np.array(
        [[L.BEHIND_GLASS, L.BEHIND_GLASS, L.BEHIND_GLASS, L.BEHIND_GLASS, L.OPAQUE, L.OPAQUE, L.NONE]]
    )
    pred = np.array(
        [[L.BEHIND_GLASS, L.BEHIND_GLASS, L.BEHIND_GLASS, L.OPAQUE, L.OPAQUE, L.BEHIND_GLASS, L.NONE]]
    )
    rng_true = np.array([[5.0, 5.0, 5.0, 5.0, 2.0, 2.0, np.nan]])
    glass = np.array([[3.0, 3.0, 3.0, 3.0, np.nan, np.nan, np.nan]])
    corrected = np.array([[3.1, 2.9, 3.0, 5.0, 2.0, 2.0, np.nan]])
    m = point_metrics(pred, corrected, truth, rng_true, glass)
    assert (m.glass_points, m.other_points, m.corrected_points) == (4, 2, 3)
    assert m.detected == pytest.approx(3 / 4)
    assert m.rejected == pytest.approx(1 / 2)
    assert m.rmsd_m == pytest.approx(np.sqrt((0.01 + 0.01 + 0) / 3))


def test_sequences_of_frames_and_empty_groups():
    t = [np.full((2, 3), L.OPAQUE, np.uint8)] * 2
    r = [np.ones((2, 3))] * 2
    m = point_metrics(t, r, t, r, [np.full((2, 3), np.nan)] * 2)
    assert m.glass_points == 0 and np.isnan(m.detected) and m.rejected == 1.0 and np.isnan(m.rmsd_m)


def test_shape_mismatch_is_an_input_error():
    with pytest.raises(glassrs.InputError, match="shape"):
        point_metrics(
            np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 4)), np.zeros((2, 3)), np.zeros((2, 3))
        )
