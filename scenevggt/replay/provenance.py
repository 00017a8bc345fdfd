"""What makes an output reproducible: code version, input digest, weights digest, effective config."""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
from pathlib import Path
from typing import Any

from scenevggt import __version__

_CHUNK = 4 * 1024 * 1024


def file_sha256(path: str | os.PathLike) -> str:
    """Streaming digest (bounded memory for multi-GB recordings)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while True:
            block = f.read(_CHUNK)
            if not block:
                break
            h.update(block)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The checkout's commit when the package runs from a git work tree, else 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and len(commit) == 40 else "unknown"


def code_version() -> str:
    commit = git_commit()
    return f"{__version__}+g{commit[:12]}" if commit != "unknown" else f"{__version__}+unknown"


def weights_digest(pipeline: Any) -> str:
    """Pipelines that load weights expose `weights_digest` (sha256 hex); others have none."""
    digest = getattr(pipeline, "weights_digest", None)
    if callable(digest):
        digest = digest()
    return str(digest) if digest else "none"


def pipeline_name(pipeline: Any) -> str:
    cls = type(pipeline)
    return f"{cls.__module__}:{cls.__qualname__}"
