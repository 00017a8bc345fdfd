"""Property tests for the text parsers: on any input they return checked values or raise the project's own
error naming the file, never another exception (hypothesis generates the inputs, from near-valid to noise)."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from scenevggt.errors import ScenevggtError

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                   st.sampled_from(["nan", "inf", "-0", "1e999", "0x10", "", "--", "1,5", "٣"]))
TEXT_NUMBER = NUMBER.map(str)
ROW = st.lists(TEXT_NUMBER, min_size=0, max_size=10).map(" ".join)
TEXT = st.one_of(st.lists(ROW, max_size=8).map("\n".join), st.text(max_size=300),
                 st.binary(max_size=300).map(lambda b: b.decode("latin-1")))


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    return path


@SETTINGS
@example(text="0 nan 0 0 0 0 0 1")
@example(text="0 0 0 0 0 0 0 0")
@given(text=TEXT)
def test_tum_trajectory(tmp_path, text):
    from scenevggt.eval.trajectory_io import read_tum

    path = _write(tmp_path, "t.txt", text)
    try:
        traj = read_tum(path)
    except ScenevggtError as exc:
        assert str(path) in str(exc)
        return
    assert np.all(np.isfinite(traj.positions)) and np.all(np.isfinite(traj.quats_xyzw))
    assert np.all(np.linalg.norm(traj.quats_xyzw, axis=1) > 0)


@SETTINGS
@given(text=TEXT)
def test_tum_list(tmp_path, text):
    from converters.tum.lists import read_list

    path = _write(tmp_path, "rgb.txt", text)
    try:
        listing = read_list(path, ("filename",))
    except ScenevggtError as exc:
        assert str(path) in str(exc)
        return
    assert all(isinstance(e.stamp_ns, int) for e in listing.entries)


@SETTINGS
@given(text=TEXT, header=st.booleans())
def test_odometry_csv(tmp_path, text, header):
    from converters.stray.odometry import read_odometry

    body = text.replace(" ", ",")
    if header:
        body = "timestamp,frame,x,y,z,qx,qy,qz,qw\n" + body
    path = _write(tmp_path, "odometry.csv", body)
    try:
        odo = read_odometry(path)
    except ScenevggtError as exc:
        assert str(path) in str(exc)
        return
    assert len(odo.rows) > 0


K_VALUES = st.lists(NUMBER, min_size=0, max_size=12)


@SETTINGS
@example(k=[0, 0, 1, 0, 0, 1, 0, 0, 1], w=4, h=3, style="ros", noise="")
@example(k=["nan"] * 9, w=4, h=3, style="opencv", noise="")
@given(k=K_VALUES, w=NUMBER, h=NUMBER, style=st.sampled_from(["ros", "opencv", "noise"]), noise=TEXT)
def test_calibration_yaml(tmp_path, k, w, h, style, noise):
    from recorders.calibration import load_calibration_file

    if style == "ros":
        text = (f"image_width: {w}\nimage_height: {h}\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
                f"  data: [{', '.join(map(str, k))}]\n")
    elif style == "opencv":
        text = (f"%YAML:1.0\n---\nimage_width: {w}\nimage_height: {h}\ncamera_matrix: !!opencv-matrix\n"
                f"  rows: 3\n  cols: 3\n  dt: d\n  data: [ {', '.join(map(str, k))} ]\n")
    else:
        text = noise
    path = _write(tmp_path, "cam.yaml", text)
    try:
        calib = load_calibration_file(path)
    except ScenevggtError as exc:
        assert str(path) in str(exc)
        return
    K = np.asarray(calib.K)
    assert np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0


JSON_VALUE = st.recursive(st.one_of(st.none(), st.booleans(), NUMBER, st.text(max_size=5)),
                          lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                  st.dictionaries(st.text(max_size=4), inner, max_size=4)),
                          max_leaves=12)


@SETTINGS
@given(overrides=st.dictionaries(st.sampled_from(["K", "w", "h", "dw", "dh", "poses", "fps", "frameTimestamps"]),
                                 JSON_VALUE, max_size=4),
       drop=st.sets(st.sampled_from(["K", "w", "h", "dw", "dh", "poses"]), max_size=2))
@example(overrides={"fps": math.nan}, drop=set())
@example(overrides={"fps": -5}, drop=set())
@example(overrides={"K": [40, 0, 0, 0, 40, 0, math.inf, 32, 1]}, drop=set())
def test_record3d_metadata_json(tmp_path, overrides, drop):
    from converters.record3d.archive import R3DArchive

    meta = {"K": [40.0, 0, 0, 0, 40.0, 0, 24.0, 32.0, 1], "w": 48, "h": 64, "dw": 12, "dh": 16, "fps": 60,
            "poses": [[0, 0, 0, 1, 0, 0, 0]]}
    meta.update(overrides)
    for key in drop:
        meta.pop(key, None)
    path = tmp_path / "s.r3d"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("metadata", json.dumps(meta, allow_nan=True))
        z.writestr("rgbd/0.jpg", b"\xff\xd8\xff")
    try:
        archive = R3DArchive(path)
    except ScenevggtError as exc:
        assert str(path) in str(exc)
        return
    m = archive.metadata
    assert m.K[0, 0] > 0 and m.K[1, 1] > 0 and min(m.width, m.height, m.depth_width, m.depth_height) > 0
    assert np.all(np.isfinite(m.K)) and (m.fps is None or (math.isfinite(m.fps) and m.fps > 0))
    archive.close()
