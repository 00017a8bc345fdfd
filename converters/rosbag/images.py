"""ROS image messages -> what the contract stores.

Raw colour (`rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`) becomes a lossless PNG (the contract's colour channel
is a CompressedImage); CompressedImage bytes are passed through. Depth is read by the message's own
encoding: `32FC1` metres or `16UC1` millimetres (REP 118), stored in that same encoding.
"""

from __future__ import annotations

import cv2
import numpy as np

from data_schemas.messages import DEPTH_METRES, DEPTH_MILLIMETRES, image_format_of
from data_schemas.errors import ContractError
from data_schemas.errors import InputError

COLOR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")
DEPTH_ENCODINGS = (DEPTH_METRES, DEPTH_MILLIMETRES)
_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


def _pixels(msg, dtype: np.dtype, channels: int, where: str) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    row = w * channels * dtype.itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if h <= 0 or w <= 0 or step < row or data.size < step * h:
        raise InputError(f"{where}: {w}x{h} {msg.encoding} image with step {step} holds {data.size} bytes "
                         f"(needs {step * h})")
    rows = data[:step * h].reshape(h, step)[:, :row]
    arr = np.ascontiguousarray(rows).view(dtype.newbyteorder(">" if msg.is_bigendian else "<"))
    arr = arr.reshape(h, w, channels) if channels > 1 else arr.reshape(h, w)
    return arr.astype(dtype.newbyteorder("="), copy=False)


def raw_color_to_png(msg, where: str) -> bytes:
    encoding = str(msg.encoding).lower()
    if encoding not in _CHANNELS:
        raise InputError(f"{where}: colour encoding {msg.encoding!r} is not supported "
                         f"(supported: {', '.join(COLOR_ENCODINGS)})")
    img = _pixels(msg, np.dtype(np.uint8), _CHANNELS[encoding], where)
    if encoding == "rgb8":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif encoding == "rgba8":
        img = cv2.cvtColor(img, cv2.COLOR_RGBA2BGR)
    elif encoding == "bgra8":
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    ok, png = cv2.imencode(".png", img)
    if not ok:
        raise InputError(f"{where}: image could not be encoded as PNG")
    return png.tobytes()


def compressed_color(msg, where: str) -> tuple[bytes, str]:
    """The bytes as recorded and their real format (by magic bytes, not the free-text `format` field)."""
    data = bytes(np.asarray(msg.data, dtype=np.uint8))
    try:
        fmt = image_format_of(data)
    except ContractError:
        raise InputError(f"{where}: CompressedImage (format {msg.format!r}) is neither PNG nor JPEG") from None
    return data, fmt


def depth_array(msg, where: str) -> tuple[np.ndarray, str]:
    """(array, encoding): float32 metres for 32FC1, uint16 millimetres for 16UC1."""
    encoding = str(msg.encoding)
    if encoding == DEPTH_METRES:
        return _pixels(msg, np.dtype(np.float32), 1, where), DEPTH_METRES
    if encoding == DEPTH_MILLIMETRES:
        return _pixels(msg, np.dtype(np.uint16), 1, where), DEPTH_MILLIMETRES
    raise InputError(f"{where}: depth encoding {msg.encoding!r} is not understood "
                     f"(expected {DEPTH_METRES} metres or {DEPTH_MILLIMETRES} millimetres)")
