"""Bad TUM input: one clear line naming the file (and line), exit code 2, no traceback, nothing at the target."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from scenevggt.cli import main


@pytest.fixture
def seq(tmp_path, fixtures_dir) -> Path:
    dst = tmp_path / "rgbd_dataset_freiburg1_xyz"
    shutil.copytree(fixtures_dir / "tum_fr1_xyz_frames", dst)
    return dst


def fails(capsys, src: Path, out: Path, *extra: str) -> str:
    """Run the converter, expect failure; return the single error line."""
    rc = main(["convert", "tum", str(src), "-o", str(out), *extra])
    captured = capsys.readouterr()
    assert rc == 2, captured
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]  # the writer cleaned up
    return lines[0]


def test_missing_list_file(seq, tmp_path, capsys):
    (seq / "depth.txt").unlink()
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert line == f"scenevggt convert tum: error: {seq / 'depth.txt'}: no such file"


def test_missing_sequence_folder(tmp_path, capsys):
    line = fails(capsys, tmp_path / "nowhere", tmp_path / "o.mcap")
    assert f"{tmp_path / 'nowhere'}: no such folder" in line


def test_list_line_naming_a_missing_image(seq, tmp_path, capsys):
    with open(seq / "rgb.txt", "a") as f:
        f.write("1305031102.500000 rgb/1305031102.500000.png\n")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert line.endswith(f"{seq / 'rgb.txt'}:7: rgb/1305031102.500000.png: no such file")


def test_malformed_list_line(seq, tmp_path, capsys):
    text = (seq / "groundtruth.txt").read_text().splitlines()
    text[5] = "1305031102.1200 1.0 2.0"
    (seq / "groundtruth.txt").write_text("\n".join(text) + "\n")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{seq / 'groundtruth.txt'}:6: expected 'timestamp tx ty tz qx qy qz qw'" in line


@pytest.mark.parametrize("cut", ["half", "crc"])
def test_corrupt_or_truncated_colour_png(seq, tmp_path, capsys, cut):
    png = seq / "rgb/1305031102.275326.png"
    data = bytearray(png.read_bytes())
    if cut == "half":
        data = data[: len(data) // 2]
    else:
        data[20000:20100] = bytes(100)
    png.write_bytes(bytes(data))
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{png} (rgb.txt line 5): corrupt or truncated PNG" in line


def test_corrupt_depth_png_even_without_verify(seq, tmp_path, capsys):
    png = seq / "depth/1305031102.226738.png"
    png.write_bytes(png.read_bytes()[:5000])
    line = fails(capsys, seq, tmp_path / "o.mcap", "--no-verify")
    assert f"{png} (depth.txt line 4): corrupt or truncated PNG" in line


def test_not_an_image(seq, tmp_path, capsys):
    png = seq / "rgb/1305031102.411258.png"
    png.write_text("this is text")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{png} (rgb.txt line 6): not a PNG or JPEG image" in line


def test_depth_of_another_size_than_its_colour(seq, tmp_path, capsys):
    png = seq / "depth/1305031102.226738.png"
    small = cv2.resize(cv2.imread(str(png), cv2.IMREAD_UNCHANGED), (320, 240), interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(png), small)
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{png} (depth.txt line 4): depth image is 320x240 but its colour image" in line
    assert "1305031102.211214.png (rgb.txt line 4) is 640x480" in line


def test_non_monotonic_timestamps(seq, tmp_path, capsys):
    lines = (seq / "rgb.txt").read_text().splitlines()
    lines[4], lines[5] = lines[5], lines[4]
    (seq / "rgb.txt").write_text("\n".join(lines) + "\n")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{seq / 'rgb.txt'}:6: timestamp 1305031102.275326 is earlier than 1305031102.411258 on line 5" in line


def test_duplicate_timestamps(seq, tmp_path, capsys):
    lines = (seq / "groundtruth.txt").read_text().splitlines()
    lines.insert(10, lines[9])
    (seq / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    stamp = lines[9].split()[0]
    assert f"{seq / 'groundtruth.txt'}:11: duplicate timestamp {stamp} (also on line 10)" in line


def test_empty_sequence(seq, tmp_path, capsys):
    (seq / "rgb.txt").write_text("# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n")
    line = fails(capsys, seq, tmp_path / "o.mcap")
    assert f"{seq / 'rgb.txt'}: lists no colour images (empty sequence)" in line


def test_output_exists_refused_unless_force(seq, tmp_path, capsys):
    out = tmp_path / "o.mcap"
    out.write_bytes(b"keep me")
    rc = main(["convert", "tum", str(seq), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and f"{out}: output already exists (use --force to overwrite)" in err
    assert out.read_bytes() == b"keep me"
    assert main(["convert", "tum", str(seq), "-o", str(out), "--force"]) == 0
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_unwritable_output(seq, tmp_path, capsys):
    if os.geteuid() == 0:  # root ignores permission bits; a sysfs folder still refuses new files
        out = Path("/sys/scenevggt-test.mcap")
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        out = locked / "o.mcap"
    rc = main(["convert", "tum", str(seq), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and f"{out}: cannot write output" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
    missing = tmp_path / "no" / "such" / "o.mcap"
    rc = main(["convert", "tum", str(seq), "-o", str(missing)])
    assert rc == 2 and "output folder" in capsys.readouterr().err and not missing.exists()


def test_errors_through_the_console_script(seq, tmp_path):
    """A subprocess sees exactly one stderr line and exit code 2, no traceback (corrupt image mid-way)."""
    png = seq / "rgb/1305031102.411258.png"
    png.write_bytes(png.read_bytes()[:-100])
    out = tmp_path / "o.mcap"
    result = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "tum", str(seq), "-o", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"scenevggt convert tum: error: {png} (rgb.txt line 6): corrupt or truncated PNG (truncated file read)"]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["rgbd_dataset_freiburg1_xyz"]
    result = subprocess.run([sys.executable, "-m", "scenevggt", "convert", "tum", str(tmp_path / "x"), "-o",
                             str(out)], capture_output=True, text=True)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
