"""The console script: `scenevggt --help` lists every subcommand module that exists, and stays light."""

from __future__ import annotations

import subprocess
import sys

from scenevggt.cli import COMMANDS
from scenevggt.cli_support import module_exists


def test_help_lists_the_subcommands_present():
    result = subprocess.run([sys.executable, "-m", "scenevggt", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    present = [name for name in COMMANDS if module_exists(f"scenevggt.commands.{name}")]
    assert {"convert", "info"} <= set(present)
    listed = {line.split()[0] for line in result.stdout.splitlines() if line.startswith("    ") and line.split()}
    assert set(present) <= listed, result.stdout
    absent = [name for name in COMMANDS if name not in present]
    assert not (set(absent) & listed)


def test_convert_help_lists_the_formats_present():
    result = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    assert "tum" in result.stdout and "7scenes" in result.stdout
    tum = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "tum", "--help"], capture_output=True,
                         text=True)
    for flag in ("--max-dt", "--drop-unpaired", "--camera", "--no-verify", "--force", "--compression"):
        assert flag in tum.stdout
