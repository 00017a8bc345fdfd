"""regress: a suite of recordings replayed and diffed against golden outputs; --update rewrites them."""

from __future__ import annotations

import pytest

from replay_testkit import make_input
from scenevggt.cli import main

SUITE = """
[defaults]
pipeline = "replay_testkit:make_pipeline"
set = ["geometry.block_size=4", "threads=1"]
[defaults.tolerances]
trans_m = 1e-6

[[recording]]
name = "short"
input = "inputs/short.mcap"
golden = "golden/short.mcap"

[[recording]]
name = "every2"
input = "inputs/short.mcap"
golden = "golden/every2.mcap"
every = 2
"""


@pytest.fixture
def suite(tmp_path):
    (tmp_path / "inputs").mkdir()
    make_input(tmp_path / "inputs" / "short.mcap", frames=9)
    (tmp_path / "suite.toml").write_text(SUITE)
    return tmp_path


def test_regress_cycle(suite, capsys, assert_valid_mcap):
    assert main(["regress", str(suite)]) == 1  # no golden files yet
    out = capsys.readouterr().out
    assert "FAIL  short: no golden file" in out and "2 recordings: 0 passed, 2 regressed" in out
    assert main(["regress", str(suite), "--update"]) == 0
    assert "NEW   short" in capsys.readouterr().out
    assert_valid_mcap(suite / "golden" / "short.mcap")
    assert main(["regress", str(suite)]) == 0
    out = capsys.readouterr().out
    assert "PASS  short:" in out and "PASS  every2:" in out and "2 recordings: 2 passed, 0 regressed" in out
    # an (unintended) pipeline change: poses 5 cm off
    text = (suite / "suite.toml").read_text().replace("replay_testkit:make_pipeline",
                                                      "replay_testkit:make_pipeline_shifted")
    (suite / "suite.toml").write_text(text)
    assert main(["regress", str(suite), "--only", "short"]) == 1
    out = capsys.readouterr().out
    assert "FAIL  short: 9 frames: translation max 0.05 m" in out and "1 recordings: 0 passed, 1 regressed" in out
    # intended: --update shows what moved and rewrites the golden files; afterwards the suite passes
    assert main(["regress", str(suite), "--update"]) == 0
    out = capsys.readouterr().out
    assert "UPDATED short:" in out and "poses /scenevggt/pose/raw: 9 frames: translation max 0.05 m" in out
    assert main(["regress", str(suite)]) == 0


def test_tolerances_from_the_suite_apply(suite, capsys):
    assert main(["regress", str(suite), "--update"]) == 0
    text = (suite / "suite.toml").read_text().replace("replay_testkit:make_pipeline",
                                                      "replay_testkit:make_pipeline_shifted")
    text = text.replace("trans_m = 1e-6", "trans_m = 0.06\npoints = 1.0\ninstance_pixels = 1.0")
    (suite / "suite.toml").write_text(text)
    assert main(["regress", str(suite)]) == 0


@pytest.mark.parametrize("text,message", [
    ("[[recording]]\nname='x'\ngolden='g.mcap'\n", "exactly one of input"),
    ("[[recording]]\nname='x'\ninput='i.mcap'\ngolden='g.mcap'\ncolour=1\n", "unknown key(s) colour"),
    ("[defaults.tolerances]\ntrans=1\n[[recording]]\ninput='i.mcap'\ngolden='g.mcap'\n", "unknown tolerance 'trans'"),
    ("", "no [[recording]] entries"),
])
def test_bad_suites_are_user_errors(tmp_path, capsys, text, message):
    (tmp_path / "suite.toml").write_text(text)
    assert main(["regress", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
