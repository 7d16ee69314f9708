"""Progress bars of long work (tqdm), on stderr and only on a terminal unless asked for."""

from __future__ import annotations

from typing import Any


def bar(desc: str, *, total: int | None = None, enabled: bool | None = None, unit: str = "frame") -> Any:
    """A tqdm bar on stderr. ``enabled``: True / False as asked, None = only when stderr is a
    terminal (so that logs and pipes stay clean). The bar is cleared when closed."""
    from tqdm import tqdm

    return tqdm(
        desc=desc, total=total, unit=unit, disable=None if enabled is None else not enabled, leave=False
    )
