"""A clone without the shared fixtures skips the real-data tests (saying where they come from); CI fails them."""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import REPO_ROOT

ONE_FIXTURE_TEST = "tests/test_model_checkpoint.py::test_default_config_matches_published_state_dict"


def _run(tmp_path, **env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k != "SCENEVGGT_REQUIRE_FIXTURES"}
    environ.update(env, SCENEVGGT_SHARED=str(tmp_path / "no-shared-here"))
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:xdist", "-p", "no:cacheprovider",
                           ONE_FIXTURE_TEST], cwd=REPO_ROOT, env=environ, capture_output=True, text=True)


def test_missing_fixtures_skip_with_a_reason_naming_their_source(tmp_path):
    result = _run(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 skipped" in result.stdout
    assert "../shared" in result.stdout and "SCENEVGGT_SHARED" in result.stdout


def test_ci_variable_turns_the_skip_into_a_failure(tmp_path):
    result = _run(tmp_path, SCENEVGGT_REQUIRE_FIXTURES="1")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "1 failed" in result.stdout and "SCENEVGGT_REQUIRE_FIXTURES" in result.stdout
