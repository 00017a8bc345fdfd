"""Reading dataset image files: colour bytes passed through untouched, depth decoded; errors name the file.

Colour images are stored in the MCAP exactly as found on disk (PNG/JPEG bytes, no re-encoding), so the
only reason to decode them is to prove they are valid (`verify`). For an ordinary PNG `png_check` proves
that without reconstructing pixels (a third of the cost); anything it is not sure of takes the full path:
PIL checks the structure and chunk CRCs (cheap, and it names the problem), then OpenCV decodes. Depth must
be decoded to convert units. The work releases the GIL (inflate, CRC, `cv2.imdecode`), so threads scale.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from data_schemas.errors import InputError

from .png_check import png_chunks_ok, png_pixels_decode

cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # our own message says what is wrong

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_JPEG_MAGIC = b"\xff\xd8\xff"


@dataclass(frozen=True)
class ColorFile:
    data: bytes  # the file's bytes, unchanged
    fmt: str  # "png" | "jpeg" (the CompressedImage format field)
    width: int
    height: int


def read_bytes(path: Path, label: str, expected: str = "an image file") -> bytes:
    """The file's bytes; a missing, directory or unreadable path is an InputError naming `label`."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{label}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{label}: is a directory, expected {expected}") from None
    except OSError as exc:
        raise InputError(f"{label}: cannot read ({exc.strerror or exc})") from None


def image_format(data: bytes, label: str) -> str:
    if data[:8] == _PNG_MAGIC:
        return "png"
    if data[:3] == _JPEG_MAGIC:
        return "jpeg"
    if not data:
        raise InputError(f"{label}: empty file, expected a PNG or JPEG image")
    raise InputError(f"{label}: not a PNG or JPEG image (unknown magic bytes)")


def _check_structure(data: bytes, fmt: str, label: str) -> tuple[int, int]:
    """Image size from the header; for PNG also every chunk's CRC and the end chunk (catches truncation)."""
    try:
        with Image.open(io.BytesIO(data)) as im:
            size = im.size
            if fmt == "png":
                im.verify()
    except Exception as exc:  # PIL raises OSError, SyntaxError, struct.error ... for broken files
        raise InputError(f"{label}: corrupt or truncated {fmt.upper()} ({_pil_reason(exc)})") from None
    return int(size[0]), int(size[1])


def _pil_reason(exc: Exception) -> str:
    return (str(exc).strip() or type(exc).__name__).lower()


def image_size(data: bytes, label: str) -> tuple[int, int]:
    """(width, height) from the header only (no decoding)."""
    fmt = image_format(data, label)
    try:
        with Image.open(io.BytesIO(data)) as im:
            return int(im.size[0]), int(im.size[1])
    except Exception as exc:
        raise InputError(f"{label}: corrupt {fmt.upper()} header ({_pil_reason(exc)})") from None


def load_color(path: Path, label: str, verify: bool) -> ColorFile:
    """The colour file's bytes and size; with `verify`, decoded once to prove the pixels are readable."""
    data = read_bytes(path, label)
    fmt = image_format(data, label)
    if not verify:
        width, height = image_size(data, label)
        return ColorFile(data, fmt, width, height)
    if fmt == "png":
        size = png_pixels_decode(data)
        if size is not None:
            return ColorFile(data, fmt, size[0], size[1])
    width, height = _check_structure(data, fmt, label)
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{label}: corrupt or truncated {fmt.upper()} (the image data does not decode)")
    if img.shape[1] != width or img.shape[0] != height:
        raise InputError(f"{label}: decodes to {img.shape[1]}x{img.shape[0]} but its header says {width}x{height}")
    if img.dtype != np.uint8 or (img.ndim == 3 and img.shape[2] not in (3, 4)):
        raise InputError(f"{label}: expected an 8-bit colour image, got {img.dtype} with shape {img.shape}")
    return ColorFile(data, fmt, width, height)


def load_depth_png(path: Path, label: str) -> np.ndarray:
    """A 16-bit single-channel PNG as uint16 HxW (the raw values; units are the dataset's)."""
    data = read_bytes(path, label)
    fmt = image_format(data, label)
    if fmt != "png":
        raise InputError(f"{label}: depth must be a 16-bit PNG, found {fmt.upper()}")
    if png_chunks_ok(data) is None:  # the fast CRC walk is unsure: let PIL name the problem
        _check_structure(data, fmt, label)
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{label}: corrupt or truncated PNG (the image data does not decode)")
    if img.dtype != np.uint16 or img.ndim != 2:
        raise InputError(f"{label}: depth must be a 16-bit single-channel PNG, got {img.dtype} with shape {img.shape}")
    return img
