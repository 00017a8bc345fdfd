"""`scenevggt seats OUT.mcap [--at T]`: the seat answer in force at a time, worded for a person."""

from __future__ import annotations

from data_schemas import topics as T
from data_schemas.json_messages import seat_answers_message
from data_schemas.records import SeatAnswer
from data_schemas.writer import McapWriter
from scenevggt.cli import main

T0 = 1_700_000_000_000_000_000


def write_output(path, with_seats=True):
    with McapWriter(path, {"source_format": "test"}) as w:
        w.write(T.OBJECT_STATES, {"timestamp_ns": T0, "objects": []}, T0)
        if with_seats:
            w.write(T.SEATS, seat_answers_message(T0 + 1_000_000_000, [
                SeatAnswer(1, "chair", "free", (2, 0, 0), 2.3, -20.0),
                SeatAnswer(2, "chair", "occupied", (1, 0, 0), 1.2, 5.0, [7])]), T0 + 1_000_000_000)
            w.write(T.SEATS, seat_answers_message(T0 + 3_000_000_000, [
                SeatAnswer(1, "chair", "occupied", (2, 0, 0), 2.0, -15.0, [9]),
                SeatAnswer(3, "couch", "unknown", (4, 0, 0), 4.0, 150.0)]), T0 + 3_000_000_000)


def test_seats_at_a_time_and_latest(tmp_path, capsys, assert_valid_mcap):
    path = tmp_path / "out.mcap"
    write_output(path)
    assert_valid_mcap(path)
    assert main(["seats", str(path), "--at", "2.0"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == "at 1.0 s: 1 free seat of 2 known"
    assert "free chair 2.3 m ahead, 20 deg left" in text and "occupied chair 1.2 m straight ahead" in text
    assert text.index("free chair") < text.index("occupied chair")
    assert main(["seats", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("at 3.0 s: 0 free seats of 2 known")
    assert "couch 4.0 m behind, 150 deg right, not seen recently (state unknown)" in text
    assert main(["seats", str(path), "--at-ns", str(T0 + 1_500_000_000)]) == 0
    assert "at 1.0 s" in capsys.readouterr().out


def test_seats_errors(tmp_path, capsys):
    path = tmp_path / "out.mcap"
    write_output(path)
    assert main(["seats", str(path), "--at", "0.5"]) == 2
    assert "no seat answer at or before 0.5 s" in capsys.readouterr().err
    assert main(["seats", str(path), "--at", "3.0"]) == 0  # the last message's time is still inside
    assert main(["seats", str(path), "--at", "100"]) == 2
    assert "--at 100 s is past the end of the file (its data ends at 3.0 s)" in capsys.readouterr().err
    assert main(["seats", str(path), "--at-ns", str(T0 + 3_000_000_001)]) == 2
    assert "is past the end of the file" in capsys.readouterr().err
    bare = tmp_path / "bare.mcap"
    write_output(bare, with_seats=False)
    assert main(["seats", str(bare)]) == 2
    assert T.SEATS in capsys.readouterr().err
    assert main(["seats", str(tmp_path / "nope.mcap")]) == 2
