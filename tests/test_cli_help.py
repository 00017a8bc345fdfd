"""What a newcomer meets first: --help lists the choices and defaults; the replay says when semantics are off."""

from __future__ import annotations

import pytest

from replay_testkit import make_input
from scenevggt.cli import build_parser, main


def _help(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    return " ".join(capsys.readouterr().out.split())  # unwrap argparse's line breaks


@pytest.mark.parametrize("command", ["replay", "live", "regress"])
def test_backend_and_segmenter_list_their_choices(capsys, command):
    text = _help(capsys, command)
    if "--backend" in text:
        assert "--backend {rgbd,vggt}" in text
        assert "--segmenter {none,recorded,yolo}" in text


def test_bad_backend_is_refused_by_argparse(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["replay", "in.mcap", "-o", str(tmp_path / "o.mcap"), "--backend", "vgg"])
    assert exc.value.code == 2 and "invalid choice: 'vgg' (choose from" in capsys.readouterr().err


def test_every_compression_option_says_its_default():
    parser = build_parser()
    seen = 0
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:
            if getattr(action, "choices", None) and isinstance(action.choices, dict):
                stack.extend(action.choices.values())  # subcommands
            elif "--compression" in action.option_strings:
                seen += 1
                assert action.help and "default lz4" in action.help, p.prog
    assert seen >= 6  # convert (x5 formats), record, recover, replay, segment, synth


def test_replay_without_a_segmenter_says_so_once(tmp_path, capsys):
    rec = make_input(tmp_path / "in.mcap", frames=4)  # no instance masks
    assert main(["replay", str(rec), "-o", str(tmp_path / "o.mcap"), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert err.count("segmenter none") == 1 and "no objects, change events or seat answers" in err
    assert "the input has no instance masks: use --segmenter yolo" in err

    scene = tmp_path / "scene.mcap"  # the synthetic scene records its masks
    assert main(["synth", "-o", str(scene), "--frames", "6", "--width", "64", "--height", "48"]) == 0
    capsys.readouterr()
    assert main(["replay", str(scene), "-o", str(tmp_path / "p.mcap"), "--no-progress"]) == 0
    assert "the input has recorded instance masks: add --segmenter recorded" in capsys.readouterr().err
    assert main(["replay", str(scene), "-o", str(tmp_path / "q.mcap"), "--no-progress",
                 "--segmenter", "recorded"]) == 0
    assert "segmenter none" not in capsys.readouterr().err
