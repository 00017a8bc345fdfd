"""Pinning a batch worker's threads: every pool gets the count, and a CPU worker is not made to load torch."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO_ROOT

from scenevggt.batch.threads import threads_per_task


def _in_fresh_python(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_pinning_a_cpu_worker_does_not_import_torch():
    # Importing torch (and then its deterministic-algorithms switch) cost each worker ~5 s of start-up.
    out = _in_fresh_python("import os, sys\nfrom scenevggt.batch.threads import pin_task_threads\n"
                           "pin_task_threads(3)\nprint('torch' in sys.modules, os.environ['OMP_NUM_THREADS'])")
    assert out == "False 3"


def test_a_loaded_torch_is_told_the_count():
    out = _in_fresh_python("import torch\nfrom scenevggt.batch.threads import pin_task_threads\n"
                           "pin_task_threads(2)\nprint(torch.get_num_threads())")
    assert out == "2"


def test_each_task_gets_its_share_of_the_cores():
    assert [threads_per_task(8, p) for p in (1, 2, 3, 8, 16)] == [8, 4, 2, 1, 1]
