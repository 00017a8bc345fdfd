"""Write to a temporary file beside the target, rename into place only when complete."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable

from .errors import OutputError


class AtomicOutput:
    """`path` is only ever a complete file: work goes to `tmp_path` until `commit()`."""

    def __init__(self, target: str | os.PathLike, force: bool = False,
                 work_path: str | os.PathLike | None = None, inputs: Iterable[str | os.PathLike] = ()) -> None:
        """`work_path`: a predictable work file instead of a hidden temporary one (recorders: a crash leaves
        it for `scenevggt recover`); `discard()` keeps it, since it may hold the only copy of the data.
        `inputs`: the files this output is made from; a target that is one of them (same path, a symlink or a
        hard link to it) is refused whatever `force` says, since the rename would destroy the input."""
        self.target = Path(target)
        if self.target.is_dir():
            raise OutputError(f"{self.target}: is a directory, expected an output file path")
        for source in inputs:
            if same_file(self.target, source):
                raise OutputError(f"{self.target}: is the input {source}; write the output to another path "
                                  f"(an input is never overwritten, even with --force)")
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
        _remove_stale_temporaries(parent, self.target.name)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{self.target.name}.{os.getpid()}.", suffix=".tmp", dir=parent)
        except OSError as exc:
            raise OutputError(f"{self.target}: cannot write output ({exc.strerror})") from None
        os.close(fd)
        self.tmp_path = Path(tmp)

    def commit(self) -> None:
        if not self.keep_on_discard:  # mkstemp creates 0600; the output gets the mode any new file would get
            os.chmod(self.tmp_path, 0o666 & ~current_umask())
        os.replace(self.tmp_path, self.target)
        self.done = True

    def discard(self) -> None:
        if not self.done and not self.keep_on_discard:
            try:
                self.tmp_path.unlink()
            except FileNotFoundError:
                pass


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when both paths exist and are one file (also through symlinks and hard links)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (other threads may be creating files)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def input_files(source: str | os.PathLike) -> list[Path]:
    """The files an output must not replace: `source` itself, or the files directly inside a source folder."""
    path = Path(source)
    if path.is_dir():
        try:
            return [p for p in path.iterdir() if p.is_file()]
        except OSError:
            return []
    return [path]


def _remove_stale_temporaries(folder: Path, name: str) -> None:
    """Temporary files for the same target left by a process that no longer runs (killed with -9, power loss).

    Their owner can never finish them, and the run starting now writes the same target again from its
    inputs, so they are removed. A recorder's `.partial` is not of this kind and is never touched here.
    """
    prefix = f".{name}."
    try:
        candidates = [p for p in folder.iterdir() if p.name.startswith(prefix) and p.name.endswith(".tmp")]
    except OSError:
        return
    for path in candidates:
        pid_text = path.name[len(prefix):].split(".", 1)[0]
        if not pid_text.isdigit() or _process_alive(int(pid_text)):
            continue
        try:
            path.unlink()
        except OSError:
            pass


def _process_alive(pid: int) -> bool:
    if pid <= 0:
        return True  # not a pid we wrote: leave the file alone
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True
