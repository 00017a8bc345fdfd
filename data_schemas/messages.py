"""Encode / decode of the Foxglove protobuf messages of the contract.

Depth units travel inside the message: `32FC1` is metres and `16UC1` is millimetres (REP 118).
Instance-id images are `mono16` (ids, not depth).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.message import Message

from .errors import ContractError
from .records import CameraIntrinsics
from .transforms import matrix_to_quat, pose_matrix

DEPTH_METRES = "32FC1"
DEPTH_MILLIMETRES = "16UC1"
INSTANCE_ENCODING = "mono16"
CONFIDENCE_ENCODING = "mono8"


def stamp_ns(msg: Any) -> int:  # any message with a `timestamp` field
    return msg.timestamp.seconds * 1_000_000_000 + msg.timestamp.nanos


# --- images ------------------------------------------------------------------------------------------
def compressed_image(timestamp_ns: int, frame_id: str, data: bytes, fmt: str) -> CompressedImage:
    msg = CompressedImage(frame_id=frame_id, data=data, format=fmt)
    msg.timestamp.FromNanoseconds(timestamp_ns)
    return msg


def image_format_of(data: bytes) -> str:
    """PNG / JPEG by magic bytes: the format field must say what the bytes are."""
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "png"
    if data[:3] == b"\xff\xd8\xff":
        return "jpeg"
    raise ContractError("colour image bytes are neither PNG nor JPEG")


def _raw_image_parts(timestamp_ns: int, frame_id: str, array: np.ndarray, encoding: str) -> tuple[RawImage, np.ndarray]:
    """The RawImage without its data, and the checked little-endian C-contiguous pixel array."""
    arr = np.ascontiguousarray(array)
    expected = {DEPTH_METRES: np.float32, DEPTH_MILLIMETRES: np.uint16, INSTANCE_ENCODING: np.uint16,
                CONFIDENCE_ENCODING: np.uint8}[encoding]
    if arr.dtype != expected or arr.ndim != 2:
        raise ContractError(f"{encoding} image needs a 2-D {np.dtype(expected).name} array, got {arr.dtype} {arr.shape}")
    arr = np.ascontiguousarray(arr.astype(arr.dtype.newbyteorder("<"), copy=False))
    msg = RawImage(frame_id=frame_id, width=arr.shape[1], height=arr.shape[0], encoding=encoding,
                   step=arr.shape[1] * arr.itemsize)
    msg.timestamp.FromNanoseconds(timestamp_ns)
    return msg, arr


def raw_image(timestamp_ns: int, frame_id: str, array: np.ndarray, encoding: str) -> RawImage:
    msg, arr = _raw_image_parts(timestamp_ns, frame_id, array, encoding)
    msg.data = arr.tobytes()
    return msg


def _varint(value: int) -> bytes:
    out = bytearray()
    while value > 0x7F:
        out.append(0x80 | (value & 0x7F))
        value >>= 7
    out.append(value)
    return bytes(out)


def _is_repeated(fd: Any) -> bool:
    """Newer protobuf has `FieldDescriptor.is_repeated`, older only its label (Any: the stubs know the new one)."""
    return fd.is_repeated if hasattr(fd, "is_repeated") else fd.label == fd.LABEL_REPEATED


def serialized_with_bytes_field(message: Message, field: str, payload: Any) -> bytes:  # payload: any buffer
    """`message.SerializeToString(deterministic=True)` with the (unset) bytes `field` = `payload`, copying the
    payload once instead of three times (into bytes, into the message, out of it): those copies hold the GIL
    and were a large part of a converter's serial time. Deterministic serialization writes fields in
    field-number order, so the payload goes between the fields numbered below and above it (tested equal)."""
    number = message.DESCRIPTOR.fields_by_name[field].number
    cls = type(message)
    low, high = cls(), cls()
    for fd, value in message.ListFields():
        target = low if fd.number < number else high
        if _is_repeated(fd):
            getattr(target, fd.name).extend(value)
        elif fd.message_type is not None:
            getattr(target, fd.name).CopyFrom(value)
        else:
            setattr(target, fd.name, value)
    view = memoryview(payload)
    if not view.nbytes:  # proto3 leaves an empty bytes field out
        return low.SerializeToString(deterministic=True) + high.SerializeToString(deterministic=True)
    view = view.cast("B")  # C-contiguous (numpy arrays come from _raw_image_parts)
    return b"".join([low.SerializeToString(deterministic=True), _varint(number << 3 | 2), _varint(view.nbytes), view,
                     high.SerializeToString(deterministic=True)])


def raw_image_serialized(timestamp_ns: int, frame_id: str, array: np.ndarray, encoding: str) -> bytes:
    """`raw_image(...).SerializeToString(deterministic=True)`, the pixels copied once."""
    msg, arr = _raw_image_parts(timestamp_ns, frame_id, array, encoding)
    return serialized_with_bytes_field(msg, "data", arr)


def compressed_image_serialized(timestamp_ns: int, frame_id: str, data: bytes, fmt: str) -> bytes:
    """`compressed_image(...).SerializeToString(deterministic=True)`, the image bytes copied once."""
    msg = CompressedImage(frame_id=frame_id, format=fmt)
    msg.timestamp.FromNanoseconds(timestamp_ns)
    return serialized_with_bytes_field(msg, "data", data)


def depth_image_metres(timestamp_ns: int, frame_id: str, depth_m: np.ndarray) -> RawImage:
    return raw_image(timestamp_ns, frame_id, np.asarray(depth_m, dtype=np.float32), DEPTH_METRES)


def depth_image_millimetres(timestamp_ns: int, frame_id: str, depth_mm: np.ndarray) -> RawImage:
    return raw_image(timestamp_ns, frame_id, np.asarray(depth_mm, dtype=np.uint16), DEPTH_MILLIMETRES)


def _raw_array(msg: RawImage, dtype: npt.DTypeLike) -> np.ndarray:
    dt = np.dtype(dtype).newbyteorder("<")
    row = msg.width * dt.itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ContractError(f"RawImage {msg.width}x{msg.height} {msg.encoding}: data too short for step {msg.step}")
    buf = np.frombuffer(msg.data, dtype=np.uint8, count=msg.step * msg.height).reshape(msg.height, msg.step)
    return buf[:, :row].copy().view(dt).reshape(msg.height, msg.width).astype(np.dtype(dtype), copy=False)


def decode_depth(msg: RawImage) -> np.ndarray:
    """float32 metres; invalid pixels (0, NaN, 16-bit 0) become NaN."""
    if msg.encoding == DEPTH_METRES:
        depth = _raw_array(msg, np.float32)
    elif msg.encoding in (DEPTH_MILLIMETRES, "mono16"):
        depth = _raw_array(msg, np.uint16).astype(np.float32) / 1000.0
    else:
        raise ContractError(f"unknown depth encoding {msg.encoding!r} (expected {DEPTH_METRES} or {DEPTH_MILLIMETRES})")
    depth[~(depth > 0) | ~np.isfinite(depth)] = np.nan
    return depth


def decode_instance_image(msg: RawImage) -> np.ndarray:
    if msg.encoding not in (INSTANCE_ENCODING, "16UC1"):
        raise ContractError(f"instance image has encoding {msg.encoding!r}, expected {INSTANCE_ENCODING}")
    return _raw_array(msg, np.uint16)


def decode_confidence(msg: RawImage) -> np.ndarray:
    if msg.encoding not in (CONFIDENCE_ENCODING, "8UC1"):
        raise ContractError(f"confidence image has encoding {msg.encoding!r}, expected {CONFIDENCE_ENCODING}")
    return _raw_array(msg, np.uint8)


# --- calibration ---------------------------------------------------------------------------------------
def calibration(timestamp_ns: int, frame_id: str, intr: CameraIntrinsics) -> CameraCalibration:
    K = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
    P = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    msg = CameraCalibration(frame_id=frame_id, width=intr.width, height=intr.height,
                            distortion_model=intr.distortion_model, D=list(intr.distortion), K=K,
                            R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], P=P)
    msg.timestamp.FromNanoseconds(timestamp_ns)
    return msg


def decode_calibration(msg: CameraCalibration) -> CameraIntrinsics:
    if len(msg.K) != 9 or msg.width <= 0 or msg.height <= 0:
        raise ContractError(f"calibration for {msg.frame_id!r} lacks K or image size")
    fx, fy, cx, cy = msg.K[0], msg.K[4], msg.K[2], msg.K[5]
    if not all(math.isfinite(v) for v in (fx, fy, cx, cy)) or fx <= 0 or fy <= 0:
        raise ContractError(f"calibration for {msg.frame_id!r} is impossible: K has fx={fx}, fy={fy}, cx={cx}, "
                            f"cy={cy} (focal lengths must be finite and > 0, centre finite)")
    return CameraIntrinsics(msg.width, msg.height, msg.K[0], msg.K[4], msg.K[2], msg.K[5],
                            msg.distortion_model or "plumb_bob", tuple(msg.D))


# --- poses and transforms ------------------------------------------------------------------------------
def _fill_pose(pose: Pose, T: np.ndarray) -> None:
    q = matrix_to_quat(T[:3, :3])
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in T[:3, 3])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = (float(v) for v in q)


def _pose_to_matrix(pose: Pose) -> np.ndarray:
    o, p = pose.orientation, pose.position
    return pose_matrix(np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w]))


def pose_in_frame(timestamp_ns: int, frame_id: str, T_frame_body: np.ndarray) -> PoseInFrame:
    msg = PoseInFrame(frame_id=frame_id)
    msg.timestamp.FromNanoseconds(timestamp_ns)
    _fill_pose(msg.pose, np.asarray(T_frame_body, dtype=np.float64))
    return msg


def decode_pose(msg: PoseInFrame) -> np.ndarray:
    return _pose_to_matrix(msg.pose)


def frame_transforms(timestamp_ns: int, parent: str, child: str, T_parent_child: np.ndarray) -> FrameTransforms:
    T = np.asarray(T_parent_child, dtype=np.float64)
    tf = FrameTransform(parent_frame_id=parent, child_frame_id=child)
    tf.timestamp.FromNanoseconds(timestamp_ns)
    q = matrix_to_quat(T[:3, :3])
    tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in T[:3, 3])
    tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = (float(v) for v in q)
    return FrameTransforms(transforms=[tf])


def decode_frame_transforms(msg: FrameTransforms) -> list[tuple[str, str, np.ndarray]]:
    out = []
    for tf in msg.transforms:
        t, r = tf.translation, tf.rotation
        out.append((tf.parent_frame_id, tf.child_frame_id,
                    pose_matrix(np.array([t.x, t.y, t.z]), np.array([r.x, r.y, r.z, r.w]))))
    return out


# --- point clouds ----------------------------------------------------------------------------------------
_CLOUD_STRIDE = 16  # x, y, z float32 + r, g, b, a uint8


def point_cloud(timestamp_ns: int, frame_id: str, xyz: np.ndarray, rgb: np.ndarray | None = None) -> PointCloud:
    xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
    rec = np.zeros(len(xyz), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"),
                                    ("blue", "u1"), ("alpha", "u1")])
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        rgb = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
        rec["red"], rec["green"], rec["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    else:
        rec["red"] = rec["green"] = rec["blue"] = 255
    rec["alpha"] = 255
    F = PackedElementField
    fields = [F(name="x", offset=0, type=F.FLOAT32), F(name="y", offset=4, type=F.FLOAT32),
              F(name="z", offset=8, type=F.FLOAT32), F(name="red", offset=12, type=F.UINT8),
              F(name="green", offset=13, type=F.UINT8), F(name="blue", offset=14, type=F.UINT8),
              F(name="alpha", offset=15, type=F.UINT8)]
    msg = PointCloud(frame_id=frame_id, point_stride=_CLOUD_STRIDE, fields=fields, data=rec.tobytes())
    msg.timestamp.FromNanoseconds(timestamp_ns)
    msg.pose.orientation.w = 1.0
    return msg


def decode_point_cloud(msg: PointCloud) -> tuple[np.ndarray, np.ndarray | None]:
    """xyz float32 Nx3 (in the message's frame) and rgb uint8 Nx3 when present."""
    offsets = {f.name: (f.offset, f.type) for f in msg.fields}
    if not {"x", "y", "z"} <= offsets.keys() or msg.point_stride <= 0:
        raise ContractError("point cloud lacks x/y/z fields")
    n = len(msg.data) // msg.point_stride
    raw = np.frombuffer(msg.data, dtype=np.uint8, count=n * msg.point_stride).reshape(n, msg.point_stride)
    F = PackedElementField

    def column(name: str) -> np.ndarray:
        off, typ = offsets[name]
        dt = {F.FLOAT32: "<f4", F.FLOAT64: "<f8", F.UINT8: "u1"}[typ]
        size = np.dtype(dt).itemsize
        return raw[:, off:off + size].copy().view(dt).reshape(n)

    xyz = np.stack([column("x"), column("y"), column("z")], axis=1).astype(np.float32)
    rgb = None
    if {"red", "green", "blue"} <= offsets.keys():
        rgb = np.stack([column("red"), column("green"), column("blue")], axis=1).astype(np.uint8)
    return xyz, rgb
