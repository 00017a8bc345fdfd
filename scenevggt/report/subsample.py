"""Even subsampling, so a big run gives a page that stays small and quick; the page says what was kept."""

from __future__ import annotations

import numpy as np

MAX_POSES = 2000  # per trajectory line
# Map points cost the browser most (WebGL, software-rendered where there is no GPU): the top view is in the
# page's first view, so it gets fewer; the 3-D view is drawn only when scrolled to. 30 000 in each took 4.6-4.9 s
# to draw the page in headless Chromium here; see benchmarks/report_speed.py.
MAX_MAP_POINTS_TOP = 10_000  # in the top view (of a run, and of a diff)
MAX_MAP_POINTS_3D = 15_000  # in the 3-D view
MAX_ERROR_SAMPLES = 3000  # per error curve
MAX_BLOCKS = 2000  # diagnostics bars


def even_indices(n: int, limit: int) -> np.ndarray:
    """At most `limit` indices spread evenly over range(n), first and last included (deterministic)."""
    if n <= limit:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, limit)).astype(np.int64))


def kept_note(what: str, kept: int, total: int) -> str | None:
    """'2000 of 10000 poses' when something was dropped, else None."""
    return None if kept >= total else f"{kept} of {total} {what} (evenly spaced)"
