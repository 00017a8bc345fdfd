"""The project's bad-input corpus: every command and format fed damaged files, bombs, bad flags and configs.

Each case is generated on the fly (small files under a temporary folder) and run in-process through the CLI's
`main()`. For every case: the exit code, exactly one error line on stderr naming the file (or flag) at fault,
no traceback, nothing at the target path, no temporary or partial file left, the inputs byte-for-byte
unchanged, and a bounded peak of Python-tracked memory (numpy and the zip reader report to tracemalloc).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import tracemalloc
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import lzfse
import numpy as np
import pytest
from mcap.writer import Writer
from mcap_protobuf.schema import build_file_descriptor_set

from data_schemas import McapFile
from data_schemas import topics as T
from data_schemas.messages import calibration, compressed_image, pose_in_frame, raw_image
from data_schemas.writer import McapWriter
from replay_testkit import INTRINSICS, PERIOD_NS, T0_NS, gt_pose, make_input
from scenevggt.cli import main

PIPELINE = ["--pipeline", "replay_testkit:make_pipeline", "--no-progress"]
PEAK_BYTES = 500 * 1024 * 1024
LEFTOVER = re.compile(r"(^\..*\.tmp$)|(\.partial$)|(\.incomplete\.mcap$)")
PROGRESS_LINE = re.compile(r"\d+%\||it/s|frame/s|\?it")


@dataclass
class Case:
    argv: list[str]
    names: tuple[str, ...]  # the error line must contain one of these (the file, or the flag, at fault)
    target: Path | None = None  # must not exist afterwards (or keep its bytes, when it existed before)
    rc: int = 2
    extra_inputs: list[Path] = field(default_factory=list)


# --- the good inputs the cases damage -------------------------------------------------------------------
@pytest.fixture(scope="session")
def base(tmp_path_factory, fixtures_dir) -> Path:
    from test_record3d import make_r3d
    from test_rosbag import make_bag

    d = tmp_path_factory.mktemp("bad_inputs_base")
    make_input(d / "good.mcap", 6)
    _write_uncompressed(d / "plain.mcap")
    make_r3d(d / "good.r3d", 3)
    make_bag(d / "good.bag", "ros1", n=4)
    seq = d / "seq-01"
    seq.mkdir()
    src = fixtures_dir / "sevenscenes_redkitchen_seq01_first10" / "seq-01"
    for i in range(3):
        for kind in ("color.jpg", "depth.png", "pose.txt"):
            shutil.copy(src / f"frame-{i:06d}.{kind}", seq / f"frame-{i:06d}.{kind}")
    lines = ["# t tx ty tz qx qy qz qw"] + [f"{i * 0.1:.3f} {i * 0.1:.3f} 0 0 0 0 0 1" for i in range(20)]
    (d / "traj.txt").write_text("\n".join(lines) + "\n")
    return d


def _write_uncompressed(path: Path) -> None:
    """A good recording with uncompressed chunks: flipped bytes there are only caught by the chunk CRC."""
    with McapWriter(path, {"source_format": "test"}, compression="none") as w:
        w.write(T.COLOR_CALIBRATION, calibration(T0_NS, T.CAMERA_FRAME, INTRINSICS), T0_NS)
        for i in range(6):
            t = T0_NS + i * PERIOD_NS
            png = cv2.imencode(".png", np.full((INTRINSICS.height, INTRINSICS.width, 3), 40 + i, np.uint8))[1]
            w.write(T.COLOR_IMAGE, compressed_image(t, T.CAMERA_FRAME, png.tobytes(), "png"), t)
            w.write(T.GT_POSE, pose_in_frame(t, T.WORLD_FRAME, gt_pose(i)), t)


# --- MCAP damage --------------------------------------------------------------------------------------
def _flip_in_chunk(src: Path, dst: Path, where: float, count: int = 64) -> Path:
    chunk = McapFile(src).summary.chunk_indexes[0]
    data = bytearray(src.read_bytes())
    lo = chunk.chunk_start_offset + 64  # past the chunk's own header fields
    hi = chunk.chunk_start_offset + chunk.chunk_length - count
    start = int(lo + (hi - lo) * where)
    for i in range(start, start + count):
        data[i] ^= 0xA5
    dst.write_bytes(bytes(data))
    return dst


def _truncate(src: Path, dst: Path, fraction: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


def _raw_mcap(dst: Path, color: tuple[str, str, bytes, str, bytes] | None, calib=None, depth=None) -> Path:
    """A file from the library writer, so channels can carry what our writer refuses to write."""
    with open(dst, "wb") as f:
        w = Writer(f)
        w.start()
        c = calib or calibration(T0_NS, T.CAMERA_FRAME, INTRINSICS)
        descriptor = build_file_descriptor_set(type(c)).SerializeToString()
        sid = w.register_schema(c.DESCRIPTOR.full_name, "protobuf", descriptor)
        cid = w.register_channel(T.COLOR_CALIBRATION, "protobuf", sid)
        w.add_message(cid, T0_NS, c.SerializeToString(), T0_NS)
        if color is not None:
            schema_name, schema_encoding, schema_data, message_encoding, payload = color
            s2 = w.register_schema(schema_name, schema_encoding, schema_data)
            c2 = w.register_channel(T.COLOR_IMAGE, message_encoding, s2)
            for i in range(3):
                w.add_message(c2, T0_NS + i * PERIOD_NS, payload, T0_NS + i * PERIOD_NS)
        if depth is not None:
            s3 = w.register_schema(depth.DESCRIPTOR.full_name, "protobuf",
                                   build_file_descriptor_set(type(depth)).SerializeToString())
            c3 = w.register_channel(T.DEPTH_IMAGE, "protobuf", s3)
            for i in range(3):
                w.add_message(c3, T0_NS + i * PERIOD_NS, depth.SerializeToString(), T0_NS + i * PERIOD_NS)
        w.finish()
    return dst


def _png() -> bytes:
    return cv2.imencode(".png", np.zeros((INTRINSICS.height, INTRINSICS.width, 3), np.uint8))[1].tobytes()


def _good_color():
    msg = compressed_image(T0_NS, T.CAMERA_FRAME, _png(), "png")
    return ("foxglove.CompressedImage", "protobuf", build_file_descriptor_set(type(msg)).SerializeToString(),
            "protobuf", msg.SerializeToString())


def _bad_k(value: float):
    msg = calibration(T0_NS, T.CAMERA_FRAME, INTRINSICS)
    del msg.K[:]
    msg.K.extend([value, 0, value, 0, value, value, 0, 0, 1])
    return msg


def _short_depth():
    msg = raw_image(T0_NS, T.CAMERA_FRAME, np.ones((INTRINSICS.height, INTRINSICS.width), np.float32), "32FC1")
    msg.data = msg.data[:100]
    return msg


MCAP_DAMAGE: dict[str, Callable[[Path, Path], Path]] = {
    "empty": lambda b, d: _write(d / "x.mcap", b""),
    "magic_only": lambda b, d: _write(d / "x.mcap", b"\x89MCAP0\r\n"),
    "random_bytes": lambda b, d: _write(d / "x.mcap", np.random.default_rng(1).bytes(4096)),
    "text": lambda b, d: _write(d / "x.mcap", b"this is not a recording\n"),
    "directory": lambda b, d: _mkdir(d / "x.mcap"),
    "missing": lambda b, d: d / "x.mcap",
    "cut_10pct": lambda b, d: _truncate(b / "good.mcap", d / "x.mcap", 0.10),
    "cut_50pct": lambda b, d: _truncate(b / "good.mcap", d / "x.mcap", 0.50),
    "cut_90pct": lambda b, d: _truncate(b / "good.mcap", d / "x.mcap", 0.90),
    "cut_header": lambda b, d: _truncate(b / "good.mcap", d / "x.mcap", 0.004),
    "lz4_flip_start": lambda b, d: _flip_in_chunk(b / "good.mcap", d / "x.mcap", 0.0),
    "lz4_flip_mid": lambda b, d: _flip_in_chunk(b / "good.mcap", d / "x.mcap", 0.5),
    "lz4_flip_end": lambda b, d: _flip_in_chunk(b / "good.mcap", d / "x.mcap", 1.0, 16),
    "crc_flip_start": lambda b, d: _flip_in_chunk(b / "plain.mcap", d / "x.mcap", 0.05),
    "crc_flip_mid": lambda b, d: _flip_in_chunk(b / "plain.mcap", d / "x.mcap", 0.5, 8),
    "crc_flip_end": lambda b, d: _flip_in_chunk(b / "plain.mcap", d / "x.mcap", 0.95, 4),
    "garbage_schema": lambda b, d: _raw_mcap(d / "x.mcap", ("x.Unknown", "protobuf", b"\x12\x34garbage\xff", "protobuf",
                                                           b"\x01")),
    "garbage_image_bytes": lambda b, d: _raw_mcap(d / "x.mcap", _good_color()[:4] + (b"\x0a\x05\xff\xff",)),
    "json_colour": lambda b, d: _raw_mcap(d / "x.mcap", ("foxglove.CompressedImage", "jsonschema", b"{}", "json",
                                                        json.dumps({"data": "abc", "format": "png"}).encode())),
    "no_colour": lambda b, d: _raw_mcap(d / "x.mcap", None),
    "K_zero": lambda b, d: _raw_mcap(d / "x.mcap", _good_color(), calib=_bad_k(0.0)),
    "K_nan": lambda b, d: _raw_mcap(d / "x.mcap", _good_color(), calib=_bad_k(math.nan)),
    "depth_too_short": lambda b, d: _raw_mcap(d / "x.mcap", _good_color(), depth=_short_depth()),
    "not_a_png": lambda b, d: _raw_mcap(d / "x.mcap", ("foxglove.CompressedImage", "protobuf",
                                                      _good_color()[2], "protobuf",
                                                      compressed_image(T0_NS, T.CAMERA_FRAME, b"\x89PNG junk",
                                                                       "png").SerializeToString())),
}


CONTENT_DAMAGE = {"garbage_image_bytes", "not_a_png", "depth_too_short", "K_zero", "K_nan", "json_colour", "no_colour"}


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _mkdir(path: Path) -> Path:
    path.mkdir()
    return path


def _mcap_cases() -> dict[str, Callable[[Path, Path], Case]]:
    cases: dict[str, Callable[[Path, Path], Case]] = {}
    for name, damage in MCAP_DAMAGE.items():
        def replay_case(b, d, damage=damage):
            src = damage(b, d / "in")
            return Case(["replay", str(src), "-o", str(d / "out" / "o.mcap"), *PIPELINE], (str(src),),
                        d / "out" / "o.mcap")

        def segment_case(b, d, damage=damage):
            src = damage(b, d / "in")
            return Case(["segment", str(src), "-o", str(d / "out" / "o.mcap"), "--segmenter", "recorded"], (str(src),),
                        d / "out" / "o.mcap")

        def diff_case(b, d, damage=damage):
            src = damage(b, d / "in")
            return Case(["diff", str(b / "good.mcap"), str(src), "--json", str(d / "out" / "d.json")], (str(src),),
                        d / "out" / "d.json")

        def eval_case(b, d, damage=damage):
            src = damage(b, d / "in")
            return Case(["eval", str(src), "--gt", str(b / "traj.txt"), "--json", str(d / "out" / "e.json")],
                        (str(src),), d / "out" / "e.json")

        cases[f"replay-{name}"] = replay_case
        cases[f"segment-{name}"] = segment_case
        if name not in CONTENT_DAMAGE:  # readable MCAPs with other content: diff rightly says "different"
            cases[f"diff-{name}"] = diff_case
        if name not in CONTENT_DAMAGE:  # eval reads poses only: image damage is not its business
            cases[f"eval-{name}"] = eval_case
    for name in ("empty", "magic_only", "random_bytes", "text", "directory", "missing", "cut_header"):
        def info_case(b, d, damage=MCAP_DAMAGE[name]):
            src = damage(b, d / "in")
            return Case(["info", str(src)], (str(src),))

        def seats_case(b, d, damage=MCAP_DAMAGE[name]):
            src = damage(b, d / "in")
            return Case(["seats", str(src)], (str(src),))

        def recover_case(b, d, damage=MCAP_DAMAGE[name]):
            src = damage(b, d / "in")
            return Case(["recover", str(src), "-o", str(d / "out" / "r.mcap")], (str(src),), d / "out" / "r.mcap")

        cases[f"info-{name}"] = info_case
        cases[f"seats-{name}"] = seats_case
        cases[f"recover-{name}"] = recover_case
    return cases


# --- flags and configs ------------------------------------------------------------------------------
def _replay_with(*flags: str, names: tuple[str, ...] = ()):
    def build(b, d):
        return Case(["replay", str(b / "good.mcap"), "-o", str(d / "out" / "o.mcap"), *PIPELINE, *flags],
                    names or (flags[0],), d / "out" / "o.mcap")
    return build


def _replay_config(content: bytes, what: str):
    def build(b, d):
        cfg = _write(d / "in" / "cfg.toml", content)
        return Case(["replay", str(b / "good.mcap"), "-o", str(d / "out" / "o.mcap"), *PIPELINE, "--config", str(cfg)],
                    (str(cfg),), d / "out" / "o.mcap")
    return build


FLAG_CASES: dict[str, Callable[[Path, Path], Case]] = {
    "replay-rate-nan": _replay_with("--rate", "nan", names=("--rate",)),
    "replay-rate-inf": _replay_with("--rate", "inf", names=("--rate",)),
    "replay-rate-negative": _replay_with("--rate", "-1", names=("--rate",)),
    "replay-rate-text": _replay_with("--rate", "fast", names=("--rate",)),
    "replay-every-zero": _replay_with("--every", "0", names=("--every",)),
    "replay-voxel-nan": _replay_with("--set", "geometry.voxel_size=nan", names=("geometry.voxel_size",)),
    "replay-voxel-inf": _replay_with("--set", "geometry.voxel_size=inf", names=("geometry.voxel_size",)),
    "replay-set-unknown": _replay_with("--set", "geometry.nope=1", names=("geometry.nope",)),
    "replay-set-no-equals": _replay_with("--set", "geometry.block_size", names=("geometry.block_size",)),
    "replay-block-size-zero": _replay_with("--block-size", "0", names=("block_size",)),
    "replay-threads-zero": _replay_with("--threads", "0", names=("threads",)),
    "replay-seed-negative": _replay_with("--seed", "-3", names=("seed",)),
    "replay-device-cuda99": _replay_with("--device", "cuda:99", names=("cuda:99",)),
    "replay-device-gpu": _replay_with("--device", "gpu", names=("gpu",)),
    "replay-start-garbage": _replay_with("--start", "yesterday", names=("yesterday",)),
    "replay-pipeline-missing": _replay_with("--pipeline", "no_such_module:f", names=("no_such_module",)),
    "replay-config-binary": _replay_config(b"\xff\xfe\x00\x81binary", "binary"),
    "replay-config-bad-toml": _replay_config(b"[geometry\nblock_size = ", "toml"),
    "replay-config-unknown-key": _replay_config(b"[geometry]\nwarp = 9\n", "key"),
    "replay-config-nan": _replay_config(b"[geometry]\nvoxel_size = nan\n", "nan"),
    "replay-config-wrong-type": _replay_config(b"seed = \"three\"\n", "type"),
    "replay-config-missing": lambda b, d: Case(["replay", str(b / "good.mcap"), "-o", str(d / "out" / "o.mcap"),
                                                 *PIPELINE, "--config", str(d / "in" / "none.toml")],
                                                (str(d / "in" / "none.toml"),), d / "out" / "o.mcap"),
    "replay-output-is-input": lambda b, d: _same_path_case(b, d, "replay"),
    "replay-output-folder-missing": lambda b, d: Case(["replay", str(b / "good.mcap"), "-o",
                                                       str(d / "out" / "nope" / "o.mcap"), *PIPELINE],
                                                      (str(d / "out" / "nope"),), d / "out" / "nope" / "o.mcap"),
    "replay-output-is-folder": lambda b, d: Case(["replay", str(b / "good.mcap"), "-o", str(_mkdir(d / "out" / "f")),
                                                  *PIPELINE], (str(d / "out" / "f"),)),
    "replay-output-exists": lambda b, d: _exists_case(b, d, ["replay", str(b / "good.mcap"), *PIPELINE]),
    "seats-at-nan": lambda b, d: Case(["seats", str(b / "good.mcap"), "--at", "nan"], ("--at",)),
    "seats-at-inf": lambda b, d: Case(["seats", str(b / "good.mcap"), "--at", "inf"], ("--at",)),
    "seats-no-answers": lambda b, d: Case(["seats", str(b / "good.mcap")], (str(b / "good.mcap"),)),
    "segment-output-is-input": lambda b, d: _same_path_case(b, d, "segment", "--segmenter", "recorded"),
    "recover-output-is-input": lambda b, d: _same_path_case(b, d, "recover"),
    "replay-output-hardlink": lambda b, d: _link_case(b, d, ["replay", *PIPELINE], "good.mcap", hard=True),
    "segment-output-hardlink": lambda b, d: _link_case(b, d, ["segment", "--segmenter", "recorded"], "good.mcap",
                                                       hard=True),
    "recover-output-hardlink": lambda b, d: _link_case(b, d, ["recover"], "good.mcap", hard=True),
    "recover-output-symlink": lambda b, d: _link_case(b, d, ["recover"], "good.mcap", hard=False),
    "recover-output-exists": lambda b, d: _exists_case(b, d, ["recover", str(b / "good.mcap")]),
}


def _same_path_case(b: Path, d: Path, command: str, *flags: str) -> Case:
    src = d / "in" / "x.mcap"
    shutil.copy(b / "good.mcap", src)
    extra = PIPELINE if command == "replay" else []
    return Case([command, str(src), "-o", str(src), "--force", *extra, *flags], (str(src),))


def _link_case(b: Path, d: Path, argv: list[str], name: str, *, hard: bool) -> Case:
    src = d / "in" / name
    shutil.copy(b / name, src)
    link = d / "in" / f"link{src.suffix}"
    if hard:
        os.link(src, link)
    else:
        link.symlink_to(src.name)
    return Case([*argv, str(src), "-o", str(link), "--force"], (str(link),), extra_inputs=[link])


def _exists_case(b: Path, d: Path, argv: list[str]) -> Case:
    out = _write(d / "in" / "exists.mcap", b"keep me")
    return Case([argv[0], *argv[1:2], "-o", str(out), *argv[2:]], (str(out),))


# --- eval: TUM text trajectories -------------------------------------------------------------------------
def _eval_text(text: str):
    def build(b, d):
        est = _write(d / "in" / "est.txt", text.encode())
        return Case(["eval", str(est), "--gt", str(b / "traj.txt"), "--json", str(d / "out" / "e.json")], (str(est),),
                    d / "out" / "e.json")
    return build


GOOD_ROW = "0.0 0 0 0 0 0 0 1\n"
EVAL_CASES = {
    "eval-nan-position": _eval_text(GOOD_ROW * 3 + "0.5 nan 0 0 0 0 0 1\n"),
    "eval-nan-quaternion": _eval_text(GOOD_ROW + "0.5 0 0 0 nan 0 0 1\n"),
    "eval-inf": _eval_text(GOOD_ROW + "0.5 inf 0 0 0 0 0 1\n"),
    "eval-zero-quaternion": _eval_text(GOOD_ROW + "0.5 0 0 0 0 0 0 0\n"),
    "eval-seven-values": _eval_text("0.5 0 0 0 0 0 1\n"),
    "eval-not-a-number": _eval_text("0.5 zero 0 0 0 0 0 1\n"),
    "eval-empty": _eval_text(""),
    "eval-comments-only": _eval_text("# nothing\n# here\n"),
    "eval-binary": lambda b, d: Case(["eval", str(_write(d / "in" / "est.txt", b"\xff\xfe\x00\x01" * 50)), "--gt",
                                      str(b / "traj.txt")], (str(d / "in" / "est.txt"),)),
    "eval-gt-nan": lambda b, d: Case(["eval", str(b / "traj.txt"), "--gt",
                                      str(_write(d / "in" / "gt.txt", b"0 0 0 0 0 0 0 1\n1 nan 0 0 0 0 0 1\n"))],
                                     (str(d / "in" / "gt.txt"),)),
    "eval-gt-missing": lambda b, d: Case(["eval", str(b / "traj.txt"), "--gt", str(d / "in" / "none.txt")],
                                         (str(d / "in" / "none.txt"),)),
}


# --- Record3D ---------------------------------------------------------------------------------------------
def _r3d(mutate: Callable[[zipfile.ZipFile, zipfile.ZipFile], None] | None = None, raw: bytes | None = None):
    def build(b, d):
        dst = d / "in" / "scan.r3d"
        if raw is not None:
            dst.write_bytes(raw)
        else:
            with zipfile.ZipFile(b / "good.r3d") as src, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as out:
                mutate(src, out)
        return Case(["convert", "record3d", str(dst), "-o", str(d / "out" / "o.mcap")], (str(dst),),
                    d / "out" / "o.mcap")
    return build


def _copy_except(src: zipfile.ZipFile, out: zipfile.ZipFile, skip: set[str]) -> None:
    for name in src.namelist():
        if name not in skip:
            out.writestr(name, src.read(name))


def _bomb(name: str, size: int):
    def mutate(src, out):
        _copy_except(src, out, {name})
        with out.open(name, "w", force_zip64=True) as f:
            block = b"\0" * (1 << 20)
            for _ in range(size >> 20):
                f.write(block)
    return mutate


def _metadata(change: Callable[[dict], object]):
    def mutate(src, out):
        meta = json.loads(src.read("metadata"))
        new = change(meta)
        _copy_except(src, out, {"metadata"})
        out.writestr("metadata", new if isinstance(new, (bytes, str)) else json.dumps(meta))
    return mutate


R3D_CASES = {
    "r3d-not-a-zip": _r3d(raw=b"PK\x03\x04 but not really a zip"),
    "r3d-empty": _r3d(raw=b""),
    "r3d-no-metadata": _r3d(lambda s, o: _copy_except(s, o, {"metadata"})),
    "r3d-metadata-not-json": _r3d(_metadata(lambda m: b"{not json")),
    "r3d-metadata-list": _r3d(_metadata(lambda m: b"[1, 2, 3]")),
    "r3d-metadata-missing-K": _r3d(_metadata(lambda m: m.pop("K"))),
    "r3d-metadata-huge-size": _r3d(_metadata(lambda m: m.update(w=10**7, h=10**7))),
    "r3d-metadata-zero-focal": _r3d(_metadata(lambda m: m.update(K=[0.0] * 9))),
    "r3d-metadata-poses-shape": _r3d(_metadata(lambda m: m.update(poses=[[1, 2, 3]]))),
    "r3d-no-frames": _r3d(lambda s, o: _copy_except(s, o, {n for n in s.namelist() if n.endswith(".jpg")})),
    "r3d-depth-bomb": _r3d(_bomb("rgbd/1.depth", 256 << 20)),
    "r3d-jpeg-bomb": _r3d(_bomb("rgbd/2.jpg", 256 << 20)),
    "r3d-metadata-bomb": _r3d(_bomb("metadata", 256 << 20)),
    "r3d-depth-not-lzfse": _r3d(lambda s, o: (_copy_except(s, o, {"rgbd/1.depth"}),
                                               o.writestr("rgbd/1.depth", b"not lzfse at all"))),
    "r3d-depth-wrong-size": _r3d(lambda s, o: (_copy_except(s, o, {"rgbd/1.depth"}),
                                                o.writestr("rgbd/1.depth", lzfse.compress(b"\0" * 40)))),
    "r3d-jpeg-garbage": _r3d(lambda s, o: (_copy_except(s, o, {"rgbd/1.jpg"}),
                                            o.writestr("rgbd/1.jpg", b"\xff\xd8\xff garbage"))),
    "r3d-output-is-input": lambda b, d: _convert_same(b, d, "record3d", "good.r3d"),
    "r3d-output-hardlink": lambda b, d: _link_case(b, d, ["convert", "record3d"], "good.r3d", hard=True),
    "r3d-output-symlink": lambda b, d: _link_case(b, d, ["convert", "record3d"], "good.r3d", hard=False),
}


def _convert_same(b: Path, d: Path, fmt: str, name: str) -> Case:
    src = d / "in" / name
    shutil.copy(b / name, src)
    return Case(["convert", fmt, str(src), "-o", str(src), "--force"], (str(src),))


# --- ROS bags ---------------------------------------------------------------------------------------------
def _bag(build_input: Callable[[Path, Path], Path]):
    def build(b, d):
        src = build_input(b, d / "in")
        return Case(["convert", "rosbag", str(src), "-o", str(d / "out" / "o.mcap")], (str(src),), d / "out" / "o.mcap")
    return build


def _flip_bag(b: Path, d: Path, where: float) -> Path:
    data = bytearray((b / "good.bag").read_bytes())
    start = int(len(data) * where)
    for i in range(start, start + 64):
        data[i] ^= 0xFF
    return _write(d / "flip.bag", bytes(data))


def _ros2_without_metadata(b: Path, d: Path) -> Path:
    from test_rosbag import make_bag

    make_bag(d / "r2", "ros2", n=2)
    (d / "r2" / "metadata.yaml").unlink()
    return d / "r2"


BAG_CASES = {
    "bag-flip-mid": _bag(lambda b, d: _flip_bag(b, d, 0.5)),
    "bag-cut-half": _bag(lambda b, d: _write(d / "cut.bag", (b / "good.bag").read_bytes()[: (b / "good.bag")
                                                                                        .stat().st_size // 2])),
    "bag-empty": _bag(lambda b, d: _write(d / "e.bag", b"")),
    "bag-random": _bag(lambda b, d: _write(d / "r.bag", np.random.default_rng(2).bytes(2048))),
    "bag-txt": _bag(lambda b, d: _write(d / "notes.txt", b"hello")),
    "bag-plain-folder": _bag(lambda b, d: _mkdir(d / "plain")),
    "bag-ros2-no-metadata": _bag(_ros2_without_metadata),
    "bag-missing": _bag(lambda b, d: d / "none.bag"),
    "bag-output-is-input": lambda b, d: _convert_same(b, d, "rosbag", "good.bag"),
    "bag-output-symlink": lambda b, d: _link_case(b, d, ["convert", "rosbag"], "good.bag", hard=False),
}


# --- 7-Scenes ---------------------------------------------------------------------------------------------
def _seven(pose_text: str | None = None, frame: int = 1, remove: str | None = None):
    def build(b, d):
        seq = d / "in" / "seq-01"
        shutil.copytree(b / "seq-01", seq)
        if pose_text is not None:
            (seq / f"frame-{frame:06d}.pose.txt").write_text(pose_text)
        if remove is not None:
            (seq / remove).unlink()
        culprit = seq / (remove or f"frame-{frame:06d}.pose.txt")
        return Case(["convert", "7scenes", str(seq), "-o", str(d / "out" / "o.mcap")], (str(culprit), str(seq)),
                    d / "out" / "o.mcap")
    return build


def _matrix_text(R: np.ndarray) -> str:
    T_ = np.eye(4)
    T_[:3, :3] = R
    T_[:3, 3] = [0.1, 0.2, 0.3]
    return "\n".join(" ".join(f"{v:.9f}" for v in row) for row in T_) + "\n"


SEVEN_CASES = {
    "7s-scaled-rotation": _seven(_matrix_text(np.eye(3) * 1.1)),
    "7s-reflection": _seven(_matrix_text(np.diag([1.0, 1.0, -1.0]))),
    "7s-sheared": _seven(_matrix_text(np.array([[1.0, 0.05, 0], [0, 1, 0], [0, 0, 1]]))),
    "7s-pose-3x3": _seven("1 0 0\n0 1 0\n0 0 1\n"),
    "7s-pose-text": _seven("not a pose\n"),
    "7s-bad-last-row": _seven("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n"),
    "7s-missing-depth": _seven(remove="frame-000001.depth.png"),
    "7s-missing-folder": lambda b, d: _missing_folder(d, "7scenes"),
}


# --- other converters, synth, record ----------------------------------------------------------------------
def _missing_folder(d: Path, fmt: str) -> Case:
    src, out = d / "in" / "nope", d / "out" / "o.mcap"
    return Case(["convert", fmt, str(src), "-o", str(out)], (str(src),), out)


def _empty_folder(d: Path, fmt: str) -> Case:
    src, out = _mkdir(d / "in" / "empty"), d / "out" / "o.mcap"
    return Case(["convert", fmt, str(src), "-o", str(out)], (str(src),), out)


def _calibration_case(text: str):
    def build(b, d):
        cal = _write(d / "in" / "cam.yaml", text.encode())
        out = d / "out" / "rec.mcap"
        return Case(["record", "synthetic:16x16", "-o", str(out), "--calibration", str(cal), "--quiet",
                     "--duration", "0.2"], (str(cal),), out)
    return build


PY_TAG = '!!python/object/apply:os.system ["echo PAYLOAD-RAN"]'
ROS_640 = ("image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
           "  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")


def _record_with(*flags: str, names: tuple[str, ...]):
    def build(b, d):
        out = d / "out" / "rec.mcap"
        return Case(["record", "synthetic:16x16", "-o", str(out), "--quiet", "--duration", "0.2", *flags], names, out)
    return build


OTHER_CASES = {
    "tum-missing-folder": lambda b, d: _missing_folder(d, "tum"),
    "tum-empty-folder": lambda b, d: _empty_folder(d, "tum"),
    "tum-garbage-lists": lambda b, d: _tum_garbage(d),
    "stray-missing-folder": lambda b, d: _missing_folder(d, "stray"),
    "stray-empty-folder": lambda b, d: _empty_folder(d, "stray"),
    "synth-output-exists": lambda b, d: Case(["synth", "-o", str(_write(d / "in" / "s.mcap", b"keep")), "--frames",
                                              "2", "--width", "32", "--height", "24"], (str(d / "in" / "s.mcap"),)),
    "synth-output-folder-missing": lambda b, d: Case(["synth", "-o", str(d / "out" / "nope" / "s.mcap"), "--frames",
                                                      "2", "--width", "32", "--height", "24"],
                                                     (str(d / "out" / "nope"),), d / "out" / "nope" / "s.mcap"),
    "record-queue-negative": _record_with("--queue", "-5", names=("--queue",)),
    "record-queue-zero": _record_with("--queue", "0", names=("--queue",)),
    "record-fps-nan": _record_with("--fps", "nan", names=("--fps",)),
    "record-duration-negative": _record_with("--duration", "-1", names=("--duration",)),
    "record-duration-nan": _record_with("--duration", "nan", names=("--duration",)),
    "record-width-zero": _record_with("--width", "0", names=("--width",)),
    "record-jpeg-quality-zero": _record_with("--jpeg-quality", "0", names=("--jpeg-quality",)),
    "record-start-time-nan": _record_with("--start-time", "nan", names=("--start-time",)),
    "record-missing-source": lambda b, d: Case(["record", str(d / "in" / "none.mp4"), "-o", str(d / "out" / "r.mcap")],
                                               (str(d / "in" / "none.mp4"),), d / "out" / "r.mcap"),
    "record-calib-python-tag-opencv": _calibration_case(f"%YAML:1.0\n---\ncamera_matrix: {PY_TAG}\n"),
    "record-calib-python-tag-data": _calibration_case(
        f"%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: {PY_TAG}\n"),
    "record-calib-python-tag-ros": _calibration_case(f"camera_matrix: {PY_TAG}\n"),
    "record-calib-aspect": _calibration_case(ROS_640),
    "record-calib-zero-focal": _calibration_case(ROS_640.replace("500, 0, 320, 0, 500", "0, 0, 320, 0, 0")),
    "record-calib-not-yaml": _calibration_case("camera_matrix: [1, 2\n"),
    "record-calib-binary": lambda b, d: _calib_binary(d),
    "record-calib-missing": lambda b, d: Case(["record", "synthetic:16x16", "-o", str(d / "out" / "r.mcap"),
                                               "--calibration", str(d / "in" / "none.yaml"), "--quiet"],
                                              (str(d / "in" / "none.yaml"),), d / "out" / "r.mcap"),
}


def _live(*flags: str, names: tuple[str, ...] | None = None, calib: str | None = None):
    def build(b, d):
        out, session = d / "out" / "live.mcap", d / "out" / "session.mcap"
        extra = list(flags)
        culprit = names
        if calib is not None:
            cal = _write(d / "in" / "cam.yaml", calib.encode())
            extra += ["--calibration", str(cal)]
            culprit = (str(cal),)
        return Case(["live", "synthetic:16x16", "-o", str(out), "--record", str(session), "--quiet", "--duration",
                     "0.3", "--pipeline", "replay_testkit:make_pipeline", *extra], culprit, out,
                    extra_inputs=[])
    return build


LIVE_CASES = {
    "live-calib-aspect": _live(calib=ROS_640),
    "live-calib-python-tag": _live(calib=f"%YAML:1.0\n---\ncamera_matrix: {PY_TAG}\n"),
    "live-queue-negative": _live("--queue", "-5", names=("--queue",)),
    "live-fps-nan": _live("--fps", "nan", names=("--fps",)),
    "live-rate-of-config-nan": _live("--set", "geometry.voxel_size=nan", names=("geometry.voxel_size",)),
    "live-device-cuda99": _live("--device", "cuda:99", names=("cuda:99",)),
}


def _calib_binary(d: Path) -> Case:
    cal = _write(d / "in" / "cam.yaml", b"\x00\xff\xfe" * 100)
    out = d / "out" / "r.mcap"
    return Case(["record", "synthetic:16x16", "-o", str(out), "--calibration", str(cal), "--quiet"], (str(cal),), out)


def _tum_garbage(d: Path) -> Case:
    seq = d / "in" / "tum"
    seq.mkdir()
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt"):
        (seq / name).write_bytes(b"\xff\xfe garbage \x00\n1 2 3\n")
    return Case(["convert", "tum", str(seq), "-o", str(d / "out" / "o.mcap")], (str(seq),), d / "out" / "o.mcap")


CASES: dict[str, Callable[[Path, Path], Case]] = {**_mcap_cases(), **FLAG_CASES, **EVAL_CASES, **R3D_CASES,
                                                  **BAG_CASES, **SEVEN_CASES, **OTHER_CASES, **LIVE_CASES}


def test_corpus_is_large_and_covers_every_command():
    assert len(CASES) >= 150
    commands = {name.split("-")[0] for name in CASES}
    assert {"replay", "segment", "diff", "eval", "info", "seats", "recover", "r3d", "bag", "7s", "tum", "stray",
            "synth", "record", "live"} <= commands


# --- the check --------------------------------------------------------------------------------------------
def _digests(paths: list[Path]) -> dict[str, str]:
    out = {}
    for root in paths:
        if root.is_symlink():
            out[str(root)] = "link:" + os.readlink(root)
            continue
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file()) if root.is_dir() else []
        for p in files:
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _leftovers(folders: list[Path]) -> list[str]:
    found = []
    for folder in folders:
        if folder.is_dir():
            found += [str(p) for p in folder.rglob("*") if LEFTOVER.search(p.name)]
    return found


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input(name, base, tmp_path, capsys):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    case = CASES[name](base, tmp_path)
    watched = [base, tmp_path / "in", *case.extra_inputs]
    before = _digests(watched)
    target_before = case.target.read_bytes() if case.target is not None and case.target.is_file() else None
    capsys.readouterr()
    tracemalloc.start()
    try:
        try:
            rc = main(case.argv)
        except SystemExit as exc:  # argparse's own refusals
            rc = exc.code
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "Traceback" not in out, err
    assert rc == case.rc, f"{case.argv}: exit {rc}\nstdout: {out}\nstderr: {err}"
    lines = [line for line in err.splitlines() if line.strip() and not PROGRESS_LINE.search(line)]
    errors = [line for line in lines if ": error:" in line]
    assert len(errors) == 1, err
    assert errors[0] == lines[-1] and all(line.startswith("usage:") or line.startswith(" ") or line == errors[0]
                                          for line in lines), err
    assert any(n in errors[0] for n in case.names), f"{errors[0]!r} names none of {case.names}"
    if case.target is not None:
        if target_before is None:
            assert not case.target.exists(), f"{case.target} was written"
        else:
            assert case.target.read_bytes() == target_before
    assert not _leftovers([tmp_path, base]), _leftovers([tmp_path, base])
    assert _digests(watched) == before, "an input was modified"
    assert peak < PEAK_BYTES, f"peak traced memory {peak / 1e6:.0f} MB"
    assert "PAYLOAD-RAN" not in out + err


# --- what is not an error: CRC damage is still reported by `info` -----------------------------------------
def test_info_reports_crc_mismatch(base, tmp_path, capsys):
    bad = _flip_in_chunk(base / "plain.mcap", tmp_path / "x.mcap", 0.5, 8)
    assert main(["info", str(base / "plain.mcap")]) == 0
    assert "crc" not in capsys.readouterr().out.lower()
    main(["info", str(bad)])
    out = capsys.readouterr().out
    assert "crc validation failed" in out and "warnings: none" not in out


def test_r3d_bomb_is_refused_from_its_header(base, tmp_path):
    """A 1 GiB zero-filled depth member is refused without inflating it: peak memory stays small."""
    from converters.record3d.convert import convert_record3d
    from scenevggt.errors import InputError

    src = tmp_path / "bomb.r3d"
    with zipfile.ZipFile(base / "good.r3d") as s, zipfile.ZipFile(src, "w", zipfile.ZIP_DEFLATED) as o:
        _bomb("rgbd/1.depth", 1 << 30)(s, o)
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match=r"rgbd/1\.depth declares 1073741824 bytes"):
            convert_record3d(src, tmp_path / "o.mcap")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 64 * 1024 * 1024
    assert not (tmp_path / "o.mcap").exists()


def test_outputs_get_the_umask_mode(base, tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "o.mcap"
        assert main(["replay", str(base / "good.mcap"), "-o", str(out), *PIPELINE]) == 0
        assert out.stat().st_mode & 0o777 == 0o644
        os.umask(0o002)
        out2 = tmp_path / "o2.mcap"
        assert main(["recover", str(base / "good.mcap"), "-o", str(out2)]) == 0
        assert out2.stat().st_mode & 0o777 == 0o664
    finally:
        os.umask(old)


def test_frame_decoding_errors_name_the_file(tmp_path):
    from data_schemas import FrameSource
    from scenevggt.errors import ContractError

    src = _raw_mcap(tmp_path / "x.mcap", _good_color(), depth=_short_depth())
    with pytest.raises(ContractError, match=rf"^{re.escape(str(src))}: {T.DEPTH_IMAGE} at t=\d+ ns: RawImage"):
        list(FrameSource(src))


def test_calibration_with_zero_k_is_refused(tmp_path):
    from data_schemas import FrameSource
    from scenevggt.errors import ContractError

    src = _raw_mcap(tmp_path / "x.mcap", _good_color(), calib=_bad_k(0.0))
    with pytest.raises(ContractError, match="impossible: K has fx=0.0"):
        FrameSource(src)


def test_sevenscenes_keeps_real_poses(fixtures_dir):
    """The refusal threshold leaves the real (slightly skewed) KinectFusion poses alone."""
    from converters.sevenscenes.convert import MAX_ROTATION_CORRECTION, camera_pose
    from data_schemas.transforms import orthonormalize

    poses = sorted((fixtures_dir / "sevenscenes_redkitchen_seq01_first10" / "seq-01").glob("*.pose.txt"))
    worst = 0.0
    for p in poses:
        raw = np.loadtxt(p)
        worst = max(worst, float(np.abs(raw[:3, :3] - orthonormalize(raw[:3, :3])).max()))
        assert camera_pose(p) is not None
    assert 0 < worst < MAX_ROTATION_CORRECTION / 3


def test_offline_hub_fails_fast(tmp_path, monkeypatch):
    """An unreachable hub is reported in seconds, not after ~50 s of retries."""
    import time

    from huggingface_hub import constants

    from scenevggt.errors import CheckpointError
    from scenevggt.model.weights import resolve_checkpoint

    monkeypatch.setattr(constants, "ENDPOINT", "https://hub.invalid")
    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    monkeypatch.delenv("HTTPS_PROXY", raising=False)
    monkeypatch.delenv("https_proxy", raising=False)
    t0 = time.monotonic()
    with pytest.raises(CheckpointError, match="unreachable.*hub.invalid.*--weights"):
        resolve_checkpoint("someone/some-model", cache_dir=str(tmp_path))
    assert time.monotonic() - t0 < 10


def test_mismatched_weights_message_is_short(tmp_path):
    import torch
    from safetensors.torch import save_file

    from scenevggt.errors import CheckpointError
    from scenevggt.model import load_weights
    from scenevggt.model.config import VGGTConfig
    from scenevggt.model.vggt import VGGT
    from test_model_checkpoint import TINY

    state = VGGT(VGGTConfig(**TINY)).state_dict()
    bad = {k: torch.zeros(3) for k in list(state)[:40]}
    path = tmp_path / "bad.safetensors"
    save_file(bad, str(path))
    with pytest.raises(CheckpointError) as err:
        load_weights(VGGT(VGGTConfig(**TINY)), path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "--help" in message
    assert "40 shape mismatches" in message and "(37 more)" in message
    assert len(message) < 1500


def test_a_readout_that_is_not_a_time_is_refused_naming_the_file(tmp_path):
    from data_schemas import metadata as M
    from data_schemas.errors import ContractError
    from data_schemas.frames import color_readout_s

    path = tmp_path / "ok.mcap"  # only named in the message
    assert color_readout_s(path, {}) == 0.0 and color_readout_s(path, {M.COLOR_READOUT_S: "0.03"}) == 0.03
    for bad in ("25", "fast", "-0.01", "nan"):
        with pytest.raises(ContractError, match=rf"ok.mcap: metadata {M.COLOR_READOUT_S}='{bad}' is not a readout"):
            color_readout_s(path, {M.COLOR_READOUT_S: bad})
