"""Segment a recording once and write a copy with an instance channel (the I/O behind `scenevggt segment`).

Every input message is copied as it is, in log-time order; an instance channel already in the input is
replaced. Each colour frame gets, at its own time, a mono16 instance image (frame-local ids 1..N, 0 =
none; overlaps resolved smaller-on-top as in the semantic stage) and the instance-class table with each
instance's segmenter score (so a replay weighs the recorded masks' class votes as live ones). Output is
atomic: nothing appears at the target unless the whole file was written.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.json_messages import instance_classes_message
from data_schemas.messages import INSTANCE_ENCODING, raw_image
from data_schemas.reader import McapFile
from data_schemas.writer import McapWriter
from scenevggt.errors import OutputError, PipelineError

from scenevggt.semantics.config import SemanticsConfig
from scenevggt.semantics.masks import label_image
from scenevggt.semantics.segmenter import Segmenter

_REPLACED = {T.INSTANCE_IMAGE, T.INSTANCE_CLASSES}


@dataclass
class SegmentReport:
    frames: int = 0
    instances: int = 0
    copied_messages: int = 0
    skipped_topics: set[str] = field(default_factory=set)
    duration_s: float = 0.0
    output: str = ""

    def text(self) -> str:
        lines = [f"wrote {self.output}: {self.frames} frames segmented, {self.instances} instances, "
                 f"{self.copied_messages} input messages copied ({self.duration_s:.1f} s)"]
        if self.skipped_topics:
            lines.append("not copied (not part of the MCAP contract): " + ", ".join(sorted(self.skipped_topics)))
        return "\n".join(lines)


def instance_image(masks, shape: tuple[int, int]) -> tuple[np.ndarray, dict[int, str], dict[int, float]]:
    """uint16 label image (ids 1..N in mask order), {id: class} and {id: score}."""
    labels = label_image(masks, shape)
    if len(masks) > 65535:
        raise PipelineError(f"{len(masks)} instances in one frame do not fit a mono16 instance image")
    return (labels.astype(np.uint16), {i + 1: m.class_name for i, m in enumerate(masks)},
            {i + 1: float(m.score) for i, m in enumerate(masks)})


def segment_recording(input_path: str | os.PathLike, output_path: str | os.PathLike, segmenter: Segmenter,
                      config: SemanticsConfig, *, force: bool = False, compression: str = "lz4",
                      progress: bool = True) -> SegmentReport:
    if segmenter is None:
        raise PipelineError("segment: no segmenter configured (choose --segmenter yolo or recorded)")
    if os.path.abspath(input_path) == os.path.abspath(output_path):
        raise OutputError(f"{output_path}: the output must not be the input")
    source = McapFile(input_path)
    frames = FrameSource(input_path, load_depth=False, load_instances=segmenter.name == "recorded")
    meta = dict(frames.metadata)
    note = f"instances: scenevggt segment --segmenter {segmenter.name}"
    if segmenter.name == "yolo":
        note += f" (weights {os.path.basename(config.yolo_weights)}, conf {config.yolo_conf}, iou {config.yolo_iou})"
    meta["notes"] = f"{meta['notes']}; {note}" if meta.get("notes") else note
    report = SegmentReport(output=str(output_path))
    t0 = time.perf_counter()
    frame_iter = iter(frames)
    bar = None
    if progress:
        from converters.progress import progress_bar

        bar = progress_bar(len(frames), "segment")  # draws on a terminal only
    try:
        with McapWriter(output_path, meta, force=force, compression=compression) as writer:
            for msg in source.messages(None):
                if msg.topic in _REPLACED:
                    continue
                if msg.topic not in T.TOPICS:
                    report.skipped_topics.add(msg.topic)
                    continue
                writer.write(msg.topic, msg.message, msg.log_time_ns, msg.publish_time_ns)
                report.copied_messages += 1
                if msg.topic != T.COLOR_IMAGE:
                    continue
                frame = next(frame_iter, None)
                while frame is not None and frame.timestamp_ns < msg.log_time_ns:
                    frame = next(frame_iter, None)
                if frame is None or frame.timestamp_ns != msg.log_time_ns:
                    raise PipelineError(f"{source.path}: colour message at t={msg.log_time_ns} ns has no frame")
                masks = segmenter.segment(frame)
                ids, classes, scores = instance_image(masks, frame.rgb.shape[:2])
                t = frame.timestamp_ns
                writer.write(T.INSTANCE_CLASSES, instance_classes_message(t, classes, scores), t)
                writer.write(T.INSTANCE_IMAGE, raw_image(t, T.CAMERA_FRAME, ids, INSTANCE_ENCODING), t)
                report.frames += 1
                report.instances += len(masks)
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    report.duration_s = time.perf_counter() - t0
    return report
