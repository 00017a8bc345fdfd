"""Read any MCAP (ours or another writer's): decoded messages in log-time order, and typed `Frame`s."""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Schema

from .errors import ContractError, McapFormatError
from .json_messages import decode_json
from .protobuf_classes import PROTOBUF_CLASSES

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class DecodedMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    schema_name: str
    message: Any  # protobuf message, or dict for JSON channels
    raw: bytes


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
        if head != MCAP_MAGIC:
            raise McapFormatError(f"{self.path}: not an MCAP file (bad magic bytes)")
        self.truncated = tail != MCAP_MAGIC
        self._summary = None
        if not self.truncated:
            try:
                with open(self.path, "rb") as f:
                    self._summary = make_reader(f).get_summary()
            except (McapError, struct.error, ValueError, EOFError) as exc:
                raise McapFormatError(f"{self.path}: corrupt MCAP summary ({exc})") from None

    @property
    def has_summary(self) -> bool:
        return self._summary is not None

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
        """Per-channel time ranges need message times; read them from the (small) chunk indexes + stream."""
        ranges: dict[int, list[int]] = {}
        for _, channel, message in self._raw_iter(None, log_time_order=False):
            r = ranges.setdefault(channel.id, [message.log_time, message.log_time])
            r[0] = min(r[0], message.log_time)
            r[1] = max(r[1], message.log_time)
        return {k: (v[0], v[1]) for k, v in ranges.items()}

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
        except (McapError, struct.error, ValueError, EOFError):
            pass  # a truncated file has its metadata at the end: there is none to read
        return out

    def _raw_iter(self, topics: Iterable[str] | None, *, log_time_order: bool = True, start_ns: int | None = None,
                  end_ns: int | None = None) -> Iterator[tuple[Schema | None, Channel, Any]]:
        kwargs = {}
        if start_ns is not None:
            kwargs["starting_at"] = int(start_ns)
        if end_ns is not None:
            kwargs["ending_at"] = int(end_ns)
        f = open(self.path, "rb")
        try:
            reader = make_reader(f)
            yield from reader.iter_messages(topics=list(topics) if topics is not None else None,
                                            log_time_order=log_time_order, **kwargs)
        except (McapError, struct.error, ValueError, EOFError) as exc:
            raise McapFormatError(f"{self.path}: unreadable MCAP data ({type(exc).__name__}: {exc}); "
                                  f"if the file was cut short, try `scenevggt recover`") from None
        finally:
            f.close()

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[DecodedMessage]:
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
            if cls is None:
                cls = _dynamic_protobuf_class(schema)
            try:
                return cls.FromString(data)
            except Exception as exc:  # protobuf raises DecodeError and friends
                raise ContractError(f"{where}: cannot decode {schema.name} ({exc})") from None
        raise ContractError(f"{where}: unsupported message encoding {channel.message_encoding!r}")


_DYNAMIC: dict[tuple[str, bytes], type] = {}


def _dynamic_protobuf_class(schema: Schema) -> type:
    key = (schema.name, schema.data)
    if key not in _DYNAMIC:
        from mcap_protobuf.decoder import DecoderFactory

        decoder = DecoderFactory().decoder_for("protobuf", schema)

        class _Wrapper:
            @staticmethod
            def FromString(data: bytes):
                return decoder(data)

        _DYNAMIC[key] = _Wrapper
    return _DYNAMIC[key]
