"""ROS bag -> MCAP: TUM-like bags written with rosbags (ROS 1, ROS 2 sqlite3, ROS 2 mcap), checked exactly."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from converters.rosbag.convert import convert_rosbag
from converters.rosbag.topic_map import TopicMap
from data_schemas import FrameSource, McapFile
from data_schemas import topics as T
from data_schemas.json_messages import decode_imu
from data_schemas.messages import decode_calibration, decode_depth, decode_frame_transforms, decode_pose, stamp_ns
from data_schemas.records import CameraIntrinsics
from data_schemas.transforms import matrix_to_quat
from scenevggt.cli import main as cli_main
from scenevggt.errors import InputError

W, H = 8, 6
K = [52.5, 0.0, 3.75, 0.0, 52.0, 2.5, 0.0, 0.0, 1.0]
DK = [59.0, 0.0, 4.0, 0.0, 59.5, 2.75, 0.0, 0.0, 1.0]
DIST = [0.1, -0.2, 0.001, 0.002, 0.3]
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # ROS body -> optical axes
CHAIN = [("/kinect", "/openni_camera", [0.01, 0.02, 0.03], np.eye(3)),
         ("/openni_camera", "/openni_rgb_frame", [0.0, -0.0125, 0.0], np.eye(3)),
         ("/openni_rgb_frame", "/openni_rgb_optical_frame", [0.0, 0.0, 0.0], R_BODY_OPTICAL)]
T0 = 1_305_031_102_175_304_000  # a TUM-like Unix stamp in ns


def _se3(t, R) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, t
    return M


def _rot(angle: float, axis: int) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


class BagBuilder:
    """Messages for one bag flavour: ROS 1 (noetic definitions, tf/tfMessage) or ROS 2 (humble)."""

    def __init__(self, ros1: bool) -> None:
        self.ros1 = ros1
        self.ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        self.tf_type = "tf/msg/tfMessage" if ros1 else "tf2_msgs/msg/TFMessage"
        if ros1:
            self.ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", self.tf_type))
        self.t = self.ts.types

    def header(self, stamp_ns: int, frame: str):
        stamp = self.t["builtin_interfaces/msg/Time"](sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame.lstrip("/"))

    def image(self, stamp, frame, array: np.ndarray, encoding: str):
        h, w = array.shape[:2]
        data = np.ascontiguousarray(array).view(np.uint8).reshape(-1)
        return self.t["sensor_msgs/msg/Image"](header=self.header(stamp, frame), height=h, width=w, encoding=encoding,
                                               is_bigendian=0, step=data.size // h, data=data)

    def compressed(self, stamp, frame, data: bytes, fmt: str):
        return self.t["sensor_msgs/msg/CompressedImage"](header=self.header(stamp, frame), format=fmt,
                                                         data=np.frombuffer(data, dtype=np.uint8))

    def camera_info(self, stamp, frame, K, D):
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        arrays = dict(D=np.array(D, float), K=np.array(K, float), R=np.eye(3).reshape(-1),
                      P=np.array([K[0], 0, K[2], 0, 0, K[4], K[5], 0, 0, 0, 1, 0], float))
        if not self.ros1:
            arrays = {k.lower(): v for k, v in arrays.items()}
        return self.t["sensor_msgs/msg/CameraInfo"](header=self.header(stamp, frame), height=H, width=W,
                                                    distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi,
                                                    **arrays)

    def imu(self, stamp, accel, gyro):
        v3, q = self.t["geometry_msgs/msg/Vector3"], self.t["geometry_msgs/msg/Quaternion"]
        return self.t["sensor_msgs/msg/Imu"](
            header=self.header(stamp, "/imu"), orientation=q(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.array([-1.0] + [0.0] * 8),
            angular_velocity=v3(x=gyro[0], y=gyro[1], z=gyro[2]) if gyro else v3(x=0.0, y=0.0, z=0.0),
            angular_velocity_covariance=np.array(([0.0] if gyro else [-1.0]) + [0.0] * 8),
            linear_acceleration=v3(x=accel[0], y=accel[1], z=accel[2]), linear_acceleration_covariance=np.zeros(9))

    def tf(self, transforms):
        out = []
        for stamp, parent, child, M in transforms:
            q = matrix_to_quat(M[:3, :3])
            tr = self.t["geometry_msgs/msg/Transform"](
                translation=self.t["geometry_msgs/msg/Vector3"](x=M[0, 3], y=M[1, 3], z=M[2, 3]),
                rotation=self.t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
            out.append(self.t["geometry_msgs/msg/TransformStamped"](header=self.header(stamp, parent),
                                                                    child_frame_id=child, transform=tr))
        return self.t[self.tf_type](transforms=out)

    def serialize(self, msg, msgtype: str) -> bytes:
        return self.ts.serialize_ros1(msg, msgtype) if self.ros1 else self.ts.serialize_cdr(msg, msgtype)


def make_bag(path: Path, flavour: str, *, n: int = 4, color: str = "rgb8", depth: str = "32FC1",
             with_chain: bool = True, topics: dict | None = None, skip: tuple[str, ...] = ()) -> dict:
    """A TUM-like bag; returns the values a correct conversion reproduces."""
    ros1 = flavour == "ros1"
    b = BagBuilder(ros1)
    rng = np.random.default_rng(3)
    names = {"color": "/camera/rgb/image_color", "depth": "/camera/depth/image", "info": "/camera/rgb/camera_info",
             "dinfo": "/camera/depth/camera_info", "imu": "/imu", "tf": "/tf"}
    names.update(topics or {})
    types = {"color": "sensor_msgs/msg/CompressedImage" if color == "jpeg" else "sensor_msgs/msg/Image",
             "depth": "sensor_msgs/msg/Image", "info": "sensor_msgs/msg/CameraInfo",
             "dinfo": "sensor_msgs/msg/CameraInfo", "imu": "sensor_msgs/msg/Imu", "tf": b.tf_type}
    records: list[tuple[int, str, object]] = []  # (bag time, role, message)
    expected = dict(rgb=[], color_t=[], depth=[], depth_t=[], gt=[], gt_t=[], imu=[])
    T_k_opt = np.eye(4)
    for _parent, _child, t, R in CHAIN:
        T_k_opt = T_k_opt @ _se3(t, R)
    for i in range(n):
        t_c = T0 + i * 33_333_000
        rgb = rng.integers(0, 256, size=(H, W, 3), dtype=np.uint8)
        if color == "rgb8":
            msg = b.image(t_c, "/openni_rgb_optical_frame", rgb, "rgb8")
        elif color == "bgr8":
            msg = b.image(t_c, "/openni_rgb_optical_frame", rgb[..., ::-1].copy(), "bgr8")
        elif color == "jpeg":
            jpeg = cv2.imencode(".jpg", rgb[..., ::-1])[1].tobytes()
            expected.setdefault("jpeg", []).append(jpeg)
            msg = b.compressed(t_c, "/openni_rgb_optical_frame", jpeg, "rgb8; jpeg compressed bgr8")
        else:
            msg = b.image(t_c, "/openni_rgb_optical_frame", rgb, color)
        records.append((t_c + 30_000_000, "color", msg))  # recorded 30 ms late: header.stamp must win
        expected["rgb"].append(rgb)
        expected["color_t"].append(t_c)
        records.append((t_c + 1_000_000, "info", b.camera_info(t_c, "/openni_rgb_optical_frame", K, DIST)))
        t_d = t_c + 7_000_000
        if depth == "16UC1":
            d = rng.integers(0, 5000, size=(H, W), dtype=np.uint16)
        else:
            d = rng.uniform(0.5, 4.0, size=(H, W)).astype(np.float32)
            d[0, 0] = np.nan
        records.append((t_d + 2_000_000, "depth", b.image(t_d, "/openni_depth_optical_frame", d, depth)))
        records.append((t_d + 1_000_000, "dinfo", b.camera_info(t_d, "/openni_depth_optical_frame", DK, [0.0] * 5)))
        expected["depth"].append(d)
        expected["depth_t"].append(t_d)
    for k in range(n * 3 + 1):  # mocap at ~100 Hz
        t_g = T0 - 5_000_000 + k * 10_000_000
        T_wk = _se3([0.1 * k, -0.05 * k, 1.5], _rot(0.1 * k, 2) @ _rot(0.05 * k, 0))
        chain = [(t_g, p, c, _se3(t, R)) for p, c, t, R in CHAIN] if with_chain and k % 3 == 0 else []
        records.append((t_g + 500_000, "tf", b.tf([(t_g, "/world", "/kinect", T_wk)] + chain)))
        expected["gt"].append(T_wk @ T_k_opt if with_chain else T_wk)
        expected["gt_t"].append(t_g)
        expected.setdefault("gt_raw", []).append(T_wk)
    for k in range(5):
        t_i = T0 + k * 20_000_000
        accel = (0.1 * k, 9.81, -0.2)
        gyro = (0.01, 0.02, 0.03 * k) if k % 2 else None
        records.append((t_i, "imu", b.imu(t_i, accel, gyro)))
        expected["imu"].append((t_i, accel, gyro))
    records.sort(key=lambda r: r[0])
    if ros1:
        writer = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if flavour == "ros2-mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        conns = {role: writer.add_connection(names[role], types[role], typestore=b.ts)
                 for role in names if role not in skip}
        other = writer.add_connection("/cortex_marker_array_stand_in", "std_msgs/msg/String", typestore=b.ts)
        for t_bag, role, msg in records:
            if role in conns:
                writer.write(conns[role], t_bag, b.serialize(msg, types[role]))
        writer.write(other, T0, b.serialize(b.t["std_msgs/msg/String"](data="ignored"), "std_msgs/msg/String"))
    return expected


def _file_order_log_times(path: Path) -> list[int]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]


def _by_topic(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    for m in McapFile(path).messages():
        out.setdefault(m.topic, []).append(m)
    return out


FLAVOURS = [("ros1", "rgb8", "32FC1"), ("ros2-sqlite3", "bgr8", "16UC1"), ("ros2-mcap", "jpeg", "32FC1"),
            ("ros1", "bgr8", "16UC1")]


@pytest.mark.parametrize("flavour,color,depth", FLAVOURS, ids=["-".join(f) for f in FLAVOURS])
def test_bag_converts_exactly(tmp_path, flavour, color, depth, assert_valid_mcap):
    bag = tmp_path / ("fr1_like.bag" if flavour == "ros1" else "fr1_like")
    expected = make_bag(bag, flavour, color=color, depth=depth)
    out = tmp_path / "out.mcap"
    report = convert_rosbag(bag, out)
    assert_valid_mcap(out)
    msgs = _by_topic(out)
    assert report.frames == 4 and report.pairs == 4
    assert "/cortex_marker_array_stand_in" not in McapFile(out).topics()
    times = _file_order_log_times(out)
    assert times == sorted(times)  # written in stamp order although the bag is in record order

    color_msgs = msgs[T.COLOR_IMAGE]
    assert [m.log_time_ns for m in color_msgs] == expected["color_t"]  # header.stamp, not bag time
    assert [stamp_ns(m.message) for m in color_msgs] == expected["color_t"]
    for k, (m, rgb) in enumerate(zip(color_msgs, expected["rgb"])):
        assert m.message.frame_id == T.CAMERA_FRAME
        bgr = cv2.imdecode(np.frombuffer(m.message.data, np.uint8), cv2.IMREAD_COLOR)
        if color == "jpeg":
            assert m.message.format == "jpeg"  # from the bytes, not ROS's free-text format field
            assert m.message.data == expected["jpeg"][k]  # passed through
        else:
            assert m.message.format == "png"
            np.testing.assert_array_equal(bgr[..., ::-1], rgb)  # lossless

    depth_msgs = msgs[T.DEPTH_IMAGE]
    assert [m.log_time_ns for m in depth_msgs] == expected["depth_t"]
    for m, d in zip(depth_msgs, expected["depth"]):
        assert m.message.encoding == depth and m.message.frame_id == T.DEPTH_CAMERA_FRAME
        stored = np.frombuffer(m.message.data, dtype="<f4" if depth == "32FC1" else "<u2").reshape(H, W)
        np.testing.assert_array_equal(stored, d)
        metres = decode_depth(m.message)
        ref = d.astype(np.float32) / (1000.0 if depth == "16UC1" else 1.0)
        ref[~(ref > 0)] = np.nan
        np.testing.assert_array_equal(metres, ref)

    assert len(msgs[T.COLOR_CALIBRATION]) == 1 and len(msgs[T.DEPTH_CALIBRATION]) == 1  # only on change
    assert decode_calibration(msgs[T.COLOR_CALIBRATION][0].message) == CameraIntrinsics(
        W, H, 52.5, 52.0, 3.75, 2.5, "plumb_bob", tuple(DIST))
    dcal = decode_calibration(msgs[T.DEPTH_CALIBRATION][0].message)
    assert (dcal.fx, dcal.fy, dcal.cx, dcal.cy) == (59.0, 59.5, 4.0, 2.75)

    gt = msgs[T.GT_POSE]
    assert [m.log_time_ns for m in gt] == expected["gt_t"]
    for m, T_expected in zip(gt, expected["gt"]):
        np.testing.assert_allclose(decode_pose(m.message), T_expected, atol=1e-9)
    parent, child, T_tf = decode_frame_transforms(msgs[T.GT_TF][-1].message)[0]
    assert (parent, child) == (T.GT_WORLD_FRAME, T.GT_CAMERA_FRAME)
    np.testing.assert_allclose(T_tf, expected["gt"][-1], atol=1e-9)

    imu = [decode_imu(m.message) for m in msgs[T.IMU]]
    assert [s.timestamp_ns for s in imu] == [e[0] for e in expected["imu"]]
    for s, (_, accel, gyro) in zip(imu, expected["imu"]):
        np.testing.assert_allclose(s.linear_acceleration, accel, atol=1e-9)  # JSON keeps 9 decimals
        if gyro is None:
            assert s.angular_velocity is None  # the covariance says "not provided"
        else:
            np.testing.assert_allclose(s.angular_velocity, gyro, atol=1e-9)

    meta = McapFile(out).metadata()[T.RECORDING_METADATA]
    assert meta["source_format"] == "rosbag"
    assert meta["depth_units"] == ("metres" if depth == "32FC1" else "millimetres")
    assert meta["depth_encoding"] == depth
    assert "kinect -> openni_camera -> openni_rgb_frame -> openni_rgb_optical_frame" in meta["notes"]
    assert ("PNG (lossless)" in meta["notes"]) == (color != "jpeg")


def test_frame_source_reads_bag_conversion(tmp_path):
    bag = tmp_path / "b.bag"
    expected = make_bag(bag, "ros1")
    out = tmp_path / "out.mcap"
    convert_rosbag(bag, out)
    frames = list(FrameSource(out))
    assert len(frames) == 4 and all(f.depth is not None for f in frames)
    np.testing.assert_array_equal(frames[1].rgb, expected["rgb"][1])
    assert frames[1].depth_timestamp_ns == expected["depth_t"][1]
    np.testing.assert_allclose(frames[1].gt_T_world_camera, expected["gt"][4], atol=1e-9)  # GT 1.7 ms away


def test_gt_offset_choices(tmp_path):
    bag = tmp_path / "b.bag"
    expected = make_bag(bag, "ros1")
    out = tmp_path / "none.mcap"
    convert_rosbag(bag, out, gt_camera_offset="none")
    np.testing.assert_allclose(decode_pose(_by_topic(out)[T.GT_POSE][2].message), expected["gt_raw"][2], atol=1e-9)
    out2 = tmp_path / "frame.mcap"
    convert_rosbag(bag, out2, topics=TopicMap(camera_frame="/openni_rgb_frame", explicit=frozenset({"camera_frame"})))
    T_k_rgb = _se3(CHAIN[0][2], np.eye(3)) @ _se3(CHAIN[1][2], np.eye(3))
    np.testing.assert_allclose(decode_pose(_by_topic(out2)[T.GT_POSE][2].message), expected["gt_raw"][2] @ T_k_rgb,
                               atol=1e-9)

    lone = tmp_path / "nochain.bag"
    expected = make_bag(lone, "ros1", with_chain=False)
    out3 = tmp_path / "auto.mcap"
    report = convert_rosbag(lone, out3)
    assert any(n.startswith("WARNING ground truth") for n in report.notes)
    np.testing.assert_allclose(decode_pose(_by_topic(out3)[T.GT_POSE][0].message), expected["gt_raw"][0], atol=1e-9)
    with pytest.raises(InputError, match="no tf path from kinect"):
        convert_rosbag(lone, tmp_path / "strict.mcap", gt_camera_offset="tf")
    assert not (tmp_path / "strict.mcap").exists()


def test_custom_topics(tmp_path):
    bag = tmp_path / "custom"
    make_bag(bag, "ros2-mcap", topics={"color": "/cam/color", "depth": "/cam/depth", "info": "/cam/info"},
             skip=("dinfo", "imu"))
    out = tmp_path / "o.mcap"
    with pytest.raises(InputError) as info:
        convert_rosbag(bag, out)
    assert "/camera/rgb/image_color" in str(info.value) and "/cam/color (sensor_msgs/msg/Image" in str(info.value)
    assert not out.exists()
    topics = TopicMap(color="/cam/color", depth="/cam/depth", camera_info="/cam/info",
                      explicit=frozenset({"color", "depth", "camera_info"}))
    report = convert_rosbag(bag, out, topics=topics)
    assert report.frames == 4 and report.pairs == 4
    msgs = _by_topic(out)
    assert T.IMU not in msgs
    dcal = decode_calibration(msgs[T.DEPTH_CALIBRATION][0].message)
    assert dcal.fx == 52.5  # no depth camera_info: the colour one, as the notes say
    assert any("no depth camera_info" in n for n in report.notes)


def _assert_input_error(bag: Path, out: Path, *fragments: str, **kwargs) -> None:
    with pytest.raises(InputError) as info:
        convert_rosbag(bag, out, **kwargs)
    for fragment in fragments:
        assert fragment in str(info.value)
    assert not out.exists()
    assert not list(out.parent.glob(f"*{out.name}*"))


def test_unknown_encodings(tmp_path):
    b = BagBuilder(True)
    weird = tmp_path / "weird.bag"
    with Writer1(weird) as w:
        c = w.add_connection("/camera/rgb/image_color", "sensor_msgs/msg/Image", typestore=b.ts)
        i = w.add_connection("/camera/rgb/camera_info", "sensor_msgs/msg/CameraInfo", typestore=b.ts)
        d = w.add_connection("/camera/depth/image", "sensor_msgs/msg/Image", typestore=b.ts)
        w.write(i, T0, b.serialize(b.camera_info(T0, "/cam", K, DIST), "sensor_msgs/msg/CameraInfo"))
        w.write(c, T0, b.serialize(b.image(T0, "/cam", np.zeros((H, W, 3), np.uint8), "rgb8"), "sensor_msgs/msg/Image"))
        w.write(d, T0 + 1, b.serialize(b.image(T0, "/cam", np.zeros((H, W, 2), np.uint8), "mono16x"),
                                       "sensor_msgs/msg/Image"))
    _assert_input_error(weird, tmp_path / "o.mcap", "weird.bag", "/camera/depth/image", "'mono16x'", "32FC1")
    yuv = tmp_path / "yuv.bag"
    make_bag(yuv, "ros1", color="yuv422")
    _assert_input_error(yuv, tmp_path / "o.mcap", "yuv.bag", "'yuv422'", "rgb8")


def test_not_a_bag_and_missing(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all" * 10)
    _assert_input_error(junk, tmp_path / "o.mcap", "junk.bag", "not a readable")
    _assert_input_error(tmp_path / "none.bag", tmp_path / "o.mcap", "none.bag", "no such file")


def test_missing_gt_frames_named(tmp_path):
    bag = tmp_path / "b.bag"
    make_bag(bag, "ros1")
    topics = TopicMap(gt_child="mocap_body", explicit=frozenset({"gt_child"}))
    _assert_input_error(bag, tmp_path / "o.mcap", "world -> mocap_body", "world -> kinect", topics=topics)


def test_cli_list_and_convert(tmp_path, capsys):
    bag = tmp_path / "b.bag"
    make_bag(bag, "ros1")
    assert cli_main(["convert", "rosbag", str(bag), "--list"]) == 0
    listing = capsys.readouterr().out
    assert "/camera/rgb/image_color" in listing and "sensor_msgs/msg/Image" in listing and "tf/msg/tfMessage" in listing
    assert cli_main(["convert", "rosbag", str(bag)]) == 2
    assert "-o/--output is required" in capsys.readouterr().err
    out = tmp_path / "o.mcap"
    assert cli_main(["convert", "rosbag", str(bag), "-o", str(out), "--gt-camera-offset", "tf"]) == 0
    assert "colour-depth pairs 4" in capsys.readouterr().out
    assert cli_main(["convert", "rosbag", str(bag), "-o", str(tmp_path / "x.mcap"), "--color-topic", "/nope"]) == 2
    assert "the bag has: /camera/depth/camera_info" in capsys.readouterr().err
