"""The writer thread keeps order (same bytes as writing directly) and surfaces a failed write to the caller."""

from __future__ import annotations

import pytest

from converters.writer_thread import WriterThread
from data_schemas import topics as TOP
from data_schemas.messages import compressed_image
from data_schemas.writer import McapWriter, serialized


def _write(path, threaded: bool) -> bytes:
    with McapWriter(path, {"source_format": "test"}) as writer:
        messages = [(TOP.COLOR_IMAGE, compressed_image(t, TOP.CAMERA_FRAME, bytes([t % 251]) * 70_000, "png"), t)
                    for t in range(1, 60)]
        if threaded:
            with WriterThread(writer, depth=4) as out:
                for topic, msg, t in messages:
                    out.write(topic, serialized(msg) if t % 2 else msg, t)
        else:
            for topic, msg, t in messages:
                writer.write(topic, msg, t)
    return path.read_bytes()


def test_same_bytes_as_writing_directly(tmp_path, assert_valid_mcap):
    threaded = _write(tmp_path / "a.mcap", True)
    assert threaded == _write(tmp_path / "b.mcap", False)
    assert_valid_mcap(tmp_path / "a.mcap")


def test_a_failed_write_reaches_the_caller_and_nothing_is_written(tmp_path):
    target = tmp_path / "o.mcap"
    with pytest.raises(ValueError, match="negative log time"):
        with McapWriter(target, {"source_format": "test"}) as writer:
            with WriterThread(writer) as out:
                out.write(TOP.COLOR_IMAGE, compressed_image(1, TOP.CAMERA_FRAME, b"x", "png"), 1)
                out.write(TOP.COLOR_IMAGE, compressed_image(2, TOP.CAMERA_FRAME, b"x", "png"), -5)
                for t in range(3, 200):  # keeps writing until the error surfaces (or close raises it)
                    out.write(TOP.COLOR_IMAGE, compressed_image(t, TOP.CAMERA_FRAME, b"x", "png"), t)
    assert not target.exists()
    assert not list(tmp_path.iterdir())
