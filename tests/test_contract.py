"""Unit tests of the MCAP contract: encodings, poses, clouds, JSON, writer guarantees, reader robustness."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from data_schemas import metadata as M
from data_schemas import topics as T
from data_schemas.association import associate, nearest_within
from data_schemas.errors import ContractError, McapFormatError, OutputError
from data_schemas.frames import FrameSource
from data_schemas.json_messages import decode_imu, encode_json, imu_message
from data_schemas.messages import (calibration, compressed_image, decode_calibration, decode_depth,
                                   decode_frame_transforms, decode_point_cloud, decode_pose, depth_image_metres,
                                   depth_image_millimetres, frame_transforms, point_cloud, pose_in_frame, raw_image)
from data_schemas.reader import McapFile
from data_schemas.records import CameraIntrinsics, ImuSample
from data_schemas.transforms import matrix_to_quat, orthonormalize, quat_to_matrix
from data_schemas.writer import McapWriter

INTR = CameraIntrinsics(64, 48, 50.0, 51.0, 31.5, 23.5, "plumb_bob", (0.1, -0.2, 0.001, 0.002, 0.3))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return quat_to_matrix(q / np.linalg.norm(q))


def png_bytes(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    return buf.tobytes()


def meta(**extra: object) -> dict[str, str]:
    return M.recording_metadata(**{M.SOURCE_FORMAT: "synthetic", M.DATASET: "unit", M.SEQUENCE: "s",
                                   M.CONVERTER: "tests", M.CONVERTER_VERSION: "0", M.DEPTH_UNITS: "metres",
                                   M.CAMERA_MODEL: "test", M.TIME_SOURCE: M.TIME_SOURCE_RECORDED, **extra})


# --- depth encodings ----------------------------------------------------------------------------------
def test_depth_32fc1_round_trips_exactly_and_nan_is_invalid():
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 20000, size=(48, 64)).astype(np.uint16)
    depth = raw.astype(np.float32) / np.float32(5000)
    depth[raw == 0] = np.nan
    msg = depth_image_metres(5, "camera", depth)
    assert msg.encoding == "32FC1" and msg.step == 64 * 4
    back = decode_depth(type(msg).FromString(msg.SerializeToString()))
    assert back.dtype == np.float32
    np.testing.assert_array_equal(np.isnan(back), raw == 0)
    np.testing.assert_array_equal(back[raw > 0], depth[raw > 0])
    # TUM's k/5000 in float32 gives back k exactly
    np.testing.assert_array_equal(np.round(back[raw > 0] * 5000).astype(np.uint16), raw[raw > 0])


def test_depth_16uc1_is_millimetres_and_zero_is_invalid():
    mm = np.array([[0, 1, 1000], [3493, 65534, 0]], dtype=np.uint16)
    msg = depth_image_millimetres(0, "camera", mm)
    assert msg.encoding == "16UC1" and msg.step == 3 * 2
    back = decode_depth(msg)
    assert np.isnan(back[0, 0]) and np.isnan(back[1, 2])
    np.testing.assert_allclose(back[0, 1:], [0.001, 1.0], rtol=1e-7)
    np.testing.assert_allclose(back[1, :2], [3.493, 65.534], rtol=1e-7)


def test_raw_image_refuses_wrong_dtype_and_padded_step_decodes():
    with pytest.raises(ContractError, match="32FC1"):
        raw_image(0, "camera", np.zeros((2, 2), np.float64), "32FC1")
    msg = depth_image_millimetres(0, "camera", np.array([[1, 2], [3, 4]], np.uint16))
    padded = type(msg)(width=2, height=2, encoding="16UC1", step=6,
                       data=b"\x01\x00\x02\x00\xff\xff\x03\x00\x04\x00\xff\xff")
    np.testing.assert_allclose(decode_depth(padded), decode_depth(msg))
    short = type(msg)(width=2, height=2, encoding="16UC1", step=4, data=b"\x01\x00")
    with pytest.raises(ContractError, match="too short"):
        decode_depth(short)


# --- poses and quaternions ----------------------------------------------------------------------------
def test_quaternion_matrix_round_trip_including_half_turns():
    rng = np.random.default_rng(1)
    rotations = [random_rotation(rng) for _ in range(200)]
    rotations += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)]
    for R in rotations:
        q = matrix_to_quat(R)
        assert abs(np.linalg.norm(q) - 1) < 1e-12 and q[3] >= 0
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=1e-12)


def test_pose_and_transform_messages_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(20):
        Tm = np.eye(4)
        Tm[:3, :3] = random_rotation(rng)
        Tm[:3, 3] = rng.normal(size=3) * 10
        pose = type(pose_in_frame(0, "world", Tm)).FromString(pose_in_frame(7, "world", Tm).SerializeToString())
        np.testing.assert_allclose(decode_pose(pose), Tm, atol=1e-12)
        assert pose.frame_id == "world" and pose.timestamp.ToNanoseconds() == 7
        [(parent, child, back)] = decode_frame_transforms(frame_transforms(9, "world", "camera_gt", Tm))
        assert (parent, child) == ("world", "camera_gt")
        np.testing.assert_allclose(back, Tm, atol=1e-12)


def test_orthonormalize_fixes_skewed_rotation():
    rng = np.random.default_rng(3)
    R = random_rotation(rng)
    skewed = R + rng.normal(scale=1e-4, size=(3, 3))
    fixed = orthonormalize(skewed)
    assert np.abs(fixed.T @ fixed - np.eye(3)).max() < 1e-12
    assert abs(np.linalg.det(fixed) - 1) < 1e-12
    assert np.abs(fixed - R).max() < 1e-3


# --- calibration, point clouds, JSON ----------------------------------------------------------------
def test_calibration_round_trip():
    msg = calibration(3, "camera", INTR)
    assert list(msg.K) == [50.0, 0, 31.5, 0, 51.0, 23.5, 0, 0, 1]
    assert decode_calibration(type(msg).FromString(msg.SerializeToString())) == INTR


def test_point_cloud_round_trip():
    rng = np.random.default_rng(4)
    xyz = rng.normal(size=(1000, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, size=(1000, 3)).astype(np.uint8)
    msg = point_cloud(11, "world", xyz, rgb)
    assert msg.point_stride == 16 and len(msg.data) == 16 * 1000
    back_xyz, back_rgb = decode_point_cloud(type(msg).FromString(msg.SerializeToString()))
    np.testing.assert_array_equal(back_xyz, xyz)
    np.testing.assert_array_equal(back_rgb, rgb)


def test_json_encoding_is_deterministic():
    a = {"b": 1.0000000001, "a": [1, 2.5, float("nan")], "c": {"y": np.float32(0.5), "x": -0.0}}
    b = {"c": {"x": 0.0, "y": 0.5}, "a": [1, 2.5, None], "b": 1.0}
    assert encode_json(a) == encode_json(b) == b'{"a":[1,2.5,null],"b":1.0,"c":{"x":0.0,"y":0.5}}'
    sample = ImuSample(12, (0.1, -9.81, 0.2))
    assert decode_imu(imu_message(sample)) == sample


@pytest.mark.parametrize("vector", [[0.1, 9.8], [0.1, 9.8, 0.0, 1.0], [0.1, None, 0.0], None])
def test_a_vector_that_is_not_three_numbers_is_a_contract_error(vector):
    message = {"timestamp_ns": 12, "linear_acceleration": vector}
    with pytest.raises(ContractError, match="imu.linear_acceleration: expected 3 numbers"):
        decode_imu(message)
    assert decode_imu({**message, "linear_acceleration": [1, 2, 3]}).linear_acceleration == (1.0, 2.0, 3.0)


def test_recording_metadata_checks_keys():
    m = meta(**{M.HAS_IMU: True})
    assert m[M.HAS_IMU] == "true" and m[M.CONTRACT_VERSION] == "1"
    assert list(m) == sorted(m)
    with pytest.raises(ContractError, match="unknown"):
        meta(**{"colour_frames_typo": 3})
    with pytest.raises(ContractError, match="lacks"):
        M.recording_metadata(**{M.SOURCE_FORMAT: "x"})


def test_association_is_one_to_one_and_nearest():
    pairs = associate(np.array([0, 10, 20, 30]), np.array([1, 9, 18, 100]), 5)
    assert pairs == [(0, 0), (1, 1), (2, 2)]
    # b=11 is nearest to both a=10 and a=12: only the closer one gets it
    assert associate(np.array([10, 13]), np.array([11]), 5) == [(0, 0)]
    assert list(nearest_within(np.array([0, 10, 50]), np.array([2, 11]), 3)) == [0, 1, -1]


# --- writer ------------------------------------------------------------------------------------------
def write_small(path, n=5, *, force=False, compression="lz4", chunk_size=4 * 1024 * 1024):
    rgb = np.zeros((48, 64, 3), np.uint8)
    with McapWriter(path, meta(), force=force, compression=compression, chunk_size=chunk_size,
                    channel_metadata={T.DEPTH_IMAGE: {"units": "metres"}}) as w:
        w.write(T.COLOR_CALIBRATION, calibration(1000, T.CAMERA_FRAME, INTR), 1000)
        for i in range(n):
            t = 1000 + i * 33_000_000
            rgb[:] = (i * 20) % 256
            w.write(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, png_bytes(rgb), "png"), t)
            w.write(T.DEPTH_IMAGE, depth_image_metres(t + 1000, T.CAMERA_FRAME,
                                                      np.full((48, 64), 1.0 + i, np.float32)), t + 1000)
            w.write(T.GT_POSE, pose_in_frame(t, T.WORLD_FRAME, np.eye(4)), t)
        w.write(T.IMU, imu_message(ImuSample(t, (0.0, 9.8, 0.0))), t)


@pytest.mark.parametrize("compression", ["lz4", "zstd", "none"])
def test_writer_records_times_sequences_crcs_and_one_schema_per_type(tmp_path, assert_valid_mcap, compression):
    out = tmp_path / "a.mcap"
    write_small(out, compression=compression)
    assert_valid_mcap(out)
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        names = [s.name for s in summary.schemas.values()]
        assert sorted(names) == sorted(set(names))  # one schema record per type
        seqs: dict[str, list[int]] = {}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            seqs.setdefault(channel.topic, []).append(message.sequence)
            assert message.publish_time == message.log_time
        assert seqs[T.COLOR_IMAGE] == [1, 2, 3, 4, 5]
        assert {c.topic: c.metadata for c in summary.channels.values()}[T.DEPTH_IMAGE] == {"units": "metres"}
        assert [m.name for m in reader.iter_metadata()] == ["recording"]
        chunk_compression = {c.compression for c in summary.chunk_indexes}
        assert chunk_compression == {"" if compression == "none" else compression}
    with open(out, "rb") as f:  # the data-section CRC is written and right (checked by the streaming reader)
        from mcap.reader import NonSeekingReader
        from mcap.records import DataEnd
        from mcap.stream_reader import StreamReader

        data_end = [r for r in StreamReader(f, validate_crcs=True).records if isinstance(r, DataEnd)]
        assert data_end and data_end[0].data_section_crc != 0
        f.seek(0)
        assert sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages()) == 17


def test_writer_is_deterministic(tmp_path):
    write_small(tmp_path / "a.mcap")
    write_small(tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_writer_is_atomic_and_refuses_existing_output(tmp_path):
    out = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError):
        with McapWriter(out, meta()) as w:
            w.write(T.COLOR_CALIBRATION, calibration(0, "camera", INTR), 0)
            raise RuntimeError("boom mid-write")
    assert list(tmp_path.iterdir()) == []
    write_small(out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="already exists"):
        McapWriter(out, meta())
    assert out.read_bytes() == before
    write_small(out, n=2, force=True)
    assert out.read_bytes() != before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.mcap"]


def test_writer_refuses_topic_with_wrong_schema(tmp_path):
    with pytest.raises(TypeError, match="CompressedImage"):
        with McapWriter(tmp_path / "w.mcap", meta()) as w:
            w.write(T.COLOR_IMAGE, calibration(0, "camera", INTR), 0)
    assert list(tmp_path.iterdir()) == []


# --- reader ------------------------------------------------------------------------------------------
def test_reader_reads_messages_in_log_time_order(tmp_path):
    out = tmp_path / "a.mcap"
    write_small(out)
    f = McapFile(out)
    times = [m.log_time_ns for m in f.messages()]
    assert times == sorted(times) and len(times) == 17
    assert f.metadata()["recording"][M.SOURCE_FORMAT] == "synthetic"
    depth = [m for m in f.messages([T.DEPTH_IMAGE])]
    assert [float(np.nanmean(decode_depth(m.message))) for m in depth] == [1.0, 2.0, 3.0, 4.0, 5.0]
    imu = list(f.messages([T.IMU]))
    assert imu[0].message["linear_acceleration"] == [0.0, 9.8, 0.0]


def test_reader_on_truncated_file_gives_clear_error(tmp_path):
    out = tmp_path / "a.mcap"
    write_small(out, n=40, chunk_size=64 * 1024)
    data = out.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    f = McapFile(cut)
    assert f.truncated and not f.has_summary
    with pytest.raises(McapFormatError, match=r"cut\.mcap: file is truncated .*scenevggt recover"):
        list(f.messages())
    with pytest.raises(McapFormatError, match="truncated"):
        list(FrameSource(cut))
    scan = f.scan()
    assert scan.error and "truncated" in scan.error
    assert 0 < sum(t.count for t in scan.topics.values()) < 4 * 40 + 2


def test_reader_errors_name_the_file(tmp_path):
    with pytest.raises(McapFormatError, match="nope.mcap: no such file"):
        McapFile(tmp_path / "nope.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(McapFormatError, match="empty.mcap: empty file"):
        McapFile(tmp_path / "empty.mcap")
    (tmp_path / "text.mcap").write_text("hello, not an mcap at all")
    with pytest.raises(McapFormatError, match="text.mcap: not an MCAP"):
        McapFile(tmp_path / "text.mcap")


def test_frame_source_reads_a_file_from_the_plain_mcap_protobuf_writer(tmp_path, assert_valid_mcap):
    """Another writer (schemas per topic, no metadata of ours, 16UC1 depth): frames still come out right."""
    from mcap_protobuf.writer import Writer

    out = tmp_path / "other.mcap"
    rng = np.random.default_rng(5)
    colours, depths_mm = [], []
    with open(out, "wb") as stream, Writer(stream) as w:
        w.write_message(T.COLOR_CALIBRATION, calibration(0, "cam", INTR), log_time=100, publish_time=100)
        for i in range(4):
            t = 1_000_000_000 + i * 100_000_000
            rgb = rng.integers(0, 256, size=(48, 64, 3)).astype(np.uint8)
            mm = rng.integers(1, 5000, size=(48, 64)).astype(np.uint16)
            colours.append(rgb)
            depths_mm.append(mm)
            w.write_message(T.COLOR_IMAGE, compressed_image(t, "cam", png_bytes(rgb), "png"), log_time=t,
                            publish_time=t)
            w.write_message(T.DEPTH_IMAGE, depth_image_millimetres(t + 5_000_000, "cam", mm),
                            log_time=t + 5_000_000, publish_time=t + 5_000_000)
            Tm = np.eye(4)
            Tm[0, 3] = i
            w.write_message(T.GT_POSE, pose_in_frame(t, "world", Tm), log_time=t + 1_000_000,
                            publish_time=t + 1_000_000)
        w.add_metadata("other", {"k": "v"})
        w.add_attachment(0, 0, "note.txt", "text/plain", b"x")
    assert_valid_mcap(out)
    source = FrameSource(out)
    assert source.metadata == {} and source.missing == [f"instance masks ({T.INSTANCE_IMAGE})"]
    frames = list(source)
    assert [f.index for f in frames] == [0, 1, 2, 3]
    for f, rgb, mm in zip(frames, colours, depths_mm):
        np.testing.assert_array_equal(f.rgb, rgb)
        np.testing.assert_allclose(f.depth, mm.astype(np.float32) / 1000, rtol=1e-7)
        assert f.depth_timestamp_ns == f.timestamp_ns + 5_000_000
        assert f.gt_T_world_camera[0, 3] == f.index
        assert f.intrinsics == INTR


def test_frame_source_says_what_is_missing(tmp_path):
    from mcap_protobuf.writer import Writer

    out = tmp_path / "nocal.mcap"
    with open(out, "wb") as stream, Writer(stream) as w:
        w.write_message(T.COLOR_IMAGE, compressed_image(1, "cam", png_bytes(np.zeros((4, 4, 3), np.uint8)), "png"),
                        log_time=1, publish_time=1)
    with pytest.raises(ContractError, match=r"nocal.mcap: no calibration channel /camera/rgb/calibration .*"
                                            r"the file has: /camera/rgb/image"):
        FrameSource(out)


def test_frame_source_streams_past_a_depth_frame_without_confidence(tmp_path, assert_valid_mcap):
    """Frame 0's depth has no confidence image: it is emitted without one, and it does not hold back (buffer) the
    later frames until the end of the file."""
    from data_schemas.messages import CONFIDENCE_ENCODING

    n, step = 20, 33_000_000
    out = tmp_path / "partial_confidence.mcap"
    with McapWriter(out, meta()) as w:
        for i in range(n):
            t = 1_000_000_000 + i * step
            if i == 0:
                w.write(T.COLOR_CALIBRATION, calibration(t, T.CAMERA_FRAME, INTR), t)
            w.write(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, png_bytes(np.full((48, 64, 3), i, np.uint8)),
                                                    "png"), t)
            w.write(T.DEPTH_IMAGE, depth_image_metres(t, T.CAMERA_FRAME, np.full((48, 64), 1.0 + i, np.float32)), t)
            if i > 0:
                w.write(T.DEPTH_CONFIDENCE, raw_image(t, T.CAMERA_FRAME, np.full((48, 64), 2, np.uint8),
                                                      CONFIDENCE_ENCODING), t)
    assert_valid_mcap(out)
    source = FrameSource(out)
    read = []
    messages = source.file.messages

    def counting(*args, **kwargs):
        for msg in messages(*args, **kwargs):
            read.append(msg.log_time_ns)
            yield msg

    source.file.messages = counting
    frames = iter(source)
    first = next(frames)
    assert first.depth is not None and first.depth_confidence is None
    assert len(read) < 3 * n // 2, "the first frame waited for the whole file"
    rest = list(frames)
    assert len(rest) == n - 1 and all(f.depth_confidence is not None and int(f.depth_confidence.max()) == 2
                                      for f in rest)


def test_unindexed_file_is_streamed_in_log_time_order_with_bounded_reordering(tmp_path):
    """No chunk index (unchunked writer): local disorder is sorted out, far disorder is a clear error."""
    from mcap.writer import Writer

    def write(path, times):
        with open(path, "wb") as f:
            w = Writer(f, use_chunking=False)
            w.start()
            cid = w.register_channel("/x", "json", 0)
            for t in times:
                w.add_message(cid, t, b"{}", t)
            w.finish()

    near = tmp_path / "near.mcap"
    write(near, [10, 30, 20, 40, 35, 50])
    f = McapFile(near)
    assert not f.indexed
    assert [m.log_time_ns for m in f.messages()] == [10, 20, 30, 35, 40, 50]
    far = tmp_path / "far.mcap"
    write(far, list(range(1, 6000)) + [0])
    with pytest.raises(McapFormatError, match=r"far.mcap: has no index and its messages are too far out of "
                                              r"log-time order .*scenevggt recover"):
        list(McapFile(far).messages())
    assert len(list(McapFile(far)._raw_iter(None, log_time_order=False))) == 6000


def test_ordered_map_keeps_order_and_surfaces_errors_in_place():
    import time

    from converters.parallel import ordered_map

    def slow_square(i: int) -> int:
        time.sleep(0.002 * ((7 * i) % 5))  # finish out of order
        if i == 13:
            raise ValueError("item 13")
        return i * i

    assert list(ordered_map(slow_square, range(13), workers=3)) == [i * i for i in range(13)]
    got = []
    with pytest.raises(ValueError, match="item 13"):
        for value in ordered_map(slow_square, range(40), workers=3, window=5):
            got.append(value)
    assert got == [i * i for i in range(13)]


def test_channel_info_from_summary_matches_a_full_scan(tmp_path):
    out = tmp_path / "a.mcap"
    write_small(out, n=30, chunk_size=32 * 1024)
    f = McapFile(out)
    assert len(f.summary.chunk_indexes) > 3
    scan = f.scan().topics
    infos = f.channels()
    assert {c.topic for c in infos} == set(scan)
    for c in infos:
        assert (c.message_count, c.start_ns, c.end_ns) == (scan[c.topic].count, scan[c.topic].start_ns,
                                                            scan[c.topic].end_ns)
    assert {c.topic: c.schema_name for c in infos}[T.DEPTH_IMAGE] == "foxglove.RawImage"
