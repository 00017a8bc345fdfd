"""Masks read from the recording's instance channel (synthetic ground truth or a `scenevggt segment` pass).

The recorded ids are treated as frame-local labels: identity over time is the tracker's job, never the
recording's, so the same code path runs on YOLO output and on ground truth. A mask's score is the recorded
segmenter's confidence (the instance-classes message's "scores"), so the score-weighted class votes weigh
recorded masks as they weigh live ones; a recording without scores (exact masks) gives every mask 1.0.
"""

from __future__ import annotations

import numpy as np

from data_schemas import topics as T
from data_schemas.records import Frame
from scenevggt.errors import PipelineError

from .masks import InstanceMask


class RecordedSegmenter:
    name = "recorded"

    def __init__(self, classes: list[str] | None = None) -> None:
        self.classes = set(classes) if classes else None

    def segment(self, frame: Frame) -> list[InstanceMask]:
        if frame.instance_ids is None:
            raise PipelineError(f"segmenter 'recorded': frame {frame.index} (t={frame.timestamp_ns} ns) has no "
                                f"instance image; the recording needs a {T.INSTANCE_IMAGE} channel (run "
                                f"`scenevggt segment` first, or choose another segmenter)")
        ids = frame.instance_ids
        if ids.shape[:2] != frame.rgb.shape[:2]:
            raise PipelineError(f"segmenter 'recorded': frame {frame.index} instance image is "
                                f"{ids.shape[1]}x{ids.shape[0]}, colour is {frame.rgb.shape[1]}x{frame.rgb.shape[0]}")
        classes = frame.instance_classes or {}
        scores = frame.instance_scores or {}
        out = []
        # only ids with a class can take part in class-consistent tracking, so only those are looked for (in
        # id order); the compare is made in the image's own dtype, which costs a tenth of a histogram
        top = np.iinfo(ids.dtype).max if ids.dtype.kind in "ui" else None
        for value in sorted(classes):
            name = classes[value]
            if value <= 0 or (top is not None and value > top):
                continue
            if self.classes is not None and name not in self.classes:
                continue
            mask = ids == ids.dtype.type(value)
            area = int(np.count_nonzero(mask))
            if area:
                out.append(InstanceMask(mask, name, float(scores.get(int(value), 1.0)), _area=area))
        return out
