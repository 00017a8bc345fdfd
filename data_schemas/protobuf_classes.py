"""The Foxglove protobuf classes the contract uses, by schema name."""

from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

PROTOBUF_CLASSES = {
    cls.DESCRIPTOR.full_name: cls
    for cls in (CameraCalibration, CompressedImage, FrameTransforms, PointCloud, PoseInFrame, RawImage, SceneUpdate)
}
