"""Rebuild a readable, indexed MCAP from a truncated or damaged one (e.g. a recorder's `.partial`).

The file is read record by record with mcap's StreamReader (which needs no summary); every chunk that is
complete and passes its CRC is kept, with the schemas, channels, metadata and attachments seen on the
way; reading stops at the first record that runs past the end of the file. Messages are copied
byte for byte (same channel, times and sequence numbers) into a new file written through a temporary
name, and a `recovery` metadata record says what was kept and what was lost.
"""

from __future__ import annotations

import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import (Attachment, Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from data_schemas import topics as T
from data_schemas.atomic import AtomicOutput, same_file
from data_schemas.reader import MCAP_MAGIC

from .errors import RecoveryError

LIBRARY = "scenevggt-recover"
_COMPRESSION = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}


class _CountingReader:
    """Tracks how far reading got, and whether a read came up short (the record it belongs to is cut)."""

    def __init__(self, f) -> None:
        self._f = f
        self.position = 0
        self.short = False

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        if n is not None and n >= 0 and len(data) < n:
            self.short = True
        self.position += len(data)
        return data

    def readable(self) -> bool:
        return True


@dataclass
class RecoveryReport:
    source: Path
    output: Path
    complete: bool  # the input had a footer: nothing was lost
    chunks_kept: int = 0
    chunks_discarded: int = 0  # failed CRC / did not decompress
    messages: dict[str, int] = field(default_factory=dict)
    last_good_ns: dict[str, int] = field(default_factory=dict)
    bytes_total: int = 0
    bytes_read_ok: int = 0  # end of the last complete record
    bytes_discarded: int = 0  # the cut-off tail plus damaged chunks
    metadata_records: int = 0
    attachments: int = 0
    stop_reason: str = ""

    @property
    def total_messages(self) -> int:
        return sum(self.messages.values())

    @property
    def last_good_time_ns(self) -> int | None:
        return max(self.last_good_ns.values()) if self.last_good_ns else None

    def as_metadata(self) -> dict[str, str]:
        return {"source_name": self.source.name, "input_complete": str(self.complete).lower(),
                "chunks_kept": str(self.chunks_kept), "chunks_discarded": str(self.chunks_discarded),
                "messages_per_topic": json.dumps(dict(sorted(self.messages.items()))),
                "last_good_ns_per_topic": json.dumps(dict(sorted(self.last_good_ns.items()))),
                "last_good_time_ns": str(self.last_good_time_ns if self.last_good_time_ns is not None else ""),
                "bytes_total": str(self.bytes_total), "bytes_discarded": str(self.bytes_discarded),
                "stop_reason": self.stop_reason}

    def text(self) -> str:
        lines = [f"recovered {self.total_messages} messages from {self.chunks_kept} complete chunks of {self.source} "
                 f"-> {self.output}"]
        for topic in sorted(self.messages):
            lines.append(f"  {topic}: {self.messages[topic]} messages, last at {self.last_good_ns[topic]} ns")
        t = self.last_good_time_ns
        lines.append(f"  last good time: {t} ns ({t / 1e9:.3f} s)" if t is not None else "  last good time: none")
        if self.complete:
            lines.append("  the input was complete (it had a footer): nothing was lost")
        else:
            lines.append(f"  lost: {self.bytes_discarded} of {self.bytes_total} bytes "
                         f"({self.chunks_discarded} damaged chunks; {self.stop_reason})")
        return "\n".join(lines)


def _scan(path: Path):
    """Yield top-level records up to the first incomplete one; the reader tells how far it got."""
    f = open(path, "rb")
    counting = _CountingReader(f)
    reader = StreamReader(counting, emit_chunks=True, validate_crcs=False, record_size_limit=None)
    state = {"stop": "end of file inside a record", "good_end": len(MCAP_MAGIC)}
    try:
        for record in reader.records:
            if counting.short:
                break
            state["good_end"] = counting.position
            yield record, state
        else:
            state["stop"] = "footer reached"
    except (McapError, struct.error, ValueError, EOFError, UnicodeDecodeError, MemoryError) as exc:
        state["stop"] = f"unreadable record after byte {state['good_end']} ({type(exc).__name__})"
    finally:
        f.close()
    yield None, state  # not inside `finally`: a generator closed early must not yield again


class _Copier:
    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self._schema_ids: dict[int, int] = {}
        self._channel_ids: dict[int, int] = {}

    def see(self, record) -> None:
        if isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            self.channels.setdefault(record.id, record)

    def message(self, msg: Message, report: RecoveryReport) -> bool:
        channel = self.channels.get(msg.channel_id)
        if channel is None:
            return False  # its channel record was in a lost chunk
        if msg.channel_id not in self._channel_ids:
            sid = 0
            if channel.schema_id:
                schema = self.schemas.get(channel.schema_id)
                if schema is None:
                    return False
                if channel.schema_id not in self._schema_ids:
                    self._schema_ids[channel.schema_id] = self.writer.register_schema(schema.name, schema.encoding,
                                                                                      schema.data)
                sid = self._schema_ids[channel.schema_id]
            self._channel_ids[msg.channel_id] = self.writer.register_channel(channel.topic, channel.message_encoding,
                                                                             sid, dict(channel.metadata))
        self.writer.add_message(self._channel_ids[msg.channel_id], msg.log_time, msg.data, msg.publish_time,
                                msg.sequence)
        topic = channel.topic
        report.messages[topic] = report.messages.get(topic, 0) + 1
        report.last_good_ns[topic] = max(report.last_good_ns.get(topic, msg.log_time), msg.log_time)
        return True


def recover(broken: str | os.PathLike, fixed: str | os.PathLike, *, force: bool = False,
            compression: str = "lz4") -> RecoveryReport:
    broken, fixed = Path(broken), Path(fixed)
    if not broken.is_file():
        raise RecoveryError(f"{broken}: no such file")
    with open(broken, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise RecoveryError(f"{broken}: not an MCAP file (bad magic bytes): nothing to recover")
    if broken.resolve() == fixed.resolve() or same_file(broken, fixed):
        raise RecoveryError(f"{fixed}: the output must differ from the broken input")
    report = RecoveryReport(broken, fixed, complete=False, bytes_total=broken.stat().st_size)
    out = AtomicOutput(fixed, force=force)
    try:
        with open(out.tmp_path, "wb") as fo:
            writer = Writer(fo, compression=_COMPRESSION[compression], enable_crcs=True, enable_data_crcs=True)
            writer.start(profile="", library=LIBRARY)
            copier = _Copier(writer)
            damaged_bytes = 0
            state = {}
            for record, state in _scan(broken):  # noqa: B007 - the last state is read after the loop
                if record is None:
                    break
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except (McapError, struct.error, ValueError, EOFError, RuntimeError, UnicodeDecodeError):
                        report.chunks_discarded += 1
                        damaged_bytes += len(record.data)
                        continue
                    report.chunks_kept += 1
                    for r in inner:
                        if isinstance(r, Message):
                            copier.message(r, report)
                        else:
                            copier.see(r)
                elif isinstance(record, Message):
                    copier.message(record, report)
                elif isinstance(record, (Schema, Channel)):
                    copier.see(record)
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                    report.metadata_records += 1
                elif isinstance(record, Attachment):
                    writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                          record.data)
                    report.attachments += 1
                elif isinstance(record, DataEnd):
                    pass
                elif isinstance(record, Footer):
                    report.complete = True
            report.stop_reason = state.get("stop", "")
            report.bytes_read_ok = state.get("good_end", 0)
            report.bytes_discarded = 0 if report.complete else report.bytes_total - report.bytes_read_ok + damaged_bytes
            if report.total_messages == 0:
                raise RecoveryError(f"{broken}: no complete chunk with messages found ({report.stop_reason}); "
                                    f"nothing to recover")
            t = min(report.last_good_ns.values())
            values = report.as_metadata()
            writer.add_metadata(T.RECOVERY_METADATA, values)
            writer.add_attachment(t, t, f"{T.RECOVERY_METADATA}.json", "application/json",
                                  json.dumps(values, sort_keys=True, indent=1).encode())
            writer.finish()
        out.commit()
    except OSError as exc:  # a full disk, a folder that went away: the file and the reason, nothing left behind
        out.discard()
        raise RecoveryError(f"{fixed}: cannot write the recovered file ({exc.strerror or exc})") from None
    except BaseException:
        out.discard()
        raise
    return report
