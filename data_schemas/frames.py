"""Typed `Frame`s from an MCAP: colour with its associated depth, calibration, ground truth, instances.

Two passes keep host memory bounded: the first reads only timestamps and computes the association
(TUM-style, one-to-one), the second streams messages in log-time order and emits each colour frame as
soon as its partners have arrived, so only a few frames are ever buffered.
"""

from __future__ import annotations

import os
from bisect import bisect_right
from collections import OrderedDict, deque
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Iterator, Sequence, TypeVar

import cv2
import numpy as np

from . import metadata as M
from . import topics as T
from .association import associate, nearest_within
from .errors import ContractError
from .json_messages import decode_instance_classes, decode_instance_scores
from .messages import (decode_calibration, decode_confidence, decode_depth, decode_instance_image, decode_pose)
from .reader import DecodedMessage, McapFile
from .records import CameraIntrinsics, Frame
from .undistort import undistort_frame

DEFAULT_DEPTH_MAX_DT_NS = 20_000_000
DEFAULT_GT_MAX_DT_NS = 10_000_000

#: Complete frames held back while the next ones' colour and depth images decode on a worker thread. PNG
#: decoding (OpenCV) and the depth copies (numpy) run without the GIL, so the decode of the next frame
#: overlaps the consumer's work on this one; the frames, their order and their content are unchanged.
DECODE_AHEAD = 1


def decode_color(data: bytes, where: str) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise ContractError(f"{where}: colour image does not decode (corrupt PNG/JPEG)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


_RAW_COLOR = {"rgb8": (3, None), "bgr8": (3, cv2.COLOR_BGR2RGB), "rgba8": (4, cv2.COLOR_RGBA2RGB),
              "bgra8": (4, cv2.COLOR_BGRA2RGB), "mono8": (1, cv2.COLOR_GRAY2RGB), "8UC3": (3, None)}


def decode_color_message(msg: Any, where: str) -> np.ndarray:
    """uint8 RGB from the contract's CompressedImage, or from a RawImage another writer may have used.

    Told apart by their fields, not their class: a file's own schema may have built the message class."""
    if not hasattr(msg, "encoding"):
        return decode_color(msg.data, where)
    if msg.encoding not in _RAW_COLOR:
        raise ContractError(f"{where}: raw colour encoding {msg.encoding!r} is not supported "
                            f"(one of {', '.join(sorted(_RAW_COLOR))})")
    channels, conversion = _RAW_COLOR[msg.encoding]
    row = msg.width * channels
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise ContractError(f"{where}: RawImage data too short for {msg.width}x{msg.height} {msg.encoding}")
    img: np.ndarray = np.frombuffer(msg.data, np.uint8, count=msg.step * msg.height).reshape(msg.height, msg.step)
    img = img[:, :row]
    img = img.reshape(msg.height, msg.width, channels)
    if conversion is not None:
        img = cv2.cvtColor(img, conversion)
    return np.ascontiguousarray(img)


# Schemas a reader accepts per input channel: the contract's, plus RawImage colour from other writers.
_ACCEPTED_SCHEMAS = {T.COLOR_IMAGE: ("foxglove.CompressedImage", "foxglove.RawImage")}


def _check_channel_type(path: Path, topic: str, schema_name: str, message_encoding: str) -> None:
    """A channel of the right name but another type (JSON colour, a PointCloud on the depth topic) is refused
    by name before its first message is decoded, instead of failing deep in the decoder."""
    spec = T.spec_for(topic)
    accepted = _ACCEPTED_SCHEMAS.get(topic, (spec.schema,))
    if message_encoding != spec.encoding or schema_name not in accepted:
        raise ContractError(f"{path}: channel {topic} carries {message_encoding} {schema_name or '(no schema)'}, "
                            f"expected {spec.encoding} {' or '.join(accepted)}")


def color_readout_s(path: object, metadata: dict[str, str]) -> float:
    """The recording's rolling-shutter readout (seconds; 0 when it does not say), checked."""
    text = metadata.get(M.COLOR_READOUT_S)
    if text is None or text == "":
        return 0.0
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 <= value <= M.MAX_READOUT_S:
        raise ContractError(f"{path}: metadata {M.COLOR_READOUT_S}={text!r} is not a readout time in seconds "
                            f"between 0 and {M.MAX_READOUT_S}")
    return value


class FrameSource:
    """Iterate the frames of a recording. `len()` is known after construction (first pass).

    `undistort`: frames as a pinhole camera sees them (`undistort`), what the pipeline projects with; off, the
    recorded images as they are.
    """

    def __init__(self, path: str | os.PathLike, *, depth_max_dt_ns: int | None = None,
                 gt_max_dt_ns: int = DEFAULT_GT_MAX_DT_NS, start_ns: int | None = None, end_ns: int | None = None,
                 every: int = 1, load_depth: bool = True, load_instances: bool = True,
                 undistort: bool = False) -> None:
        self.file = McapFile(path)
        self._undistort = undistort
        self.path = self.file.path
        available = self.file.topics()
        if T.COLOR_IMAGE not in available:
            have = ", ".join(sorted(available)) or "no channels"
            raise ContractError(f"{self.path}: no colour channel {T.COLOR_IMAGE} (the file has: {have})")
        if T.COLOR_CALIBRATION not in available:
            have = ", ".join(sorted(available))
            raise ContractError(f"{self.path}: no calibration channel {T.COLOR_CALIBRATION} for the colour camera "
                                f"(the file has: {have}); intrinsics are needed to use its frames")
        if every < 1:
            raise ValueError("every must be >= 1")
        self.metadata = self.file.metadata().get(T.RECORDING_METADATA, {})
        if depth_max_dt_ns is None:  # the converter's pairing tolerance, when the file says it
            depth_max_dt_ns = DEFAULT_DEPTH_MAX_DT_NS
            recorded = self.metadata.get(M.ASSOCIATION_MAX_DT_S)
            if recorded:
                try:
                    depth_max_dt_ns = int(round(float(recorded) * 1e9)) or DEFAULT_DEPTH_MAX_DT_NS
                except ValueError:
                    pass
        self.depth_max_dt_ns = depth_max_dt_ns
        self.color_readout_s = color_readout_s(self.path, self.metadata)
        self.gt_max_dt_ns = gt_max_dt_ns
        # What a consumer may want and this file does not have, said once instead of failing later.
        self.missing = [what for topic, what in ((T.DEPTH_IMAGE, f"depth ({T.DEPTH_IMAGE})"),
                                                  (T.GT_POSE, f"ground truth ({T.GT_POSE})"),
                                                  (T.INSTANCE_IMAGE, f"instance masks ({T.INSTANCE_IMAGE})"))
                        if topic not in available]
        self._load_depth = load_depth and T.DEPTH_IMAGE in available
        self._load_instances = load_instances and T.INSTANCE_IMAGE in available
        self._has_gt = T.GT_POSE in available
        self._has_confidence = self._load_depth and T.DEPTH_CONFIDENCE in available
        self._first_pass(start_ns, end_ns, every)

    def _first_pass(self, start_ns: int | None, end_ns: int | None, every: int) -> None:
        wanted = [T.COLOR_IMAGE, T.DEPTH_IMAGE, T.DEPTH_CONFIDENCE, T.GT_POSE, T.INSTANCE_IMAGE, T.COLOR_CALIBRATION,
                  T.DEPTH_CALIBRATION, T.INSTANCE_CLASSES]
        stamps: dict[str, list[int]] = {t: [] for t in wanted}
        self._calib: dict[str, list[tuple[int, CameraIntrinsics]]] = {T.COLOR_CALIBRATION: [], T.DEPTH_CALIBRATION: []}
        # (log time, (classes, scores)) of every instance-classes message; scores None where not recorded
        self._classes: list[tuple[int, tuple[dict[int, str], dict[int, float] | None]]] = []
        checked: set[int] = set()
        decoded = [*self._calib, T.INSTANCE_CLASSES]
        indexed = self.file.log_times([t for t in wanted if t not in decoded])
        if indexed is not None:  # the stamps from the index; only the few decoded channels are read
            types = self.file.channel_types()
            for topic, times in indexed.items():
                stamps[topic] = times
                if times:
                    _check_channel_type(self.path, topic, *types[topic])
        for schema, channel, message in self.file._raw_iter(decoded if indexed is not None else wanted):
            if channel.id not in checked:
                _check_channel_type(self.path, channel.topic, schema.name if schema else "", channel.message_encoding)
                checked.add(channel.id)
            stamps[channel.topic].append(message.log_time)
            if channel.topic in self._calib:
                msg = self.file._decode(schema, channel, message.data)
                try:
                    intr = decode_calibration(msg)
                except ContractError as exc:
                    raise ContractError(f"{self.path}: {channel.topic} at t={message.log_time} ns: {exc}") from None
                self._calib[channel.topic].append((message.log_time, intr))
            elif channel.topic == T.INSTANCE_CLASSES:
                msg = self.file._decode(schema, channel, message.data)
                try:
                    entry = (decode_instance_classes(msg), decode_instance_scores(msg))
                except ContractError as exc:
                    raise ContractError(f"{self.path}: {channel.topic} at t={message.log_time} ns: {exc}") from None
                self._classes.append((message.log_time, entry))
        if not self._calib[T.COLOR_CALIBRATION]:
            raise ContractError(f"{self.path}: calibration channel {T.COLOR_CALIBRATION} has no messages")
        color = np.array(stamps[T.COLOR_IMAGE], dtype=np.int64)
        if len(color) == 0:
            raise ContractError(f"{self.path}: the colour channel {T.COLOR_IMAGE} has no messages")
        if np.any(np.diff(color) <= 0):
            bad = int(np.argmax(np.diff(color) <= 0)) + 1
            raise ContractError(f"{self.path}: colour timestamps not strictly increasing at message {bad} "
                                f"(t={color[bad]} ns)")
        keep = np.ones(len(color), dtype=bool)
        if start_ns is not None:
            keep &= color >= start_ns
        if end_ns is not None:
            keep &= color <= end_ns
        selected = np.flatnonzero(keep)[::every]
        self.color_ns = color[selected]
        self.depth_for: dict[int, int] = {}
        if self._load_depth:
            depth = np.array(stamps[T.DEPTH_IMAGE], dtype=np.int64)
            for i, j in associate(color, depth, self.depth_max_dt_ns):
                self.depth_for[int(color[i])] = int(depth[j])
        # Depth stamps that have a confidence image: only those frames wait for one (a depth frame without
        # confidence would otherwise hold back, and buffer, every later frame until the end of the file).
        self.confidence_at: set[int] = set(stamps[T.DEPTH_CONFIDENCE]) if self._has_confidence else set()
        self.gt_for: dict[int, int] = {}
        if self._has_gt:
            gt = np.array(sorted(stamps[T.GT_POSE]), dtype=np.int64)
            idx = nearest_within(self.color_ns, gt, self.gt_max_dt_ns)
            self.gt_for = {int(c): int(gt[k]) for c, k in zip(self.color_ns, idx) if k >= 0}
        self.instances_at: set[int] = set()
        if self._load_instances:
            self.instances_at = set(stamps[T.INSTANCE_IMAGE]) & set(int(c) for c in self.color_ns)

    def __len__(self) -> int:
        return len(self.color_ns)

    def _color_intrinsics_at(self, t: int) -> CameraIntrinsics:
        return _latest_at(self._calib[T.COLOR_CALIBRATION], t)  # never empty: _first_pass refused that

    def _depth_intrinsics_at(self, t: int) -> CameraIntrinsics | None:
        entries = self._calib[T.DEPTH_CALIBRATION]
        return _latest_at(entries, t) if entries else None

    def _classes_at(self, t: int) -> dict[int, str] | None:
        return _latest_at(self._classes, t)[0] if self._classes else None

    def _scores_at(self, t: int) -> dict[int, float] | None:
        return _latest_at(self._classes, t)[1] if self._classes else None

    def __iter__(self) -> Iterator[Frame]:
        if len(self.color_ns) == 0:
            return
        selected = set(int(c) for c in self.color_ns)
        need_depth = {self.depth_for[c]: c for c in selected if c in self.depth_for}
        need_gt: dict[int, list[int]] = {}
        for c, g in self.gt_for.items():
            need_gt.setdefault(g, []).append(c)
        pending: "OrderedDict[int, dict]" = OrderedDict((int(c), {}) for c in self.color_ns)
        topics = [T.COLOR_IMAGE]
        if self._load_depth:
            topics.append(T.DEPTH_IMAGE)
            if self._has_confidence:
                topics.append(T.DEPTH_CONFIDENCE)
        if self._has_gt:
            topics.append(T.GT_POSE)
        if self._load_instances:
            topics.append(T.INSTANCE_IMAGE)
        margin = max(self.depth_max_dt_ns, self.gt_max_dt_ns) * 5
        lo, hi = int(self.color_ns[0]) - margin, int(self.color_ns[-1]) + margin
        index = 0
        ready: deque[tuple[int, int, dict]] = deque()  # complete frames whose images may still be decoding
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="frame-decode") as decoder:
            for msg in self.file.messages(topics, start_ns=max(lo, 0), end_ns=hi):
                try:
                    self._take(msg, pending, need_depth, need_gt, decoder)
                except ContractError as exc:  # the decoders do not know the file: name it and the message
                    if str(exc).startswith(str(self.path)):
                        raise
                    raise ContractError(f"{self.path}: {msg.topic} at t={msg.log_time_ns} ns: {exc}") from None
                while pending:
                    c, parts = next(iter(pending.items()))
                    if not self._complete(c, parts):
                        break
                    pending.popitem(last=False)
                    ready.append((index, c, parts))
                    index += 1
                while len(ready) > DECODE_AHEAD:
                    yield self._frame(*ready.popleft())
            while ready:
                yield self._frame(*ready.popleft())
        for c, parts in pending.items():  # partners missing from the file: emit what there is
            if "rgb" not in parts:
                raise ContractError(f"{self.path}: colour message at t={c} ns could not be read")
            yield self._frame(index, c, parts)
            index += 1

    def _take(self, msg: DecodedMessage, pending: "OrderedDict[int, dict]", need_depth: dict[int, int],
              need_gt: dict[int, list[int]], decoder: ThreadPoolExecutor | None = None) -> None:
        """File one decoded message under the colour frame(s) waiting for it (images as futures of the
        `decoder` thread when one is given)."""
        t = msg.log_time_ns
        if msg.topic == T.COLOR_IMAGE and t in pending:
            where = f"{self.path}: colour at t={t} ns"
            pending[t]["rgb"] = (decoder.submit(decode_color_message, msg.message, where) if decoder
                                 else decode_color_message(msg.message, where))
        elif msg.topic == T.DEPTH_IMAGE and t in need_depth:
            pending[need_depth[t]]["depth"] = decoder.submit(decode_depth, msg.message) if decoder \
                else decode_depth(msg.message)
        elif msg.topic == T.DEPTH_CONFIDENCE and t in need_depth:
            pending[need_depth[t]]["confidence"] = decode_confidence(msg.message)
        elif msg.topic == T.GT_POSE and t in need_gt:
            for c in need_gt.pop(t):
                pending[c]["gt"] = decode_pose(msg.message)
        elif msg.topic == T.INSTANCE_IMAGE and t in self.instances_at and t in pending:
            pending[t]["instances"] = decode_instance_image(msg.message)

    def _complete(self, c: int, parts: dict) -> bool:
        if "rgb" not in parts:
            return False
        if c in self.depth_for and "depth" not in parts:
            return False
        if c in self.depth_for and self.depth_for[c] in self.confidence_at and "confidence" not in parts:
            return False
        if c in self.gt_for and "gt" not in parts:
            return False
        if c in self.instances_at and "instances" not in parts:
            return False
        return True

    def _frame(self, index: int, c: int, parts: dict) -> Frame:
        for key in ("rgb", "depth"):
            if isinstance(parts.get(key), Future):
                self._resolve(c, parts, key)
        intr = self._color_intrinsics_at(c)
        rgb = parts["rgb"]
        if (rgb.shape[1], rgb.shape[0]) != (intr.width, intr.height):
            raise ContractError(f"{self.path}: colour image at t={c} ns is {rgb.shape[1]}x{rgb.shape[0]} but its "
                                f"calibration says {intr.width}x{intr.height}")
        depth = parts.get("depth")
        depth_intr = None
        if depth is not None:
            depth_intr = self._depth_intrinsics_at(c) or intr
            if (depth.shape[1], depth.shape[0]) != (depth_intr.width, depth_intr.height):
                depth_intr = depth_intr.scaled(depth.shape[1], depth.shape[0])
        instances = parts.get("instances")
        frame = Frame(index=index, timestamp_ns=c, rgb=rgb, intrinsics=intr, depth=depth, depth_intrinsics=depth_intr,
                     depth_timestamp_ns=self.depth_for.get(c) if depth is not None else None,
                     color_readout_s=self.color_readout_s, depth_confidence=parts.get("confidence"),
                     gt_T_world_camera=parts.get("gt"),
                     instance_ids=instances, instance_classes=self._classes_at(c) if instances is not None else None,
                     instance_scores=self._scores_at(c) if instances is not None else None)
        if not self._undistort:
            return frame
        try:
            return undistort_frame(frame)
        except ValueError as exc:
            raise ContractError(f"{self.path}: frame at t={c} ns: {exc}") from None

    def _resolve(self, c: int, parts: dict, key: str) -> None:
        """The decoded image in place of its future; a decoder's error names the file and the message."""
        try:
            parts[key] = parts[key].result()
        except ContractError as exc:
            if str(exc).startswith(str(self.path)):
                raise
            t = self.depth_for.get(c, c) if key == "depth" else c
            raise ContractError(f"{self.path}: {T.DEPTH_IMAGE if key == 'depth' else T.COLOR_IMAGE} at t={t} ns: "
                                f"{exc}") from None


_V = TypeVar("_V")


def _latest_at(entries: Sequence[tuple[int, _V]], t: int) -> _V:
    """The value of the last (stamp, value) entry at or before t (the first one if all are later).
    Entries are in log-time order and not empty; a binary search because some writers repeat calibration on
    every frame."""
    k = bisect_right(entries, t, key=lambda entry: entry[0])
    return entries[max(k - 1, 0)][1]
