"""Our MCAP writer: one schema record per type, explicit times, data CRCs, atomic output.

The library writers default log_time to the wall clock; here every message's log_time is the data time
given by the caller, so the same data gives the same bytes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from google.protobuf.message import Message
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from .atomic import AtomicOutput
from .errors import OutputError
from .json_messages import JSON_SCHEMAS, encode_json
from .topics import spec_for

_COMPRESSION = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}
LIBRARY = "scenevggt"




@dataclass(frozen=True)
class SerializedMessage:
    """A protobuf message already serialized (deterministic=True) by `serialized(msg)`, e.g. on a worker thread,
    so the single writer thread does not spend its time copying large images (same bytes as the message)."""

    pb_class: type[Message]
    data: bytes


def serialized(message: Message) -> SerializedMessage:
    return SerializedMessage(type(message), message.SerializeToString(deterministic=True))


class McapWriter:
    """Use as a context manager; the target appears only if the block finishes without an exception.

    `metadata` describes the recording (source format, dataset, sequence, converter version, ...);
    it is written as a metadata record and as a JSON attachment (the attachment also keeps the summary
    well-formed for strict validators).
    """

    def __init__(self, path: str | os.PathLike, metadata: dict[str, str], *, metadata_name: str = "recording",
                 force: bool = False, compression: str = "lz4", chunk_size: int = 1024 * 1024,
                 channel_metadata: dict[str, dict[str, str]] | None = None,
                 work_path: str | os.PathLike | None = None, inputs: tuple[str | os.PathLike, ...] = ()) -> None:
        """`work_path` (recorders): write to this predictable file until close instead of a hidden temporary
        one, so a crash leaves a file `scenevggt recover` can find; it is kept if the writer aborts.
        `inputs`: the files converted; the output may not be one of them (see `AtomicOutput`)."""
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        self._out = AtomicOutput(path, force=force, work_path=work_path, inputs=inputs)
        try:
            self._file = open(self._out.tmp_path, "wb")
        except OSError as exc:
            self._out.discard()
            raise OutputError(f"{self._out.target}: cannot write output ({exc.strerror or exc})") from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression],
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._channel_metadata = channel_metadata or {}
        self._metadata_name = metadata_name
        self.metadata = {str(k): str(v) for k, v in metadata.items()}
        self.message_count = 0
        self._first_time: int | None = None

    @property
    def path(self) -> Path:
        return self._out.target

    @property
    def tmp_path(self) -> Path:
        return self._out.tmp_path

    def _schema_id(self, name: str, encoding: str, pb_class: type[Message] | None) -> int:
        if name not in self._schemas:
            if encoding == "protobuf":
                data = build_file_descriptor_set(pb_class).SerializeToString()
                self._schemas[name] = self._writer.register_schema(name, "protobuf", data)
            else:
                data = json.dumps(JSON_SCHEMAS[name], sort_keys=True).encode()
                self._schemas[name] = self._writer.register_schema(name, "jsonschema", data)
        return self._schemas[name]

    def _channel_id(self, topic: str, pb_class: type[Message] | None) -> int:
        if topic not in self._channels:
            spec = spec_for(topic)
            if spec.encoding == "protobuf" and pb_class is not None and pb_class.DESCRIPTOR.full_name != spec.schema:
                raise TypeError(f"{topic} carries {spec.schema}, got {pb_class.DESCRIPTOR.full_name}")
            schema_id = self._schema_id(spec.schema, spec.encoding, pb_class)
            meta = dict(self._channel_metadata.get(topic, {}))
            if not spec.deterministic:
                meta.setdefault("deterministic", "false")
            self._channels[topic] = self._writer.register_channel(topic, spec.encoding, schema_id, meta)
            self._sequence[topic] = 0
        return self._channels[topic]

    def write(self, topic: str, message: Message | SerializedMessage | dict[str, Any], log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """`log_time_ns` is the data time (capture time of the frame the message belongs to)."""
        if isinstance(message, SerializedMessage):
            channel = self._channel_id(topic, message.pb_class)
            data = message.data
        elif isinstance(message, Message):
            channel = self._channel_id(topic, type(message))
            data = message.SerializeToString(deterministic=True)
        else:
            channel = self._channel_id(topic, None)
            data = encode_json(message)
        seq = self._sequence[topic] = self._sequence[topic] + 1
        log_time = int(log_time_ns)
        if log_time < 0:
            raise ValueError(f"{topic}: negative log time {log_time}")
        try:
            self._writer.add_message(channel, log_time, data, int(publish_time_ns if publish_time_ns is not None
                                                                  else log_time), seq)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write output ({exc.strerror or exc})") from None
        self.message_count += 1
        if self._first_time is None or log_time < self._first_time:
            self._first_time = log_time

    def flush(self) -> None:
        """Close the open chunk and push it to the OS (recorders call this at least every second)."""
        self._writer.flush()
        self._file.flush()

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def close(self) -> None:
        """Finish the file and rename it into place."""
        t = self._first_time or 0
        try:
            self._writer.add_metadata(self._metadata_name, self.metadata)
            self._writer.add_attachment(create_time=t, log_time=t, name=f"{self._metadata_name}.json",
                                        media_type="application/json",
                                        data=json.dumps(self.metadata, sort_keys=True, indent=1).encode())
            self._writer.finish()
            self._file.close()
            self._out.commit()
        except OSError as exc:
            self.abort()
            raise OutputError(f"{self.path}: cannot finish writing output ({exc.strerror or exc})") from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop everything: nothing appears at the target."""
        try:
            self._file.close()
        finally:
            self._out.discard()

    def __enter__(self) -> "McapWriter":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
