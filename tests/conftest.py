"""Shared test fixtures: where the real data lives, and thread limits for the 2-core CI machine.

The real-data fixtures (TUM, 7-Scenes, reference key lists) are not in the repository: they live in the
project's shared folder, `../shared` next to the checkout (or $SCENEVGGT_SHARED). A plain clone lacks it,
so tests that need it skip and say why; CI sets SCENEVGGT_REQUIRE_FIXTURES=1, which turns those skips
into failures, so a missing fixture can never pass there unnoticed.
"""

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
REQUIRE_FIXTURES_VAR = "SCENEVGGT_REQUIRE_FIXTURES"


def fixtures_required() -> bool:
    """True in CI (`.ci/run`): a missing shared fixture is a failure there, not a skip."""
    return os.environ.get(REQUIRE_FIXTURES_VAR, "") not in ("", "0")


def require_shared(path: Path, what: str) -> Path:
    """`path` (inside the shared folder) if it exists; otherwise skip, or fail when fixtures are required."""
    if path.exists():
        return path
    skip_or_fail(f"{what} not found at {path}: the real-data fixtures are not in the repository, they come from "
                 f"the project's shared folder (../shared next to the checkout, or set SCENEVGGT_SHARED); "
                 f"see README, 'Run the tests'")


def skip_or_fail(reason: str) -> None:
    """A missing test prerequisite skips on a user's clone and fails in CI, where everything must be there."""
    if fixtures_required():
        pytest.fail(f"{reason} [{REQUIRE_FIXTURES_VAR} is set, so this is a failure]", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return require_shared(FIXTURES, "real-data fixtures")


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
