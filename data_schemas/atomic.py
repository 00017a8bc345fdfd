"""Write to a temporary file beside the target, rename into place only when complete."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputError


class AtomicOutput:
    """`path` is only ever a complete file: work goes to `tmp_path` until `commit()`."""

    def __init__(self, target: str | os.PathLike, force: bool = False,
                 work_path: str | os.PathLike | None = None) -> None:
        """`work_path`: a predictable work file instead of a hidden temporary one (recorders: a crash leaves
        it for `scenevggt recover`); `discard()` keeps it, since it may hold the only copy of the data."""
        self.target = Path(target)
        if self.target.is_dir():
            raise OutputError(f"{self.target}: is a directory, expected an output file path")
        if self.target.exists() and not force:
            raise OutputError(f"{self.target}: output already exists (use --force to overwrite)")
        parent = self.target.parent if str(self.target.parent) else Path(".")
        if not parent.is_dir():
            raise OutputError(f"{self.target}: output folder {parent} does not exist")
        self.done = False
        self.keep_on_discard = work_path is not None
        if work_path is not None:
            self.tmp_path = Path(work_path)
            if self.tmp_path.exists() and not force:
                raise OutputError(f"{self.tmp_path}: work file already exists (left by an interrupted run? "
                                  f"`scenevggt recover` it or remove it, or use --force)")
            return
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=parent)
        except OSError as exc:
            raise OutputError(f"{self.target}: cannot write output ({exc.strerror})") from None
        os.close(fd)
        self.tmp_path = Path(tmp)

    def commit(self) -> None:
        os.replace(self.tmp_path, self.target)
        self.done = True

    def discard(self) -> None:
        if not self.done and not self.keep_on_discard:
            try:
                self.tmp_path.unlink()
            except FileNotFoundError:
                pass
