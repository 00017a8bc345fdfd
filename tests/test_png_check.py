"""The fast PNG proof (`converters.png_check`) never accepts what a real decode rejects, and catches damage."""

from __future__ import annotations

import shutil
import struct
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from converters.png_check import png_chunks_ok, png_pixels_decode
from scenevggt.cli import main


def _png(array: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", array)
    assert ok
    return buf.tobytes()


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def _handmade(width: int, height: int, rows: bytes, *, colour: int = 2) -> bytes:
    """A PNG with exactly the given filtered scanlines (valid CRCs), to damage what the CRCs cannot see."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, colour, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(rows))
            + _chunk(b"IEND", b""))


def _decodes(data: bytes):
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)


@pytest.fixture(scope="module")
def rgb() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.integers(0, 256, (37, 53, 3), dtype=np.uint8)


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_accepts_what_opencv_decodes_with_the_header_size(rgb, channels):
    img = rgb[..., 0] if channels == 1 else (rgb if channels == 3 else np.dstack([rgb, rgb[..., :1]]))
    data = _png(img)
    assert png_pixels_decode(data) == (53, 37)
    assert np.array_equal(_decodes(data), img)


def test_handmade_file_with_every_filter_type_is_accepted():
    rows = b"".join(bytes([f]) + bytes(range(f, f + 6)) for f in range(5))  # width 2 RGB, filters 0..4
    data = _handmade(2, 5, rows)
    assert png_pixels_decode(data) == (2, 5)
    assert _decodes(data).shape == (5, 2, 3)


def test_unsure_about_a_bad_filter_type_and_opencv_agrees():
    rows = bytes([0]) + bytes(6) + bytes([7]) + bytes(6)  # second row: filter 7 does not exist
    data = _handmade(2, 2, rows)
    assert png_chunks_ok(data) is not None  # CRCs are fine
    assert png_pixels_decode(data) is None
    assert _decodes(data) is None


def test_unsure_about_too_little_image_data(rgb):
    rows = bytes([0]) + bytes(6)  # one row where the header says two
    assert png_pixels_decode(_handmade(2, 2, rows)) is None


@pytest.mark.parametrize("where", ["truncated", "idat_byte", "crc_byte", "no_iend"])
def test_damage_is_never_accepted(rgb, where):
    data = bytearray(_png(rgb))
    if where == "truncated":
        data = data[: len(data) * 2 // 3]
    elif where == "idat_byte":
        data[len(data) // 2] ^= 0x40
    elif where == "crc_byte":
        data[-13] ^= 0x01  # last byte of the final IDAT's CRC (IEND is the last 12 bytes)
    else:
        data = data[:-12]
    assert png_pixels_decode(bytes(data)) is None


def test_deflate_damage_behind_valid_crcs_is_caught(rgb):
    """Flip a byte inside the zlib stream and fix the chunk CRC: only inflate / Adler-32 can notice."""
    raw = np.concatenate([np.zeros((37, 1), np.uint8), rgb.reshape(37, -1)], axis=1).tobytes()
    stream = bytearray(zlib.compress(raw))
    stream[len(stream) // 2] ^= 0x10
    ihdr = struct.pack(">IIBBBBB", 53, 37, 8, 2, 0, 0, 0)
    data = (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", bytes(stream)) + _chunk(b"IEND", b""))
    assert png_chunks_ok(data) is not None
    assert png_pixels_decode(data) is None


@pytest.mark.parametrize("kind", ["16bit", "palette", "interlaced"])
def test_unsure_about_formats_it_does_not_prove(rgb, tmp_path, kind):
    if kind == "16bit":
        data = _png(rgb.astype(np.uint16) * 257)
    elif kind == "palette":
        path = tmp_path / "p.png"
        Image.fromarray(rgb).convert("P").save(path)
        data = path.read_bytes()
    else:
        data = bytearray(_png(rgb))
        data[28] = 1  # IHDR interlace byte; fix its CRC
        data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
        data = bytes(data)
        assert png_chunks_ok(data) is not None
    assert png_pixels_decode(data) is None


def test_converter_rejects_a_colour_png_whose_filter_bytes_are_bad(tmp_path, fixtures_dir, capsys):
    seq = tmp_path / "rgbd_dataset_freiburg1_xyz"
    shutil.copytree(fixtures_dir / "tum_fr1_xyz_frames", seq)
    png = sorted((seq / "rgb").glob("*.png"))[2]
    width, height = Image.open(png).size
    rows = b"".join(bytes([9]) + bytes(width * 3) for _ in range(height))
    png.write_bytes(_handmade(width, height, rows))
    out = tmp_path / "o.mcap"
    assert main(["convert", "tum", str(seq), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{png} (rgb.txt line" in err and "corrupt or truncated PNG" in err
    assert not out.exists()
    assert main(["convert", "tum", str(seq), "-o", str(out), "--no-verify"]) == 0  # bytes passed through
