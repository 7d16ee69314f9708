"""The detector interface: one label taxonomy, one registry, one result type."""

import glassrs
import numpy as np
import pytest
from glassrs import _core
from glassrs.detect import Detection, Detector, get, methods


def test_python_labels_are_the_core_labels():
    assert [(int(label), label.name) for label in glassrs.Label] == _core.label_names()


def test_registry_builds_every_method_through_the_interface(tmp_path):
    reg = methods()
    assert "ring" in reg
    f = glassrs.Frame(np.full((16, 360), 4.0), np.arange(360.0), np.arange(-15, 16, 2))
    for name, entry in reg.items():
        if name == "confmap":  # needs a trained model: one whose answer is known (bright = glass)
            pytest.importorskip("safetensors")
            from test_confmap_lidar import bright_is_glass

            det = get(name, model=bright_is_glass(tmp_path / "m.safetensors"))
        else:
            det = get(name)
        assert isinstance(det, Detector) and det.name == name
        assert entry["summary"] and isinstance(entry["defaults"], dict)
        d = det.detect(f)
        assert isinstance(d, Detection) and d.shape == (16, 360)
        # a plain wall at 4 m: every return opaque, ranges and points untouched
        assert (d.labels == glassrs.Label.OPAQUE).all()
        np.testing.assert_array_equal(d.range_m, f.range)
        np.testing.assert_allclose(np.hypot(np.hypot(d.x, d.y), d.z), 4.0, rtol=1e-6)
        det.reset()


def test_unknown_method_and_parameter_are_named():
    with pytest.raises(glassrs.InputError, match="method: expected one of"):
        get("nope")
    with pytest.raises(glassrs.InputError, match="window"):
        get("ring", window=3)
    with pytest.raises(glassrs.InputError, match="threshold_m"):
        get("ring", threshold_m=-1.0).detect(
            glassrs.Frame(np.full((16, 10), 4.0), np.arange(10.0), np.arange(-15, 16, 2))
        )
