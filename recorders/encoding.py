"""Colour and depth as they are stored: colour JPEG (quality option) or PNG, depth lossless.

Depth: device counts of exactly 1 mm go to `16UC1` (millimetres, REP 118) unchanged; any other unit, and
float depth, go to `32FC1` metres. `to_frame` decodes the stored form with the same functions replay
uses, so live mode feeds the pipeline exactly what a replay of the session would.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from data_schemas import topics as T
from data_schemas.frames import decode_color
from data_schemas.messages import (DEPTH_METRES, DEPTH_MILLIMETRES, compressed_image, decode_depth,
                                   depth_image_metres, depth_image_millimetres)
from data_schemas.records import CameraIntrinsics, Frame

from .frames import CapturedFrame

_MM = 0.001


@dataclass(frozen=True)
class ColorCodec:
    fmt: str = "jpeg"  # "jpeg" or "png"
    jpeg_quality: int = 90
    png_compression: int = 1  # zlib level: 1 is several times faster than the default 3, files ~10 % larger

    def __post_init__(self) -> None:
        if self.fmt not in ("jpeg", "png"):
            raise ValueError(f"colour format must be jpeg or png, got {self.fmt!r}")
        if not 1 <= int(self.jpeg_quality) <= 100:
            raise ValueError(f"JPEG quality must be 1..100, got {self.jpeg_quality}")

    def encode(self, rgb: np.ndarray) -> bytes:
        bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
        if self.fmt == "jpeg":
            ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(self.jpeg_quality)])
        else:
            ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, int(self.png_compression)])
        if not ok:
            raise ValueError(f"OpenCV could not encode a {rgb.shape} image as {self.fmt}")
        return buf.tobytes()

    def describe(self) -> str:
        return f"jpeg q{self.jpeg_quality}" if self.fmt == "jpeg" else "png"


def depth_encoding_for(depth: np.ndarray, units_m: float) -> str:
    if depth.dtype == np.uint16 and abs(units_m - _MM) < 1e-9:
        return DEPTH_MILLIMETRES
    return DEPTH_METRES


def depth_message(t_ns: int, depth: np.ndarray, units_m: float):
    if depth_encoding_for(depth, units_m) == DEPTH_MILLIMETRES:
        return depth_image_millimetres(t_ns, T.CAMERA_FRAME, depth)
    metres = depth.astype(np.float32) if depth.dtype == np.float32 else (depth.astype(np.float64) * units_m)
    return depth_image_metres(t_ns, T.CAMERA_FRAME, metres.astype(np.float32))


@dataclass
class EncodedFrame:
    timestamp_ns: int
    color: object  # foxglove.CompressedImage
    depth: object | None  # foxglove.RawImage
    depth_timestamp_ns: int | None


def encode_frame(frame: CapturedFrame, codec: ColorCodec) -> EncodedFrame:
    data = codec.encode(frame.rgb)
    color = compressed_image(frame.timestamp_ns, T.CAMERA_FRAME, data, codec.fmt)
    depth = None
    td = None
    if frame.depth is not None:
        td = frame.depth_timestamp_ns if frame.depth_timestamp_ns is not None else frame.timestamp_ns
        depth = depth_message(td, frame.depth, frame.depth_units_m)
    return EncodedFrame(frame.timestamp_ns, color, depth, td)


def to_frame(encoded: EncodedFrame, index: int, intrinsics: CameraIntrinsics,
             depth_intrinsics: CameraIntrinsics | None = None) -> Frame:
    """The `Frame` a replay of the recorded session would produce for this capture."""
    rgb = decode_color(encoded.color.data, f"colour at t={encoded.timestamp_ns} ns")
    depth = None
    d_intr = None
    if encoded.depth is not None:
        depth = decode_depth(encoded.depth)
        d_intr = depth_intrinsics or intrinsics
        if (depth.shape[1], depth.shape[0]) != (d_intr.width, d_intr.height):
            d_intr = d_intr.scaled(depth.shape[1], depth.shape[0])
    return Frame(index=index, timestamp_ns=encoded.timestamp_ns, rgb=rgb, intrinsics=intrinsics, depth=depth,
                 depth_intrinsics=d_intr, depth_timestamp_ns=encoded.depth_timestamp_ns if depth is not None else None)
