"""Shared test fixtures: where the real data lives, and thread limits for the 2-core CI machine."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
import torch

os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SCENEVGGT_SHARED", REPO_ROOT.parent / "shared"))
FIXTURES = SHARED / "fixtures"


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    if not FIXTURES.is_dir():
        pytest.fail(f"real-data fixtures not found at {FIXTURES} (set SCENEVGGT_SHARED)")
    return FIXTURES


def pymcap_doctor(path: Path) -> subprocess.CompletedProcess:
    """Run the independent MCAP implementation's checks on a file we wrote."""
    exe = shutil.which("pymcap-cli")
    assert exe, "pymcap-cli is part of the dev extra"
    env = dict(os.environ, COLUMNS="200")  # rich wraps its report to the terminal width
    return subprocess.run([exe, "doctor", str(path)], capture_output=True, text=True, env=env)


@pytest.fixture
def assert_valid_mcap():
    def check(path: Path) -> None:
        result = pymcap_doctor(path)
        assert result.returncode == 0, f"pymcap-cli doctor failed on {path}:\n{result.stdout}\n{result.stderr}"

    return check

torch.set_num_threads(1)  # two test workers share the CI machine's two cores


def pytest_terminal_summary(terminalreporter):
    """List the files tests kept for people to look at (`record_property("artifact", path)`), also under xdist."""
    paths = [value for report in terminalreporter.stats.get("passed", []) + terminalreporter.stats.get("failed", [])
             for name, value in getattr(report, "user_properties", []) if name == "artifact"]
    for path in dict.fromkeys(paths):
        terminalreporter.write_line(f"artifact: {path}")
