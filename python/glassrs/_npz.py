"""Reading ``.npz`` archives for glassrs' file readers: every array loaded at once, no pickles,
and every failure one of glassrs' errors naming the file (an unreadable file a
:class:`glassrs.SourceError`, anything wrong inside it a :class:`glassrs.FormatError`)."""

from __future__ import annotations

import builtins
import math
import os
from pathlib import Path

import numpy as np

from .errors import FormatError, SourceError


def read_npz(path: str | os.PathLike[str], what: str) -> dict[str, np.ndarray]:
    """The arrays of the archive at `path`, a `what` (for the messages), by name."""
    p = Path(path)
    try:
        fh = builtins.open(p, "rb")
    except OSError as e:
        raise SourceError(f"reading {p}: {e}") from e
    with fh:
        try:
            z = np.load(fh, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise FormatError(f"{p}: not a {what} (a single .npy array, not an .npz archive)")
            with z:
                return {k: z[k] for k in z.files}
        except FormatError:
            raise
        except Exception as e:  # a broken archive: zipfile, zlib, numpy's header parser, ...
            raise FormatError(f"{p}: not a readable {what} ({type(e).__name__}: {e})") from None


def real_array(arrays: dict[str, np.ndarray], key: str, p: Path) -> np.ndarray:
    """`arrays[key]`, which must hold real numbers (bool, integer or float)."""
    a = arrays[key]
    if a.dtype.kind not in "biuf":
        raise FormatError(f"{p}: {key}: expected real numbers, got dtype {a.dtype}")
    return a


def finite_scalar(arrays: dict[str, np.ndarray], key: str, p: Path) -> float:
    """`arrays[key]` as one finite float."""
    a = real_array(arrays, key, p)
    if a.size != 1:
        raise FormatError(f"{p}: {key}: expected one number, got shape {a.shape}")
    v = float(a.reshape(-1)[0])
    if not math.isfinite(v):
        raise FormatError(f"{p}: {key}: expected a finite number, got {v}")
    return v
