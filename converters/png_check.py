"""A fast proof that a PNG's pixels decode, without reconstructing them (for `verify` of passed-through colour).

Decoding a 640x480 PNG costs ~6 ms here, almost all of it zlib's inflate; colour bytes are stored unchanged,
so verification only needs to know that a decoder WOULD succeed. That holds when every chunk's CRC is right,
IHDR describes a plain 8-bit non-interlaced grey/RGB/RGBA image, the IDAT chunks are consecutive, their zlib
stream inflates (Adler-32 checked) to exactly height x (1 + row bytes), every row's filter type is 0-4, and
IEND closes the file. Intel ISA-L (`isal`, when installed) inflates ~3x faster than zlib and computes CRC-32
~5x faster. The check only ever says "yes" or "not sure": on "not sure" the caller runs the full decoders,
which accept or name the problem exactly as before, so accepting is never wider than a real decode.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

try:  # the same CRC-32 and zlib format, just faster; optional
    from isal import isal_zlib as _fast_zlib
except ImportError:  # pragma: no cover - depends on the environment
    _fast_zlib = zlib

crc32 = _fast_zlib.crc32

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 6: 4}  # colour type -> samples per pixel; the ones OpenCV returns as 8-bit 1/3/4-channel
_KNOWN_CRITICAL = {b"IHDR", b"PLTE", b"IDAT", b"IEND"}
_HEADER = struct.Struct(">I4s")
_IHDR = struct.Struct(">IIBBBBB")


def png_chunks_ok(data: bytes) -> tuple[bytes, list[memoryview]] | None:
    """(IHDR payload, IDAT payloads) when every chunk's CRC is right and IEND ends the chunks; else None."""
    if data[:8] != _PNG_MAGIC:
        return None
    view = memoryview(data)
    pos, end = 8, len(data)
    ihdr: bytes | None = None
    idat: list[memoryview] = []
    idat_done = False
    while pos + 12 <= end:
        length, kind = _HEADER.unpack_from(data, pos)
        stop = pos + 12 + length
        if stop > end or crc32(view[pos + 4:stop - 4]) != struct.unpack_from(">I", data, stop - 4)[0]:
            return None
        if ihdr is None and kind != b"IHDR":
            return None
        if kind == b"IHDR":
            if ihdr is not None or length != 13:
                return None
            ihdr = bytes(view[pos + 8:stop - 4])
        elif kind == b"IDAT":
            if idat_done:
                return None  # IDATs must be consecutive
            idat.append(view[pos + 8:stop - 4])
        elif kind == b"IEND":
            return (ihdr, idat) if idat else None
        elif kind[0] < 0x61 and kind not in _KNOWN_CRITICAL:  # upper-case first letter: critical, unknown
            return None
        if idat and kind != b"IDAT":
            idat_done = True
        pos = stop
    return None  # no IEND: truncated


def png_pixels_decode(data: bytes) -> tuple[int, int] | None:
    """(width, height) when a decoder would surely return an 8-bit 1/3/4-channel image; None = not sure."""
    chunks = png_chunks_ok(data)
    if chunks is None:
        return None
    ihdr, idat = chunks
    width, height, depth, colour, compression, filtering, interlace = _IHDR.unpack(ihdr)
    if (depth != 8 or colour not in _CHANNELS or compression or filtering or interlace or not width or not height
            or width > 1 << 16 or height > 1 << 16):
        return None
    row = 1 + width * _CHANNELS[colour]
    expected = row * height
    try:
        pixels = _fast_zlib.decompress(b"".join(idat), bufsize=expected)
    except Exception:  # zlib.error / isal error: damaged or truncated stream, bad Adler-32
        return None
    if len(pixels) != expected:
        return None
    if np.frombuffer(pixels, dtype=np.uint8)[::row].max() > 4:
        return None  # an unknown row filter type
    return width, height
