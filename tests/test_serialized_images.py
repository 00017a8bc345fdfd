"""Images serialized with one payload copy are byte-for-byte what protobuf's deterministic serializer writes."""

from __future__ import annotations

import numpy as np
import pytest

from data_schemas.messages import (compressed_image, compressed_image_serialized, decode_depth, raw_image,
                                   raw_image_serialized)
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage


@pytest.mark.parametrize("encoding,dtype", [("32FC1", np.float32), ("16UC1", np.uint16), ("mono8", np.uint8)])
@pytest.mark.parametrize("shape", [(480, 640), (1, 1), (0, 5), (3, 200)])
@pytest.mark.parametrize("t,frame_id", [(0, "camera"), (1_305_031_102_175_304_000, ""), (7, "x" * 300)])
def test_raw_image(encoding, dtype, shape, t, frame_id):
    array = (np.random.default_rng(1).random(shape) * 1000).astype(dtype)
    expected = raw_image(t, frame_id, array, encoding).SerializeToString(deterministic=True)
    assert raw_image_serialized(t, frame_id, array, encoding) == expected


def test_raw_image_from_a_strided_view_and_it_decodes():
    depth = np.linspace(0.5, 4.0, 48, dtype=np.float32).reshape(6, 8)[:, ::2]
    data = raw_image_serialized(5, "camera", depth, "32FC1")
    assert data == raw_image(5, "camera", depth, "32FC1").SerializeToString(deterministic=True)
    assert np.array_equal(decode_depth(RawImage.FromString(data)), depth)


@pytest.mark.parametrize("payload", [b"", b"a", b"\x89PNG\r\n\x1a\n" + bytes(100_000)])
@pytest.mark.parametrize("fmt", ["png", "jpeg", ""])
def test_compressed_image(payload, fmt):
    expected = compressed_image(12, "camera", payload, fmt).SerializeToString(deterministic=True)
    assert compressed_image_serialized(12, "camera", payload, fmt) == expected
