"""Shared fixtures. Real captures live in ``../shared/data`` beside the project root (or where
``GLASSRS_DATA`` points); tests that need them skip with the reason when they are absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

try:  # hypothesis draws the same examples on every run (set GLASSRS_HYPOTHESIS_RANDOM=1 to explore)
    from hypothesis import settings

    settings.register_profile("glassrs", derandomize=not os.environ.get("GLASSRS_HYPOTHESIS_RANDOM"))
    settings.load_profile("glassrs")
except ImportError:
    pass

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("GLASSRS_DATA", ROOT.parent / "shared" / "data"))


def data_path(*parts: str) -> Path:
    """Path of a file of the shared data set; skips the calling test when it is missing."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"needs the shared data set: {p} is absent (set GLASSRS_DATA to its folder)")
    return p


@pytest.fixture
def shared_data():
    return data_path
