"""The console script: `scenevggt --help` lists every subcommand, and `convert --help` every format."""

from __future__ import annotations

import subprocess
import sys

from scenevggt.cli import COMMANDS
from scenevggt.commands.convert import FORMATS


def _listed(help_text: str) -> set[str]:
    return {line.split()[0] for line in help_text.splitlines() if line.startswith("    ") and line.split()}


def test_help_lists_every_subcommand():
    result = subprocess.run([sys.executable, "-m", "scenevggt", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    assert set(COMMANDS) <= _listed(result.stdout), result.stdout


def test_convert_help_lists_the_formats_present():
    result = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    assert set(FORMATS) <= _listed(result.stdout), result.stdout
    tum = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "tum", "--help"], capture_output=True,
                         text=True)
    for flag in ("--max-dt", "--drop-unpaired", "--camera", "--no-verify", "--force", "--compression"):
        assert flag in tum.stdout
