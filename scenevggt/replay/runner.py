"""Replay one recording through a pipeline into an output MCAP, deterministically.

Lockstep (the one pipeline loop, `recorders.run_loop.drive`): each frame is fed after the previous one returned, so the output depends only on the input,
the config and the weights — never on speed. Output log times are data times (per-frame messages: the
frame's capture time; per-block: the block's last frame time). Only the diagnostics channel carries
wall-clock numbers.

Interruption (Ctrl-C): the first Ctrl-C lets the frame in progress finish (a second one stops at once);
then the work done so far is finished into a valid MCAP marked `complete=false` and
kept ONLY beside the target, as `<target stem>.incomplete.mcap`; nothing appears at the target itself,
so a target path always holds a complete replay. Any other error leaves no output at all.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import threading
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from data_schemas import topics as T
from data_schemas.atomic import same_file
from data_schemas.frames import FrameSource
from data_schemas.outputs import ObjectSceneEncoder, ViewerChannels, write_block_result
from data_schemas.reader import McapFile
from data_schemas.writer import McapWriter
from recorders.pacing import Pacer
from recorders.run_loop import announced, drive
from scenevggt.config import PipelineConfig
from scenevggt.errors import InputError, OutputError
from scenevggt.eval.alignment_export import groundtruth_fit
from scenevggt.pipeline.interface import Pipeline

from .config_args import built_in_factory
from .determinism import apply_determinism
from .input_copy import InputCopier
from .options import ReplayOptions
from .provenance import code_version, file_sha256, git_commit, pipeline_name, weights_digest

METADATA_FORMAT = "1"


@dataclass
class ReplaySummary:
    output: Path  # where the file is: the target, or the .incomplete.mcap when interrupted
    complete: bool
    frames_total: int
    frames_processed: int
    blocks: int
    messages: int
    wall_s: float
    lateness_ns: list[int] = field(default_factory=list)  # per frame, --rate > 0 only

    @property
    def fps(self) -> float:
        return self.frames_processed / self.wall_s if self.wall_s > 0 else 0.0


def incomplete_path(target: str | os.PathLike) -> Path:
    target = Path(target)
    stem = target.name[:-5] if target.name.endswith(".mcap") else target.name
    return target.with_name(f"{stem}.incomplete.mcap")


def check_target(target: Path, input_path: Path, force: bool) -> None:
    """The output path is usable: not a folder, not there (unless force), not the input, in an existing folder."""
    if target.is_dir():
        raise OutputError(f"{target}: is a directory, expected an output file path")
    if target.exists() and not force:
        raise OutputError(f"{target}: output already exists (use --force to overwrite)")
    if target.exists() and (target.resolve() == input_path.resolve() or same_file(target, input_path)):
        raise OutputError(f"{target}: the output would overwrite the input")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{target}: output folder {parent} does not exist")


def open_source(input_path: Path, options: ReplayOptions) -> FrameSource:
    """The input's frames within the bounds; a truncated file is refused (recover it first)."""
    probe = McapFile(input_path)  # clear errors: missing, not an MCAP, corrupt summary
    if probe.truncated:
        raise InputError(f"{input_path}: truncated MCAP (no footer: the writer did not finish); "
                         f"run `scenevggt recover` on it first")
    start_ns = end_ns = None
    if options.start is not None or options.end is not None:
        first = None
        if T.COLOR_IMAGE in probe.topics():
            first = next((m.log_time_ns for m in probe.messages([T.COLOR_IMAGE])), None)
        first = first or 0
        if options.start is not None:
            start_ns = options.start.resolve(first)
        if options.end is not None:
            end_ns = options.end.resolve(first) - 1  # [start, end): FrameSource's end bound is inclusive
    source = FrameSource(input_path, start_ns=start_ns, end_ns=end_ns, every=options.every,
                         load_depth=options.load_depth, load_instances=options.load_instances, undistort=True)
    if len(source) == 0:
        raise InputError(f"{input_path}: no colour frames in the selected range")
    return source


def check_backend_inputs(input_path: Path, source: FrameSource, config: PipelineConfig, announce: bool) -> None:
    """What the backend cannot use, found before the first frame: no depth at all for `rgbd`.

    Colour frames without depth are fine (tracked photometrically, listed in the diagnostics); their
    count is said once up front.
    """
    if config.geometry.backend != "rgbd":
        return
    paired = sum(1 for t in source.color_ns if int(t) in source.depth_for)
    if paired == 0:
        raise InputError(f"{input_path}: the rgbd backend needs sensor depth, but none of its {len(source)} colour "
                         f"frames has a depth image within {source.depth_max_dt_ns / 1e9:g} s; "
                         f"use --backend vggt for RGB-only input")
    if announce and paired < len(source):
        print(f"replay: {len(source) - paired} of {len(source)} colour frames have no depth; they are tracked "
              f"photometrically and listed in the diagnostics (geometry.colour_only_frames)", file=sys.stderr)


def replay_metadata(config: PipelineConfig, options: ReplayOptions, input_path: Path, input_digest: str,
                    pipeline: Any, source: FrameSource) -> dict[str, str]:
    meta = {
        "format": METADATA_FORMAT,
        "complete": "false",
        "config": config.to_json(),
        "code_version": code_version(),
        "git_commit": git_commit(),
        "input_name": input_path.name,
        "input_sha256": input_digest,
        "input_recording": json.dumps(source.metadata, sort_keys=True),
        "weights_sha256": weights_digest(pipeline),
        "pipeline": pipeline_name(pipeline),
        "frames_total": str(len(source)),
        "first_frame_ns": str(int(source.color_ns[0])),
        "last_frame_ns": str(int(source.color_ns[-1])),
    }
    meta.update({f"option.{k}": v for k, v in options.describe().items()})
    return meta


def _progress(total: int, enabled: bool):
    from converters.progress import progress_bar

    return progress_bar(total, "replay", requested=enabled, smoothing=0.1)  # terminal only; the CLI sums up


class _StopRequest:
    """First SIGINT (or SIGTERM): ask the loop to stop after the current frame; second: KeyboardInterrupt at once.

    Only installs itself in the main thread (signal handlers cannot be set elsewhere)."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, object] = {}

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\nreplay: interrupted, finishing the current frame (Ctrl-C again to stop now)", file=sys.stderr)

    def __enter__(self) -> "_StopRequest":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)


def replay(input_path: str | os.PathLike, output_path: str | os.PathLike, config: PipelineConfig,
           options: ReplayOptions | None = None, *, pipeline: Pipeline | None = None,
           pipeline_factory: Callable[[PipelineConfig], Pipeline] | None = None) -> ReplaySummary:
    """Run the replay; raises ScenevggtError subclasses for bad input / output paths.

    `pipeline` (an object) or `pipeline_factory(config)` override the real pipeline (tests, suites);
    otherwise the built-in factory (`config_args.built_in_factory`) is imported here, lazily.
    """
    options = options or ReplayOptions()
    options.validate()
    input_path, target = Path(input_path), Path(output_path)
    check_target(target, input_path, options.force)
    source = open_source(input_path, options)
    if pipeline is None and pipeline_factory is None:
        check_backend_inputs(input_path, source, config, options.progress)
    apply_determinism(config)
    if pipeline is None:
        pipeline = (pipeline_factory or built_in_factory())(config)
    metadata = replay_metadata(config, options, input_path, file_sha256(input_path), pipeline, source)
    staging = incomplete_path(target)
    described = getattr(pipeline, "POSE_DESCRIPTION", {})  # the file itself says which pose is which
    channel_metadata = {topic: {"meaning": described[key]} for topic, key in
                        ((T.POSE_RAW, "pose_raw"), (T.POSE_SMOOTHED, "pose_smoothed"), (T.POSE_FINAL, "pose_final"))
                        if key in described}
    writer = McapWriter(staging, metadata, metadata_name=T.REPLAY_METADATA, force=True,
                        compression=options.compression, channel_metadata=channel_metadata)
    scene = ObjectSceneEncoder()
    viewer = ViewerChannels()
    copier = InputCopier(source.file, int(source.color_ns[0]), int(source.color_ns[-1])) if options.with_input else None
    before_frame = (lambda t: copier.write_until(writer, t)) if copier else None
    pacer = Pacer(options.rate)
    lateness: list[int] = []
    frames = blocks = messages = 0
    complete = False
    started = time.perf_counter()
    block_started = started
    block_lateness: list[int] = []

    def emit(result) -> None:
        nonlocal blocks, messages, block_started, block_lateness
        now = time.perf_counter()
        extra = {"replay.block_wall_s": now - block_started, "replay.frames_done": frames,
                 "replay.fps": frames / (now - started) if now > started else 0.0,
                 "replay.max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
        if block_lateness:
            extra["replay.lateness_median_ms"] = statistics.median(block_lateness) / 1e6
            extra["replay.lateness_max_ms"] = max(block_lateness) / 1e6
        messages += write_block_result(writer, result, scene, topics=set(options.outputs), before_frame=before_frame,
                                       extra_diagnostics=extra, viewer=viewer)
        blocks += 1
        block_started, block_lateness = now, []

    bar = _progress(len(source), options.progress)
    stop = _StopRequest()

    def paced(frames_in):
        """The source's frames, each when due, its input copied and its ground truth kept; a stop request
        ends the run between frames (before `finish`)."""
        for frame in frames_in:
            if stop.requested:
                raise KeyboardInterrupt
            late = pacer.wait(frame.timestamp_ns)
            if pacer.active:
                lateness.append(late)
                block_lateness.append(late)
            if copier:
                copier.take(frame)
            viewer.add_ground_truth(frame.timestamp_ns, frame.gt_T_world_camera)
            yield frame
        if stop.requested:
            raise KeyboardInterrupt

    def pushed(_frame) -> None:
        nonlocal frames
        frames += 1
        bar.update(1)

    try:
        try:
            # Unpaced, the frames are read a block ahead and announced to the pipeline, which starts tracking them
            # while it maps and writes the block before; paced, each frame waits until it is due.
            with stop, announced(pipeline, source, 0 if pacer.active else config.geometry.block_size) as frames_in:
                drive(pipeline, paced(frames_in), emit, pushed=pushed)
            complete = True
        except KeyboardInterrupt:
            complete = False
        if copier:
            copier.write_until(writer, None)
        fit = groundtruth_fit(viewer.matched_poses())
        final = getattr(pipeline, "final_trajectory", None)
        final_poses = final() if final is not None else []
        for topic, message, t in viewer.final_messages(set(options.outputs), *(fit or (None, ())),
                                                       final_poses=final_poses):
            writer.write(topic, message, t)
        writer.metadata.update({"complete": str(complete).lower(), "frames_processed": str(frames),
                                "blocks": str(blocks)})
        writer.close()
    except BaseException:
        writer.abort()
        raise
    finally:
        bar.close()
    out = staging
    if complete:
        os.replace(staging, target)
        out = target
    return ReplaySummary(out, complete, len(source), frames, blocks, writer.message_count,
                         time.perf_counter() - started, lateness)
