"""The per-point classifier of 16-line frames (``--method confmap``): its samples carry the
simulator's truth, and its labels follow the model — a hand-made network whose answer is known
(bright returns are glass) — on the frame's own incidence angles."""

import glassrs
import numpy as np
import pytest
from glassrs import _core, sim
from glassrs.confmap import family_samples, frame_samples
from glassrs.detect import get
from glassrs.labels import Label

safetensors = pytest.importorskip("safetensors.numpy")


def bright_is_glass(path, above=100.0):
    """p = sigmoid(relu(intensity − above)): > 0.5 exactly where the intensity exceeds ``above``."""
    eye = np.eye(3, dtype=np.float32)
    safetensors.save_file(
        {
            "fc1.weight": eye,
            "fc1.bias": np.zeros(3, np.float32),
            "fc2.weight": eye,
            "fc2.bias": np.zeros(3, np.float32),
            "fc3.weight": np.array([[0, 0, 0], [1, 0, 0]], np.float32),
            "fc3.bias": np.zeros(2, np.float32),
            "input_mean": np.array([above, 0, 0], np.float32),
            "input_scale": np.ones(3, np.float32),
        },
        str(path),
    )
    return str(path)


@pytest.fixture(scope="module")
def walk():
    frames, truth = sim.family("curtain_wall", 3).simulate("VLP-16", frames=4)
    return frames, truth


def test_samples_carry_the_truth(walk):
    frames, truth = walk
    s = frame_samples(frames, list(truth.labels))
    inc = [np.asarray(_core.frame_incidence(f, 0.5)) for f in frames]
    have = [
        np.isfinite(f.range) & np.isfinite(i) & (lab != Label.NONE)
        for f, i, lab in zip(frames, inc, truth.labels, strict=True)
    ]
    assert len(s["label"]) == sum(int(h.sum()) for h in have)
    want_glass = sum(int(((lab == Label.GLASS) & h).sum()) for lab, h in zip(truth.labels, have, strict=True))
    assert int(s["label"].sum()) == want_glass > 0
    assert set(np.unique(s["label"])) <= {0, 1}
    assert np.all((s["incidence_deg"] >= 0) & (s["incidence_deg"] <= 90))
    both = family_samples(["curtain_wall"], [3], frames=4)
    assert len(both["label"]) == len(s["label"])  # the packet path keeps every return


def test_labels_follow_the_model(walk, tmp_path):
    frames, _ = walk
    det = get("confmap", model=bright_is_glass(tmp_path / "m.safetensors"))
    f = frames[2]
    d = det.detect(f)
    inc = np.asarray(_core.frame_incidence(f, 0.5))
    bright = np.isfinite(f.range) & np.isfinite(inc) & (np.asarray(f.intensity) > 100.0)
    np.testing.assert_array_equal(d.labels == Label.GLASS, bright)
    assert bright.any() and not d.reconstructed.any()
    np.testing.assert_array_equal(d.range_m, f.range)
    with pytest.raises(glassrs.InputError, match="confmap model"):
        get("confmap")
