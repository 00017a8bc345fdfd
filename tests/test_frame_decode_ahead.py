"""Frames decode their images on a worker thread, one frame ahead of the consumer: the same frames (every
array byte for byte) as decoding in line, the decoding really off the consumer's thread, and a decoder error
still naming the file and the message."""

from __future__ import annotations

import re
import threading
import time

import pytest

import data_schemas.frames as frames_module
from converters.synthetic.config import SynthConfig
from converters.synthetic.write_mcap import generate_synthetic_mcap
from data_schemas import topics as T
from data_schemas.errors import ContractError
from data_schemas.frames import FrameSource


def _content(path):
    out = []
    for f in FrameSource(path):
        arrays = tuple(None if a is None else (a.dtype.str, a.shape, a.tobytes())
                       for a in (f.rgb, f.depth, f.depth_confidence, f.instance_ids, f.gt_T_world_camera))
        out.append((f.index, f.timestamp_ns, f.depth_timestamp_ns, f.intrinsics, f.depth_intrinsics, arrays))
    return out


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("ahead") / "scene.mcap"
    generate_synthetic_mcap(path, SynthConfig(frames=8, width=64, height=48))
    return path


def test_decoding_ahead_gives_the_same_frames_as_decoding_in_line(scene, monkeypatch):
    ahead = _content(scene)
    monkeypatch.setattr(frames_module, "DECODE_AHEAD", 0)
    original = FrameSource._take
    monkeypatch.setattr(FrameSource, "_take", lambda self, msg, p, d, g, decoder=None: original(self, msg, p, d, g))
    in_line = _content(scene)
    assert len(ahead) == 8 and any(entry[5][1] is not None for entry in ahead)  # with depth
    assert ahead == in_line


def test_images_decode_off_the_consumers_thread_one_frame_ahead(scene, monkeypatch):
    threads, decoded = [], []
    original = frames_module.decode_color_message

    def spy(msg, where):
        threads.append(threading.current_thread())
        decoded.append(where)
        return original(msg, where)

    monkeypatch.setattr(frames_module, "decode_color_message", spy)
    source = iter(FrameSource(scene))
    next(source)
    # The second frame's colour was submitted before the first was handed out; the worker decodes it without the
    # consumer asking for another frame (it may not have started yet when next() returns: wait for it, bounded).
    deadline = time.monotonic() + 10.0
    while len(decoded) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(decoded) >= 2
    assert threads and all(t is not threading.main_thread() for t in threads)


def test_a_colour_image_that_does_not_decode_names_the_file_and_its_time(scene, monkeypatch):
    def broken(msg, where):
        raise ContractError(f"{where}: colour image does not decode (corrupt PNG/JPEG)")

    monkeypatch.setattr(frames_module, "decode_color_message", broken)
    with pytest.raises(ContractError, match=rf"^{re.escape(str(scene))}: colour at t=\d+ ns: colour image does not"):
        list(FrameSource(scene))


def test_a_decoder_error_without_the_file_name_gets_it(scene, monkeypatch):
    def broken(msg):
        raise ContractError("RawImage 64x48 32FC1: data too short")

    monkeypatch.setattr(frames_module, "decode_depth", broken)
    with pytest.raises(ContractError, match=rf"^{re.escape(str(scene))}: {T.DEPTH_IMAGE} at t=\d+ ns: RawImage"):
        list(FrameSource(scene))
