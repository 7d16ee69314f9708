"""The one error hierarchy of glassrs.

Every error glassrs raises on purpose is a :class:`GlassrsError`; each subclass also inherits the
built-in class that fits, so ``except ValueError`` and ``except OSError`` keep working.
"""

from __future__ import annotations


class GlassrsError(Exception):
    """Base class of every error raised by glassrs."""


class InputError(GlassrsError, ValueError):
    """An argument has the wrong shape, dtype, size or value; the message names it."""


class FormatError(GlassrsError, ValueError):
    """A file, packet or message does not follow its format (truncated, garbage, wrong size)."""


class SourceError(GlassrsError, OSError):
    """A file, bag, socket or topic could not be opened or read."""


__all__ = ["GlassrsError", "InputError", "FormatError", "SourceError"]
