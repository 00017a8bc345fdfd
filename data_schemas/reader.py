"""Read any MCAP (ours or another writer's): decoded messages in log-time order, and typed `Frame`s."""

from __future__ import annotations

import heapq
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Generator, Iterable, Iterator

import mcap.stream_reader as _mcap_stream_reader
import numpy as np
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.summary import Summary
from mcap.records import Channel, ChunkIndex, Header, MessageIndex, Schema
from mcap.stream_reader import StreamReader

from .errors import ContractError, McapFormatError
from .json_messages import decode_json
from .protobuf_classes import PROTOBUF_CLASSES

MCAP_MAGIC = b"\x89MCAP0\r\n"
_MAX_INTERVALS = 100_000  # bounded memory for the median interval of long channels
_REORDER_MESSAGES = 4096  # reorder buffer for files without an index: at most this many messages ...
_REORDER_BYTES = 64 * 1024 * 1024  # ... and this many payload bytes held
# What a damaged file makes the library raise: its own errors, short reads, bad lengths (ValueError, also
# its CRC mismatch), seeks before the start (OSError), and lz4 / zstd refusing a corrupt chunk (RuntimeError,
# zstd.ZstdError is a subclass of Exception only, caught by name below).
_DAMAGE = (McapError, struct.error, ValueError, EOFError, OSError, RuntimeError)

@dataclass(frozen=True)
class DecodedMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    schema_name: str
    message: Any  # protobuf message, or dict for JSON channels
    raw: bytes


@dataclass
class TopicScan:
    """What one pass over a channel's messages found (file order)."""

    topic: str
    schema_name: str
    message_encoding: str
    metadata: dict[str, str]
    count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    backwards: int = 0  # messages whose log time is earlier than the previous one's on this channel
    duplicates: int = 0  # messages with the same log time as the previous one on this channel
    max_gap_ns: int = 0
    max_gap_at_ns: int | None = None  # log time of the message after the largest gap
    intervals_ns: list[int] = field(default_factory=list, repr=False)  # the first _MAX_INTERVALS, for the median
    _last: int = field(default=0, repr=False)

    @property
    def median_interval_ns(self) -> float | None:
        pos = [d for d in self.intervals_ns if d > 0]
        return float(np.median(pos)) if pos else None

    @property
    def rate_hz(self) -> float | None:
        if self.count < 2 or self.start_ns is None or self.end_ns is None or self.end_ns <= self.start_ns:
            return None
        return (self.count - 1) / ((self.end_ns - self.start_ns) / 1e9)


@dataclass
class ScanResult:
    topics: dict[str, TopicScan] = field(default_factory=dict)
    file_order_backwards: int = 0  # log time going backwards across the whole file (any channel)
    error: str | None = None
    stamps: dict[str, list[int]] = field(default_factory=dict)
    _last_any: int | None = None

    def add(self, topic: str, schema_name: str, channel: Channel, log_time: int) -> None:
        rec = self.topics.get(topic)
        if rec is None:
            rec = self.topics[topic] = TopicScan(topic, schema_name, channel.message_encoding, dict(channel.metadata))
        if self._last_any is not None and log_time < self._last_any:
            self.file_order_backwards += 1
        self._last_any = log_time if self._last_any is None else max(self._last_any, log_time)
        if rec.end_ns is not None:
            last = rec._last
            if log_time < last:
                rec.backwards += 1
            elif log_time == last:
                rec.duplicates += 1
            else:
                gap = log_time - last
                if len(rec.intervals_ns) < _MAX_INTERVALS:
                    rec.intervals_ns.append(gap)
                if gap > rec.max_gap_ns:
                    rec.max_gap_ns, rec.max_gap_at_ns = gap, log_time
        rec._last = log_time
        rec.count += 1
        rec.start_ns = log_time if rec.start_ns is None else min(rec.start_ns, log_time)
        rec.end_ns = log_time if rec.end_ns is None else max(rec.end_ns, log_time)


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    metadata: dict[str, str]
    message_count: int | None
    start_ns: int | None
    end_ns: int | None


class McapFile:
    """An open MCAP file. Errors name the file; a missing summary (crashed writer) is tolerated."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise McapFormatError(f"{self.path}: no such file")
        with open(self.path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
            f.seek(0, os.SEEK_END)
            size = f.tell()
            tail = b""
            if size >= len(MCAP_MAGIC):
                f.seek(size - len(MCAP_MAGIC))
                tail = f.read()
        if size == 0:
            raise McapFormatError(f"{self.path}: empty file, not an MCAP")
        if head != MCAP_MAGIC:
            raise McapFormatError(f"{self.path}: not an MCAP file (bad magic bytes)")
        if size <= len(MCAP_MAGIC):
            raise McapFormatError(f"{self.path}: holds only the MCAP magic bytes (no header, no data): "
                                  f"the writer stopped before writing anything")
        self.truncated = tail != MCAP_MAGIC
        self._summary = None
        if not self.truncated:
            try:
                with open(self.path, "rb") as f:
                    self._summary = make_reader(f, validate_crcs=True).get_summary()
            except _DAMAGE as exc:
                raise McapFormatError(f"{self.path}: corrupt MCAP summary ({exc})") from None

    @property
    def has_summary(self) -> bool:
        return self._summary is not None

    @property
    def summary(self) -> Summary | None:
        """The library's `Summary` (schemas, channels, statistics, indexes), or None."""
        return self._summary

    def header(self) -> Header:
        """The Header record (profile, library)."""
        try:
            with open(self.path, "rb") as f:
                return make_reader(f).get_header()
        except _DAMAGE as exc:
            raise McapFormatError(f"{self.path}: unreadable MCAP header ({exc})") from None

    def attachment_names(self) -> list[str]:
        if self._summary is None:
            return []
        return [a.name for a in self._summary.attachment_indexes]

    def channels(self) -> list[ChannelInfo]:
        """From the summary when there is one, else by scanning the file."""
        if self._summary is not None:
            stats = self._summary.statistics
            counts = stats.channel_message_counts if stats else {}
            ranges = self._time_ranges_from_chunks()
            out = []
            for cid, ch in sorted(self._summary.channels.items()):
                schema = self._summary.schemas.get(ch.schema_id)
                start, end = ranges.get(cid, (None, None))
                out.append(ChannelInfo(ch.topic, schema.name if schema else "", schema.encoding if schema else "",
                                       ch.message_encoding, dict(ch.metadata), counts.get(cid), start, end))
            return out
        found: dict[str, list] = {}
        meta: dict[str, tuple] = {}
        for schema, channel, message in self._raw_iter(None, log_time_order=False):
            rec = found.setdefault(channel.topic, [0, None, None])
            rec[0] += 1
            rec[1] = message.log_time if rec[1] is None else min(rec[1], message.log_time)
            rec[2] = message.log_time if rec[2] is None else max(rec[2], message.log_time)
            meta[channel.topic] = (schema, channel)
        return [ChannelInfo(t, s.name if s else "", s.encoding if s else "", c.message_encoding, dict(c.metadata),
                            found[t][0], found[t][1], found[t][2]) for t, (s, c) in sorted(meta.items())]

    def _time_ranges_from_chunks(self) -> dict[int, tuple[int, int]]:
        """Per-channel time ranges from the message index records after each chunk (no decompression).

        Falls back to scanning the messages when a file has no message indexes.
        """
        ranges: dict[int, list[int]] = {}
        try:
            for _, record in self._message_indexes():
                if not record.records:
                    continue
                times = [t for t, _ in record.records]
                r = ranges.setdefault(record.channel_id, [min(times), max(times)])
                r[0], r[1] = min(r[0], min(times)), max(r[1], max(times))
            if any(c.message_index_offsets for c in self._chunk_indexes()):
                return {k: (v[0], v[1]) for k, v in ranges.items()}
        except (*_DAMAGE, StopIteration):
            pass
        ranges = {}
        for _, channel, message in self._raw_iter(None, log_time_order=False):
            r = ranges.setdefault(channel.id, [message.log_time, message.log_time])
            r[0] = min(r[0], message.log_time)
            r[1] = max(r[1], message.log_time)
        return {k: (v[0], v[1]) for k, v in ranges.items()}

    def _message_indexes(self, channel_ids: set[int] | None = None) -> Iterator[tuple[int, MessageIndex]]:
        """(chunk number, message index record) of every chunk, for these channels (all when None), read at
        the offsets the chunk indexes give; raises McapError when an offset points at anything else."""
        with open(self.path, "rb") as f:
            for n, chunk in enumerate(self._chunk_indexes()):
                for cid, offset in chunk.message_index_offsets.items():
                    if channel_ids is not None and cid not in channel_ids:
                        continue
                    f.seek(offset)
                    record = next(StreamReader(f, skip_magic=True).records)
                    if not isinstance(record, MessageIndex) or record.channel_id != cid:
                        raise McapError("message index offset points elsewhere")
                    yield n, record

    def log_times(self, topics: Iterable[str]) -> dict[str, list[int]] | None:
        """Log times per topic in log-time order (ties in file order), read from the message index records
        after each chunk, without decompressing a byte of payload; None when the file has no usable index
        (then scan the messages). For the first pass over a long recording, where a full read costs seconds.
        """
        wanted = {cid: ch.topic for cid, ch in (self._summary.channels.items() if self._summary else ())
                  if ch.topic in set(topics)}
        chunks = self._chunk_indexes()
        if not chunks or any(not c.message_index_offsets for c in chunks):
            return None
        found: dict[str, list[tuple[int, int, int]]] = {topic: [] for topic in set(topics)}
        try:
            for n, record in self._message_indexes(set(wanted)):
                found[wanted[record.channel_id]].extend((int(t), n, int(o)) for t, o in record.records)
        except (*_DAMAGE, StopIteration):
            return None
        return {topic: [t for t, _, _ in sorted(entries)] for topic, entries in found.items()}

    def channel_types(self) -> dict[str, tuple[str, str]]:
        """(schema name, message encoding) per topic, from the summary; empty without one."""
        if self._summary is None:
            return {}
        out = {}
        for ch in self._summary.channels.values():
            schema = self._summary.schemas.get(ch.schema_id)
            out[ch.topic] = (schema.name if schema else "", ch.message_encoding)
        return out

    def topics(self) -> set[str]:
        if self._summary is not None:
            return {c.topic for c in self._summary.channels.values()}
        return {c.topic for c in self.channels()}

    def metadata(self) -> dict[str, dict[str, str]]:
        out: dict[str, dict[str, str]] = {}
        try:
            with open(self.path, "rb") as f:
                for record in make_reader(f).iter_metadata():
                    out[record.name] = dict(record.metadata)
        except _DAMAGE:
            pass  # a truncated file has its metadata at the end: there is none to read
        return out

    @property
    def indexed(self) -> bool:
        """True when the summary has chunk indexes: log-time order comes from the index, memory bounded."""
        return len(self._chunk_indexes()) > 0

    def _chunk_indexes(self) -> list[ChunkIndex]:
        return self._summary.chunk_indexes if self._summary is not None else []

    def _raw_iter(self, topics: Iterable[str] | None, *, log_time_order: bool = True, start_ns: int | None = None,
                  end_ns: int | None = None) -> Iterator[tuple[Schema | None, Channel, Any]]:
        starting_at = None if start_ns is None else int(start_ns)
        ending_at = None if end_ns is None else int(end_ns)
        topic_list = list(topics) if topics is not None else None
        f = open(self.path, "rb")
        count = 0
        try:
            if self.indexed:
                reader = make_reader(f, validate_crcs=True)
                for item in reader.iter_messages(topics=topic_list, log_time_order=log_time_order,
                                                 starting_at=starting_at, ending_at=ending_at):
                    count += 1
                    yield item
                return
            # No index (crashed writer, unchunked file): the library would sort the whole file in memory.
            # Read linearly; for log-time order, a bounded reorder buffer absorbs local disorder (sensors
            # written a little out of step) and anything further out of order is an error, not a silent sort.
            stream = NonSeekingReader(f, validate_crcs=True).iter_messages(
                topics=topic_list, log_time_order=False, starting_at=starting_at, ending_at=ending_at)
            if not log_time_order:
                for item in stream:
                    count += 1
                    yield item
                return
            heap: list = []
            held_bytes = 0
            last: int | None = None  # log time of the message yielded last
            for n, item in enumerate(stream):
                heapq.heappush(heap, (item[2].log_time, n, item))
                held_bytes += len(item[2].data)
                while heap and (len(heap) > _REORDER_MESSAGES or held_bytes > _REORDER_BYTES):
                    last, oldest = self._pop_in_order(heap, last)
                    held_bytes -= len(oldest[2].data)
                    count += 1
                    yield oldest
            while heap:
                last, oldest = self._pop_in_order(heap, last)
                count += 1
                yield oldest
        except McapFormatError:
            raise
        except Exception as exc:  # the library's and its decompressors' errors on damaged bytes (see _DAMAGE)
            if not isinstance(exc, _DAMAGE) and type(exc).__name__ != "ZstdError":
                raise
            if isinstance(exc, _mcap_stream_reader.CRCValidationError):
                raise McapFormatError(f"{self.path}: corrupt chunk after {count} readable messages ({exc}); "
                                      f"the file's bytes were damaged after writing") from None
            if self.truncated:
                raise McapFormatError(f"{self.path}: file is truncated (no MCAP footer; it ends mid-record after "
                                      f"{count} readable messages); run `scenevggt recover` to salvage it") from None
            raise McapFormatError(f"{self.path}: unreadable MCAP data ({type(exc).__name__}: {exc}); "
                                  f"if the file was cut short, try `scenevggt recover`") from None
        finally:
            f.close()

    def _pop_in_order(self, heap: list, last: int | None) -> tuple[int, Any]:
        t, _, item = heapq.heappop(heap)
        if last is not None and t < last:
            raise McapFormatError(
                f"{self.path}: has no index and its messages are too far out of log-time order to stream "
                f"({item[1].topic} at t={t} ns after t={last} ns); run `scenevggt recover` to rebuild it")
        return t, item

    def scan(self, keep_stamps: Iterable[str] = ()) -> "ScanResult":
        """One pass in file order over every message without decoding payloads (for `info` and checks).

        Tolerant: a truncated or corrupt tail ends the scan and is reported in `error`, keeping what was read.
        The log times of the topics in `keep_stamps` are kept (file order) in `stamps`.
        """
        result = ScanResult()
        keep = set(keep_stamps)
        result.stamps = {t: [] for t in keep}
        try:
            for schema, channel, message in self._raw_iter(None, log_time_order=False):
                result.add(channel.topic, schema.name if schema else "", channel, message.log_time)
                if channel.topic in keep:
                    result.stamps[channel.topic].append(message.log_time)
        except McapFormatError as exc:
            result.error = str(exc)
        return result

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None) -> Generator[DecodedMessage, None, None]:
        """Decoded messages in log-time order (ties in file order), `[start_ns, end_ns]` inclusive."""
        for schema, channel, message in self._raw_iter(topics, start_ns=start_ns, end_ns=end_ns):
            yield DecodedMessage(channel.topic, message.log_time, message.publish_time, message.sequence,
                                 schema.name if schema else "", self._decode(schema, channel, message.data),
                                 message.data)

    def _decode(self, schema: Schema | None, channel: Channel, data: bytes) -> Any:
        where = f"{self.path}: channel {channel.topic}"
        if channel.message_encoding == "json":
            return decode_json(data, where)
        if channel.message_encoding == "protobuf" and schema is not None:
            cls = PROTOBUF_CLASSES.get(schema.name)
            decode: Callable[[bytes], Any]
            if cls is not None:
                decode = cls.FromString
            else:
                try:
                    decode = _dynamic_protobuf_decoder(schema)
                except Exception as exc:  # a schema record that is not a FileDescriptorSet
                    raise ContractError(f"{where}: its schema {schema.name!r} is not a valid protobuf "
                                        f"FileDescriptorSet ({type(exc).__name__}: {exc})") from None
            try:
                return decode(data)
            except Exception as exc:  # protobuf raises DecodeError and friends
                raise ContractError(f"{where}: cannot decode {schema.name} ({exc})") from None
        raise ContractError(f"{where}: unsupported message encoding {channel.message_encoding!r}")


_DYNAMIC: dict[tuple[str, bytes], Callable[[bytes], Any]] = {}


def _dynamic_protobuf_decoder(schema: Schema) -> Callable[[bytes], Any]:
    """A decoder built from the file's own schema record, for protobuf types we have no class for."""
    key = (schema.name, schema.data)
    if key not in _DYNAMIC:
        from mcap_protobuf.decoder import DecoderFactory

        decoder = DecoderFactory().decoder_for("protobuf", schema)
        if decoder is None:
            raise ValueError(f"the schema's encoding is {schema.encoding!r}, not protobuf")
        _DYNAMIC[key] = decoder
    return _DYNAMIC[key]
