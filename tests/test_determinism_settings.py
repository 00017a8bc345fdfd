"""apply_determinism seeds torch only where torch runs: the CPU rgbd path starts without importing it."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys
from scenevggt.config import PipelineConfig
from scenevggt.replay.determinism import apply_determinism
config = PipelineConfig.from_dict({BODY})
apply_determinism(config)
loaded = "torch" in sys.modules
seed = sys.modules["torch"].initial_seed() if loaded else None
print(loaded, seed)
"""


def _run(body: str) -> str:
    out = subprocess.run([sys.executable, "-c", SCRIPT.replace("{BODY}", body)], capture_output=True, text=True,
                         check=True)
    return out.stdout.split("\n")[-2].strip()


def test_the_rgbd_path_does_not_import_torch():
    assert _run("{}") == "False None"


def test_the_vggt_backend_gets_torch_seeded():
    assert _run("{'seed': 7, 'geometry': {'backend': 'vggt'}}") == "True 7"
