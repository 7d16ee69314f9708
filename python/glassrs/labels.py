"""The per-point label taxonomy shared by the simulator, the detectors and the maps."""

from __future__ import annotations

from enum import IntEnum


class Label(IntEnum):
    """What a beam met. Label arrays are ``uint8`` holding these ids."""

    NONE = 0  #: no return
    OPAQUE = 1  #: ordinary surface, the beam never met glass
    GLASS = 2  #: return from the glass surface itself
    BEHIND_GLASS = 3  #: the beam passed through glass and returned from behind it
    REFLECTION = 4  #: ghost point mirrored by glass


class ReturnType(IntEnum):
    """Per-point return type codes of :attr:`glassrs.Frame.return_type`."""

    UNKNOWN = 0
    STRONGEST = 1
    LAST = 2
    STRONGEST_AND_LAST = 3
    SECOND_STRONGEST = 4


__all__ = ["Label", "ReturnType"]
