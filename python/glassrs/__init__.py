"""glassrs: find glass in 16-line LiDAR, laser-scanner and depth-camera data and repair the data
and the maps.

The compiled core (:mod:`glassrs._core`) holds every algorithm; this package composes it.
"""

from __future__ import annotations

from ._core import Frame, __version__
from .errors import FormatError, GlassrsError, InputError, SourceError
from .io import open
from .labels import Label, ReturnType

__all__ = [
    "Frame",
    "FormatError",
    "GlassrsError",
    "InputError",
    "Label",
    "ReturnType",
    "SourceError",
    "open",
    "__version__",
]
