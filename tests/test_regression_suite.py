"""The project's own regression suite: the real pipeline on the synthetic sample, diffed against goldens.

Every pipeline change that moves a pose, an object state, an event, a seat answer or the map shows up
here; after an intended change, `scenevggt regress tests/regression --update` rewrites the goldens.
"""

from __future__ import annotations

from pathlib import Path

from scenevggt.config import load_config
from scenevggt.diff import diff_files
from scenevggt.replay import ReplayOptions, replay
from scenevggt.replay.regression import load_suite, run_suite

SUITE = Path(__file__).parent / "regression"


def test_suite_passes_and_would_catch_a_changed_pipeline(tmp_path):
    results = run_suite(SUITE, work_dir=tmp_path)
    assert results, "the suite lists recordings"
    for r in results:
        assert r.status == "pass", f"{r.entry.name}: {r.status}\n{r.report.to_dict() if r.report else ''}"

    entry = load_suite(SUITE)[0]
    changed = load_config(entry.config, sets=[*entry.sets, "geometry.block_size=7"])
    out = tmp_path / "changed.mcap"
    replay(tmp_path / f"{entry.name}.input.mcap", out, changed, ReplayOptions(progress=False))
    assert not diff_files(entry.golden, out, entry.tolerances).ok
    assert diff_files(entry.golden, tmp_path / f"{entry.name}.mcap", entry.tolerances).ok
