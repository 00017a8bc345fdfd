"""`scenevggt info`: channels, rates, calibration, metadata, and warnings on good and damaged files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from converters.tum.convert import convert_tum
from data_schemas import topics as T
from data_schemas.messages import calibration, compressed_image, depth_image_metres
from data_schemas.records import CameraIntrinsics
from data_schemas.writer import McapWriter
from scenevggt.cli import main

INTR = CameraIntrinsics(4, 3, 2.0, 2.0, 1.5, 1.0)
PNG = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000" "1f15c4890000000d49444154789c"
                    "636000010000050001a5f645400000000049454e44ae426082")


@pytest.fixture(scope="module")
def tum_file(tmp_path_factory, fixtures_dir):
    out = tmp_path_factory.mktemp("info") / "fr1.mcap"
    convert_tum(fixtures_dir / "tum_fr1_xyz_frames", out)
    return out


def info(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(["info", *argv])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def test_info_text(tum_file, capsys):
    rc, out, _ = info(capsys, str(tum_file))
    assert rc == 0
    lines = out.splitlines()
    colour = next(line for line in lines if line.strip().startswith(T.COLOR_IMAGE))
    assert "foxglove.CompressedImage" in colour and " 3 msgs" in colour and "10.00 Hz" in colour
    assert "1305031102.211214 -> 1305031102.411258" in colour
    gt = next(line for line in lines if line.strip().startswith(T.GT_POSE))
    assert "40 msgs" in gt and "99.95 Hz" in gt
    assert f"{T.COLOR_CALIBRATION} (camera): 640x480 fx 517.3 fy 516.5 cx 318.6 cy 255.3, plumb_bob" in out
    assert "source_format: tum_rgbd" in out and "depth_units: metres" in out
    assert "missing depth: 2 of 3 colour frames have no depth image within 20 ms" in out


def test_info_json(tum_file, capsys):
    rc, out, _ = info(capsys, str(tum_file), "--json")
    data = json.loads(out)
    assert rc == 0 and data["has_summary"] is True and data["message_count"] == 86
    channels = {c["topic"]: c for c in data["channels"]}
    assert channels[T.DEPTH_IMAGE]["count"] == 1 and channels[T.DEPTH_IMAGE]["schema"] == "foxglove.RawImage"
    assert channels[T.COLOR_IMAGE]["start_ns"] == 1305031102_211214000
    assert data["calibrations"][T.COLOR_CALIBRATION]["fx"] == 517.3
    assert data["metadata"]["recording"]["camera_model"] == "tum_fr1"
    assert abs(data["duration_s"] - 0.3902) < 1e-3


def test_info_on_truncated_file_suggests_recover(tmp_path, capsys):
    out = tmp_path / "rec.mcap"
    with McapWriter(out, {"source_format": "live"}, chunk_size=1000) as w:
        w.write(T.COLOR_CALIBRATION, calibration(0, "camera", INTR), 0)
        for i in range(30):
            t = i * 33_000_000
            w.write(T.COLOR_IMAGE, compressed_image(t, "camera", PNG, "png"), t)
    data = out.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rc, text, _ = info(capsys, str(cut))
    assert rc == 0
    assert "summary: NO" in text
    assert f"run `scenevggt recover {cut}`" in text
    assert "file is truncated" in text
    colour = next(line for line in text.splitlines() if line.strip().startswith(T.COLOR_IMAGE))
    count = int(colour.split("msgs")[0].split()[-1])
    assert 0 < count < 30
    assert "no colour" not in text and "missing depth: no depth channel" in text


def test_info_warns_about_gaps_and_non_monotonic_stamps(tmp_path, capsys):
    out = tmp_path / "bad.mcap"
    with open(out, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start()
        from mcap_protobuf.schema import build_file_descriptor_set
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

        sid = w.register_schema("foxglove.CompressedImage", "protobuf",
                                build_file_descriptor_set(CompressedImage).SerializeToString())
        did = w.register_schema("foxglove.RawImage", "protobuf", build_file_descriptor_set(RawImage).SerializeToString())
        cid = w.register_channel(T.COLOR_IMAGE, "protobuf", sid)
        dep = w.register_channel(T.DEPTH_IMAGE, "protobuf", did)
        times = [i * 33_000_000 for i in range(20)] + [2_000_000_000 + i * 33_000_000 for i in range(20)]
        times[5], times[6] = times[6], times[5]  # one step back
        for t in times:
            w.add_message(cid, t, compressed_image(t, "camera", PNG, "png").SerializeToString(), t)
        for t in sorted(times)[:10]:
            w.add_message(dep, t, depth_image_metres(t, "camera", np.ones((3, 4), np.float32)).SerializeToString(), t)
        w.add_metadata("x", {"a": "b"})
        w.finish()
    rc, text, _ = info(capsys, str(out))
    assert rc == 0
    assert f"{T.COLOR_IMAGE}: non-monotonic log times (1 messages earlier than the message before them)" in text
    assert f"{T.COLOR_IMAGE}: gap of 1.373 s before t=2.000000" in text
    assert "missing depth: 30 of 40 colour frames have no depth image within 20 ms" in text
    assert "no colour calibration channel" in text
    assert "no 'recording' metadata record" in text


def test_info_on_a_non_mcap_is_one_line(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_text("not an mcap")
    rc, out, err = info(capsys, str(bad))
    assert rc == 2 and err.strip() == f"scenevggt info: error: {bad}: not an MCAP file (bad magic bytes)"
    rc, out, err = info(capsys, str(tmp_path / "missing.mcap"))
    assert rc == 2 and "missing.mcap: no such file" in err


def test_info_on_a_replay_output_does_not_call_it_foreign(tmp_path, capsys):
    from replay_testkit import make_input, replay_to

    rec, out = make_input(tmp_path / "in.mcap", frames=6), tmp_path / "out.mcap"
    replay_to(rec, out)
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "no 'recording' metadata" not in text and "not written by a scenevggt" not in text
    bare = tmp_path / "bare.mcap"  # a file with neither record still gets the warning
    with McapWriter(bare, {"source_format": "live"}, metadata_name="other") as w:
        w.write(T.COLOR_CALIBRATION, calibration(0, "camera", INTR), 0)
    assert main(["info", str(bare)]) == 0
    assert "no 'recording' metadata record" in capsys.readouterr().out
