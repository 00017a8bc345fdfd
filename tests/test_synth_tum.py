"""`scenevggt synth --format tum`: the TUM folder layout, exact stamps, depth x5000, and the TUM converter's answers."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from converters.synthetic import SynthConfig, generate_synthetic_tum, iter_synthetic_frames
from converters.synthetic.write_tum import tum_stamp
from data_schemas import FrameSource
from data_schemas.errors import OutputError

CONFIG = SynthConfig(frames=10, width=160, height=120)


@pytest.fixture(scope="module")
def tum_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tum") / "seq"
    generate_synthetic_tum(out, CONFIG)
    return out


def _entries(path: Path) -> list[list[str]]:
    return [line.split() for line in path.read_text().splitlines() if line and not line.startswith("#")]


def test_layout_headers_and_stamps(tum_folder):
    assert sorted(p.name for p in tum_folder.iterdir()) == ["depth", "depth.txt", "groundtruth.txt",
                                                            "intrinsics.txt", "rgb", "rgb.txt"]
    assert tum_folder.joinpath("rgb.txt").read_text().splitlines()[0] == "# color images"
    assert tum_folder.joinpath("depth.txt").read_text().splitlines()[0] == "# depth maps"
    gt_head = tum_folder.joinpath("groundtruth.txt").read_text().splitlines()
    assert gt_head[0] == "# ground truth trajectory" and gt_head[2] == "# timestamp tx ty tz qx qy qz qw"
    rgb = _entries(tum_folder / "rgb.txt")
    assert [r[0] for r in rgb[:3]] == ["1700000000.000000", "1700000000.033333", "1700000000.066666"]
    assert all(r[1] == f"rgb/{r[0]}.png" and (tum_folder / r[1]).is_file() for r in rgb)
    assert [d[0] for d in _entries(tum_folder / "depth.txt")] == [r[0] for r in rgb]
    assert len(list((tum_folder / "depth").iterdir())) == CONFIG.frames
    assert tum_stamp(1_700_000_001_234_567_000) == "1700000001.234567"


def test_images_depth_scale_and_poses_match_the_render(tum_folder):
    frames = list(iter_synthetic_frames(CONFIG))
    gt = _entries(tum_folder / "groundtruth.txt")
    for frame, line in zip(frames, gt):
        stamp = tum_stamp(frame.timestamp_ns)
        assert line[0] == stamp
        rgb = cv2.cvtColor(cv2.imread(str(tum_folder / "rgb" / f"{stamp}.png")), cv2.COLOR_BGR2RGB)
        assert np.array_equal(rgb, frame.rgb)
        depth = cv2.imread(str(tum_folder / "depth" / f"{stamp}.png"), cv2.IMREAD_UNCHANGED)
        assert depth.dtype == np.uint16
        assert np.max(np.abs(depth / 5000.0 - frame.depth)) <= 0.5 / 5000 + 1e-6
        assert np.allclose([float(v) for v in line[1:4]], frame.T_world_camera[:3, 3], atol=1e-6)
    intr = _entries(tum_folder / "intrinsics.txt")
    assert intr[0] == ["color", "160", "120", "131.25", "131.25", "79.5", "59.5"]


def test_tum_converter_reads_it_back_with_the_known_answers(tum_folder, tmp_path, assert_valid_mcap):
    from converters.tum.convert import TumOptions, convert_tum

    out = tmp_path / "from_tum.mcap"
    convert_tum(tum_folder, out, TumOptions(camera="ros"))
    assert_valid_mcap(out)
    frames = list(iter_synthetic_frames(CONFIG))
    converted = list(FrameSource(out))
    assert len(converted) == len(frames)
    for got, truth in zip(converted, frames):
        assert got.timestamp_ns == truth.timestamp_ns
        assert np.array_equal(got.rgb, truth.rgb)
        assert np.nanmax(np.abs(got.depth - truth.depth)) <= 0.5 / 5000 + 1e-6
        assert np.allclose(got.gt_T_world_camera, truth.T_world_camera, atol=1e-5)
        assert (got.intrinsics.fx, got.intrinsics.cx, got.intrinsics.cy) == pytest.approx((131.25, 79.5, 59.5))


def test_existing_folder_needs_force_and_a_foreign_folder_is_never_replaced(tmp_path):
    out = tmp_path / "seq"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(OutputError, match="already exists"):
        generate_synthetic_tum(out, SynthConfig(frames=2, width=32, height=24))
    with pytest.raises(OutputError, match="not a TUM folder"):
        generate_synthetic_tum(out, SynthConfig(frames=2, width=32, height=24), force=True)
    assert (out / "mine.txt").read_text() == "keep"
    fresh = tmp_path / "fresh"
    generate_synthetic_tum(fresh, SynthConfig(frames=2, width=32, height=24))
    generate_synthetic_tum(fresh, SynthConfig(frames=3, width=32, height=24), force=True)
    assert len(_entries(fresh / "rgb.txt")) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fresh", "seq"]  # no temporaries left
