"""Write to a temporary file beside the target, rename into place only when complete."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import OutputError


class AtomicOutput:
    """`path` is only ever a complete file: work goes to `tmp_path` until `commit()`."""

    def __init__(self, target: str | os.PathLike, force: bool = False) -> None:
        self.target = Path(target)
        if self.target.is_dir():
            raise OutputError(f"{self.target}: is a directory, expected an output file path")
        if self.target.exists() and not force:
            raise OutputError(f"{self.target}: output already exists (use --force to overwrite)")
        parent = self.target.parent if str(self.target.parent) else Path(".")
        if not parent.is_dir():
            raise OutputError(f"{self.target}: output folder {parent} does not exist")
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=parent)
        except OSError as exc:
            raise OutputError(f"{self.target}: cannot write output ({exc.strerror})") from None
        os.close(fd)
        self.tmp_path = Path(tmp)
        self.done = False

    def commit(self) -> None:
        os.replace(self.tmp_path, self.target)
        self.done = True

    def discard(self) -> None:
        if not self.done:
            try:
                self.tmp_path.unlink()
            except FileNotFoundError:
                pass
