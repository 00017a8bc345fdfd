"""The first pass over a recording reads its stamps from the MCAP message indexes: the same stamps as a full
scan, and the same frames when a file has chunk indexes but no message indexes (then it scans)."""

from __future__ import annotations

from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from converters.synthetic.config import SynthConfig
from converters.synthetic.write_mcap import generate_synthetic_mcap
from data_schemas import topics as T
from data_schemas.frames import FrameSource
from data_schemas.reader import McapFile

STAMPED = [T.COLOR_IMAGE, T.DEPTH_IMAGE, T.GT_POSE, T.INSTANCE_IMAGE]


def _rewrite(src, dst, index_types, chunk_size=200_000):
    """The same records, chunked small (many chunks) and with the given index kinds."""
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out, chunk_size=chunk_size, index_types=index_types)
        writer.start(profile="", library="test")
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas.get(channel.schema_id, 0), channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                               message.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        writer.finish()


def _scanned(path):
    out = {t: [] for t in STAMPED}
    for _, channel, message in McapFile(path)._raw_iter(STAMPED):
        out[channel.topic].append(message.log_time)
    return out


def _frames(path):
    source = FrameSource(path)
    return (list(source.color_ns), source.depth_for, source.gt_for, source.instances_at,
            [(f.index, f.timestamp_ns, f.depth_timestamp_ns, f.rgb.tobytes()) for f in source])


def test_index_stamps_equal_a_full_scan_over_many_chunks(tmp_path):
    src = tmp_path / "scene.mcap"
    generate_synthetic_mcap(src, SynthConfig(frames=12, width=64, height=48))
    many = tmp_path / "many_chunks.mcap"
    _rewrite(src, many, IndexType.ALL, chunk_size=4_000)
    assert len(McapFile(many)._chunk_indexes()) > 5
    for path in (src, many):
        stamps = McapFile(path).log_times(STAMPED)
        assert stamps is not None and stamps == _scanned(path)
        assert len(stamps[T.COLOR_IMAGE]) == 12


def test_without_message_indexes_the_first_pass_scans_and_agrees(tmp_path):
    src = tmp_path / "scene.mcap"
    generate_synthetic_mcap(src, SynthConfig(frames=12, width=64, height=48))
    chunk_only = tmp_path / "chunk_index_only.mcap"
    _rewrite(src, chunk_only, IndexType.CHUNK)
    assert McapFile(chunk_only).indexed and McapFile(chunk_only).log_times(STAMPED) is None
    assert _frames(chunk_only) == _frames(src)
