"""VGGT in PyTorch, checkpoint-compatible with the published VGGT-1B, plus weight loading,
reference-exact preprocessing, lean inference and the adapter to the project's camera conventions.

    from scenevggt.model import VGGT, VGGTConfig
    model = VGGT(VGGTConfig())                      # VGGT-1B; VGGTConfig(...) for small models
    model, info = load_vggt("facebook/VGGT-1B")     # or a local .safetensors / .pt path
    batch, infos = preprocess_images(frames)         # uint8 RGB frames -> model input
    pred = to_prediction(infer(model, batch), infos) # -> VGGTPrediction in recorded pixels
"""

from .adapter import VGGTPrediction, camera_to_world, to_prediction
from .config import VGGTConfig
from .inference import autocast_dtype, infer, inference_autocast
from .pose_encoding import extri_intri_to_pose_encoding, pose_encoding_to_extri_intri
from .preprocess import PreprocessInfo, pil_bicubic_resize, preprocess_images
from .vggt import EncodedFrames, VGGT
from .weights import WeightsInfo, check_state_dict, file_sha256, load_vggt, load_weights, read_state_dict

__all__ = [
    "EncodedFrames", "PreprocessInfo", "VGGT", "VGGTConfig", "VGGTPrediction", "WeightsInfo", "autocast_dtype",
    "camera_to_world", "check_state_dict", "extri_intri_to_pose_encoding", "file_sha256", "infer", "inference_autocast", "load_vggt",
    "load_weights", "pil_bicubic_resize", "pose_encoding_to_extri_intri", "preprocess_images", "read_state_dict",
    "to_prediction",
]
