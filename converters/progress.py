"""Progress bars only where someone watches: on a terminal. In a log (stderr not a TTY) a bar's carriage
returns pile up (24 KB in one demo log), so there is none; every long command prints its own one-line
summary at the end instead (frames, seconds, frames/s). `set_progress(False)`, applied by a command that
was asked for no bars (`demo --no-progress`), turns them off everywhere in the process, e.g. the
converters' bars that take no flag of their own; nothing is switched at import or through the environment.
"""

from __future__ import annotations

import sys
from typing import Iterable, TypeVar

T = TypeVar("T")

_switch = {"enabled": True}  # the process-wide setting; changed only by set_progress


def set_progress(enabled: bool) -> bool:
    """Switch every bar of this process on or off; returns the previous setting (to restore it)."""
    previous = _switch["enabled"]
    _switch["enabled"] = bool(enabled)
    return previous


def progress_enabled() -> bool:
    return _switch["enabled"]


def bars_wanted(requested: bool = True, stream=None) -> bool:
    """True when a bar should be drawn: asked for, not switched off, and the stream is a terminal."""
    if not requested or not _switch["enabled"]:
        return False
    stream = stream if stream is not None else sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


def progress_bar(total: int | None, desc: str, unit: str = "frame", *, requested: bool = True, **kwargs):
    """A tqdm bar on stderr, disabled (draws nothing) unless `bars_wanted`."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not bars_wanted(requested),
                dynamic_ncols=True, leave=False, **kwargs)


def progress_iter(items: Iterable[T], total: int | None, desc: str, unit: str = "frame", *,
                  requested: bool = True) -> Iterable[T]:
    """`items` wrapped in a bar when `bars_wanted`, else unchanged."""
    if not bars_wanted(requested):
        return items
    from tqdm import tqdm

    return tqdm(items, total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True, leave=False)
