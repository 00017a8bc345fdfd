"""Write the synthetic recording through the MCAP contract (the only I/O besides write_tum.py).

Per colour frame, at the frame's time: colour calibration (and depth calibration), the GT transform
world -> camera_gt and GT pose, the instance-class table (frame 0 and whenever it changes; with the
noisy segmenter's scores under "scores"), colour (PNG), the instance image (mono16), GT object states,
GT seats, and GT change events at the frames where changes happen. Depth (32FC1 metres, NaN = none;
phone depth at its own size, with confidence) is stamped at its own capture time (the colour time for
the ideal sensor, 2-16 ms later for the kinect sensor); colour frames without depth have none, or are
left out altogether with `drop_unpaired`.
PNG encoding runs on a small thread pool (OpenCV releases the GIL) while the next frame renders.
"""

from __future__ import annotations

import os
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np

from data_schemas import metadata as M
from data_schemas import topics as TOP
from data_schemas.json_messages import (change_events_message, instance_classes_message, object_states_message,
                                        seat_answers_message)
from data_schemas.messages import (calibration, compressed_image, depth_image_metres, frame_transforms, pose_in_frame,
                                   raw_image, CONFIDENCE_ENCODING, INSTANCE_ENCODING)
from data_schemas.read_ahead import ReadAhead
from data_schemas.writer import McapWriter

from ..common import CONVERTER_VERSION, ConversionReport, progress_bar
from .colour_camera import READOUT_S
from .config import EPOCH_NS, SCENE_VERSION, SynthConfig
from .generate import SynthFrame, iter_synthetic_frames
from .script import Timeline
from .sensor_timing import SensorTiming

PNG_LEVEL = 1  # fast; the files are test data, not archives
PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]  # RLE:
# on these flat-shaded textures both faster and smaller than the default filter strategy
PIPELINE_DEPTH = 4  # frames whose PNGs may be encoding while the next ones render


def encode_png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), PNG_PARAMS)
    assert ok, "OpenCV failed to encode a PNG"
    return buf.tobytes()


def frame_counts(config: SynthConfig) -> tuple[int, int]:
    """(colour frames written, of which with depth)."""
    if not config.realistic_sensor:
        return config.frames, config.frames
    timing = SensorTiming(config.frames, config.fps, config.seed)
    paired = sum(timing.has_depth(i) for i in range(config.frames))
    return (paired if config.drop_unpaired else config.frames), paired


def recording_metadata(config: SynthConfig) -> dict[str, str]:
    dw, dh = config.depth_size
    colour, paired = frame_counts(config)
    notes = (f"synthetic assistive scene v{SCENE_VERSION}: seed {config.seed}, {config.frames} frames at {config.fps} Hz, "
             f"colour {config.width}x{config.height}, depth {dw}x{dh}"
             f"{' (phone-like)' if config.phone_depth else ''}; sensor {config.sensor}, masks {config.masks}"
             f"{'; colour frames without depth dropped' if config.drop_unpaired else ''}; ground truth objects, events and seats on "
             f"{TOP.GT_OBJECTS}, {TOP.GT_EVENTS}, {TOP.GT_SEATS}")
    return M.recording_metadata(**{
        M.SOURCE_FORMAT: "synthetic", M.DATASET: "scenevggt synthetic assistive scene",
        M.SEQUENCE: f"assistive_room_v{SCENE_VERSION}_seed{config.seed}", M.CONVERTER: "converters.synthetic",
        M.CONVERTER_VERSION: CONVERTER_VERSION, M.DEPTH_UNITS: M.DEPTH_UNITS_METRES, M.DEPTH_ENCODING: "32FC1",
        M.DEPTH_INVALID: "nan", M.DEPTH_REGISTERED: not config.phone_depth, M.CAMERA_MODEL: "synthetic_pinhole",
        M.DISTORTION_MODEL: "plumb_bob", M.TIME_SOURCE: M.TIME_SOURCE_SYNTHESISED,
        M.TIME_SYNTHESIS: f"{EPOCH_NS} ns + frame_index / {config.fps} Hz, in whole microseconds"
                          + ("; depth 2-16 ms after its colour frame" if config.realistic_sensor else ""),
        M.HAS_GROUNDTRUTH: True, M.HAS_IMU: False, M.COLOR_FRAMES: colour, M.DEPTH_FRAMES: paired,
        M.PAIRED_FRAMES: paired, M.UNPAIRED_COLOR: "dropped" if config.drop_unpaired else "kept",
        M.COLOR_READOUT_S: repr(READOUT_S) if config.realistic_sensor else "0", M.NOTES: notes,
    })


def synthetic_metadata(config: SynthConfig) -> dict[str, str]:
    """The generation parameters (the `synthetic` metadata record): enough to regenerate the file."""
    timeline = Timeline(config.frames)
    values = {k: ("" if v is None else str(v).lower() if isinstance(v, bool) else str(v))
              for k, v in asdict(config).items()}
    values.update(scene_version=SCENE_VERSION, resolution=f"{config.width}x{config.height}",
                  depth_resolution="x".join(map(str, config.depth_size)),
                  effective_depth_noise=repr(config.effective_depth_noise),
                  person_leaves_frame=str(timeline.person_leaves_frame),
                  backpack_moves_frame=str(timeline.backpack_moves_frame))
    return dict(sorted(values.items()))


def _write_frame(writer: McapWriter, f: SynthFrame, png: bytes, config: SynthConfig) -> None:
    t = f.timestamp_ns
    cam = TOP.CAMERA_FRAME
    writer.write(TOP.COLOR_CALIBRATION, calibration(t, cam, f.intrinsics), t)
    writer.write(TOP.DEPTH_CALIBRATION, calibration(t, cam, f.depth_intrinsics), t)
    writer.write(TOP.GT_TF, frame_transforms(t, TOP.GT_WORLD_FRAME, TOP.GT_CAMERA_FRAME, f.T_world_camera), t)
    writer.write(TOP.GT_POSE, pose_in_frame(t, TOP.GT_WORLD_FRAME, f.T_world_camera), t)
    if f.classes_changed or f.instance_scores is not None:
        writer.write(TOP.INSTANCE_CLASSES, instance_classes_message(t, f.instance_classes, f.instance_scores), t)
    if f.depth is not None and f.depth_timestamp_ns == t:  # ideal sensor: the order as before
        writer.write(TOP.DEPTH_IMAGE, depth_image_metres(t, cam, f.depth), t)
        if f.depth_confidence is not None:
            writer.write(TOP.DEPTH_CONFIDENCE, raw_image(t, cam, f.depth_confidence, CONFIDENCE_ENCODING), t)
    writer.write(TOP.COLOR_IMAGE, compressed_image(t, cam, png, "png"), t)
    writer.write(TOP.INSTANCE_IMAGE, raw_image(t, cam, f.instance_ids, INSTANCE_ENCODING), t)
    writer.write(TOP.GT_OBJECTS, object_states_message(t, f.objects), t)
    writer.write(TOP.GT_SEATS, seat_answers_message(t, f.seats), t)
    if f.events:
        writer.write(TOP.GT_EVENTS, change_events_message(t, f.events), t)
    td = f.depth_timestamp_ns
    if f.depth is not None and td != t:  # captured after the colour frame: at its own time
        writer.write(TOP.DEPTH_IMAGE, depth_image_metres(td, cam, f.depth), td)
        if f.depth_confidence is not None:
            writer.write(TOP.DEPTH_CONFIDENCE, raw_image(td, cam, f.depth_confidence, CONFIDENCE_ENCODING), td)


CHANNEL_METADATA = {
    TOP.DEPTH_IMAGE: {"units": "metres", "encoding": "32FC1", "invalid": "nan", "depth": "z along the optical axis"},
    TOP.INSTANCE_IMAGE: {"encoding": "mono16", "meaning": "instance id per pixel, 0 = structure / none",
                         "classes": TOP.INSTANCE_CLASSES},
}


def generate_synthetic_mcap(path: str | os.PathLike, config: SynthConfig = SynthConfig(), force: bool = False,
                            compression: str = "lz4", threads: int = 0) -> ConversionReport:
    """Render the scene and write it as an MCAP of the contract; atomic (nothing at `path` on failure)."""
    path = Path(path)
    report = ConversionReport(output=path)
    timeline = Timeline(config.frames)
    bar = progress_bar(config.frames, "synth")
    pending: deque[tuple[SynthFrame, Future]] = deque()
    with ThreadPoolExecutor(max_workers=2) as pool, \
            McapWriter(path, recording_metadata(config), force=force, compression=compression,
                       channel_metadata=CHANNEL_METADATA) as writer:
        writer.add_metadata(TOP.SYNTHETIC_METADATA, synthetic_metadata(config))

        def drain(limit: int) -> None:
            while len(pending) > limit:
                frame, png = pending.popleft()
                _write_frame(writer, frame, png.result(), config)
                bar.update(1)

        try:
            for frame in ReadAhead(iter_synthetic_frames(config, threads=threads), 2, name="synth-render"):
                if frame.depth is None and config.drop_unpaired:
                    bar.update(1)
                    continue
                pending.append((frame, pool.submit(encode_png, frame.rgb)))
                drain(PIPELINE_DEPTH)
            drain(0)
        finally:
            bar.close()
    report.frames, report.pairs = frame_counts(config)
    report.duration_s = (config.timestamp_ns(config.frames - 1) - config.timestamp_ns(0)) / 1e9
    p, b = timeline.person_leaves_frame, timeline.backpack_moves_frame
    report.notes.append(f"seed {config.seed}, colour {config.width}x{config.height}, depth "
                        f"{'x'.join(map(str, config.depth_size))}{' phone-like' if config.phone_depth else ''}, "
                        f"sensor {config.sensor}, masks {config.masks}")
    if report.frames != report.pairs:
        report.notes.append(f"{report.frames - report.pairs} colour frames without depth (kept colour-only)")
    report.notes.append("changes: person 7 leaves chair 1 at frame "
                        f"{p if p is not None else '- (too few frames)'}, backpack 9 moves chair 3 -> 4 at frame "
                        f"{b if b is not None else '- (too few frames)'}")
    return report.finish()
