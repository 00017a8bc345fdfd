"""What is in an MCAP and what is wrong with it: channels, rates, calibration, metadata, warnings.

Used by `scenevggt info`; one pass over the file without decoding image payloads. Works on files from
any writer and on files without a summary (crashed recordings), which it reads as far as it can.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field

import numpy as np

from . import metadata as M
from . import topics as T
from .association import associate
from .errors import ContractError, McapFormatError
from .messages import decode_calibration
from .reader import McapFile

GAP_FACTOR = 5.0  # a gap is an interval over GAP_FACTOR x the channel's median interval ...
GAP_MIN_S = 0.1  # ... and longer than this
DEPTH_PAIR_DT_NS = 20_000_000


@dataclass
class ChannelReport:
    topic: str
    schema: str
    message_encoding: str
    count: int
    rate_hz: float | None
    start_ns: int | None
    end_ns: int | None
    median_interval_s: float | None
    max_gap_s: float | None
    metadata: dict[str, str]


@dataclass
class InspectReport:
    path: str
    size_bytes: int
    library: str
    profile: str
    has_summary: bool
    truncated: bool
    message_count: int
    start_ns: int | None
    end_ns: int | None
    channels: list[ChannelReport] = field(default_factory=list)
    calibrations: dict[str, dict] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:  # no messages (both are set by the first one)
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        out = asdict(self)
        out["duration_s"] = self.duration_s
        return out


def _s(ns: int | None) -> str:
    return "?" if ns is None else f"{ns / 1e9:.6f}"


def inspect_mcap(path: str | os.PathLike) -> InspectReport:
    f = McapFile(path)
    header = f.header()
    scan = f.scan(keep_stamps=[T.COLOR_IMAGE, T.DEPTH_IMAGE])
    topics = scan.topics
    report = InspectReport(
        path=str(f.path), size_bytes=f.path.stat().st_size, library=header.library, profile=header.profile,
        has_summary=f.has_summary, truncated=f.truncated, message_count=sum(t.count for t in topics.values()),
        start_ns=min((t.start_ns for t in topics.values() if t.start_ns is not None), default=None),
        end_ns=max((t.end_ns for t in topics.values() if t.end_ns is not None), default=None),
        attachments=f.attachment_names())
    warnings = report.warnings
    if not f.has_summary:
        why = "the file is truncated (no footer)" if f.truncated else "the writer wrote no summary"
        warnings.append(f"no summary section: {why}, so there is no index (slow seeks, possibly lost data at the "
                        f"end); run `scenevggt recover {f.path}` to rebuild it")
    if scan.error:
        warnings.append(scan.error)

    for name in sorted(topics):
        t = topics[name]
        median = t.median_interval_ns
        report.channels.append(ChannelReport(
            topic=name, schema=t.schema_name, message_encoding=t.message_encoding, count=t.count, rate_hz=t.rate_hz,
            start_ns=t.start_ns, end_ns=t.end_ns, median_interval_s=None if median is None else median / 1e9,
            max_gap_s=t.max_gap_ns / 1e9 if t.count > 1 else None, metadata=t.metadata))
        if t.backwards:
            warnings.append(f"{name}: non-monotonic log times ({t.backwards} messages earlier than the message "
                            f"before them)")
        if t.duplicates:
            warnings.append(f"{name}: {t.duplicates} duplicate log times")
        if median and t.count >= 3 and t.max_gap_ns > max(GAP_FACTOR * median, GAP_MIN_S * 1e9):
            warnings.append(f"{name}: gap of {t.max_gap_ns / 1e9:.3f} s before t={_s(t.max_gap_at_ns)} "
                            f"(median interval {median / 1e9:.4f} s)")
    if scan.file_order_backwards and not any(t.backwards for t in topics.values()):
        warnings.append(f"messages are not written in log-time order across channels ({scan.file_order_backwards} "
                        f"steps back); strict validators report NON_MONOTONIC_LOG_TIME")

    summary = f.summary
    if summary is not None and summary.statistics is not None:
        counts = summary.statistics.channel_message_counts
        for cid, channel in summary.channels.items():
            seen = topics[channel.topic].count if channel.topic in topics else 0
            if counts.get(cid, seen) != seen and not scan.error:
                warnings.append(f"{channel.topic}: statistics say {counts[cid]} messages, the file holds {seen}")

    _check_rgbd(report, topics, scan.stamps)
    _read_calibrations(f, report)
    report.metadata = f.metadata()
    recording = report.metadata.get(T.RECORDING_METADATA)
    if recording is None:
        if T.REPLAY_METADATA in report.metadata:  # a replay output: scenevggt wrote it, it is no recording
            return report
        warnings.append(f"no '{T.RECORDING_METADATA}' metadata record (not written by a scenevggt converter or "
                        f"recorder): source, units and camera model are unknown")
    else:
        missing = M.missing_keys(recording)
        if missing:
            warnings.append(f"'{T.RECORDING_METADATA}' metadata lacks {', '.join(missing)}")
    return report


def _check_rgbd(report: InspectReport, topics: dict, stamps: dict[str, list[int]]) -> None:
    warnings = report.warnings
    if T.COLOR_IMAGE not in topics:
        if T.DEPTH_IMAGE in topics:
            warnings.append(f"no colour channel {T.COLOR_IMAGE}: replay has no frames to feed")
        return
    if T.COLOR_CALIBRATION not in topics:
        warnings.append(f"no colour calibration channel {T.COLOR_CALIBRATION}: intrinsics unknown")
    if T.DEPTH_IMAGE not in topics:
        warnings.append(f"missing depth: no depth channel {T.DEPTH_IMAGE} (colour only)")
        return
    color = np.array(sorted(stamps.get(T.COLOR_IMAGE, [])), dtype=np.int64)
    depth = np.array(sorted(stamps.get(T.DEPTH_IMAGE, [])), dtype=np.int64)
    pairs = len(associate(color, depth, DEPTH_PAIR_DT_NS))
    if pairs < len(color):
        warnings.append(f"missing depth: {len(color) - pairs} of {len(color)} colour frames have no depth image "
                        f"within {DEPTH_PAIR_DT_NS / 1e6:.0f} ms")


def _read_calibrations(f: McapFile, report: InspectReport) -> None:
    wanted = [c.topic for c in report.channels if c.schema.endswith("CameraCalibration")]
    if not wanted:
        return
    found: dict[str, dict] = {}
    try:
        messages = f.messages(wanted)
        for msg in messages:
            if msg.topic not in found:
                intr = decode_calibration(msg.message)
                found[msg.topic] = {"frame_id": msg.message.frame_id, **asdict(intr),
                                    "distortion": list(intr.distortion)}
            if len(found) == len(wanted):
                messages.close()
                break
    except (McapFormatError, ContractError) as exc:
        report.warnings.append(f"calibration unreadable: {exc}")
    report.calibrations = found


def format_report(report: InspectReport) -> str:
    lines = [f"{report.path}: {report.size_bytes / 1e6:.1f} MB, library {report.library or '?'}"
             + (f", profile {report.profile}" if report.profile else ""),
             f"  summary: {'yes' if report.has_summary else 'NO'}, messages {report.message_count}, "
             f"time {_s(report.start_ns)} -> {_s(report.end_ns)} ({report.duration_s:.3f} s)"]
    lines.append("channels:")
    width = max((len(c.topic) for c in report.channels), default=10)
    swidth = max((len(c.schema) for c in report.channels), default=10)
    for c in report.channels:
        rate = f"{c.rate_hz:8.2f} Hz" if c.rate_hz is not None else "       - Hz"
        lines.append(f"  {c.topic:<{width}}  {c.schema:<{swidth}}  {c.count:>7} msgs  {rate}  "
                     f"{_s(c.start_ns)} -> {_s(c.end_ns)}")
    if report.calibrations:
        lines.append("calibration:")
        for topic, cal in report.calibrations.items():
            dist = " ".join(f"{d:g}" for d in cal["distortion"])
            lines.append(f"  {topic} ({cal['frame_id']}): {cal['width']}x{cal['height']} fx {cal['fx']:g} "
                         f"fy {cal['fy']:g} cx {cal['cx']:g} cy {cal['cy']:g}, {cal['distortion_model']} [{dist}]")
    if report.metadata:
        lines.append("metadata:")
        for name, values in sorted(report.metadata.items()):
            lines.append(f"  {name}:")
            lines += [f"    {k}: {v}" for k, v in sorted(values.items())]
    if report.attachments:
        lines.append("attachments: " + ", ".join(report.attachments))
    if report.warnings:
        lines.append("warnings:")
        lines += [f"  - {w}" for w in report.warnings]
    else:
        lines.append("warnings: none")
    return "\n".join(lines)
