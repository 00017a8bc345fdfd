"""The model boundary: VGGT outputs -> the project's conventions, converted once, here.

VGGT gives world-to-camera [R|t] relative to its first input frame, intrinsics and dense maps at
the preprocessed (518-wide) resolution, and tracks in preprocessed pixels. The project wants
T_world_camera (camera-to-world, OpenCV axes x right / y down / z forward; the world is the
first frame's camera and the scale is VGGT's normalised one until the pipeline rescales it), K,
depth and confidence at the recorded image's resolution, and tracks in recorded pixels.
Pixel centres are integer coordinates throughout, as in VGGT's own unprojection.
Recorded pixels the model never saw (cropped away in "crop" mode) get depth 0 and confidence 0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from scenevggt.errors import ModelError

from .pose_encoding import pose_encoding_to_extri_intri
from .preprocess import PreprocessInfo


@dataclass
class VGGTPrediction:
    """One VGGT run over S frames, in recorded-image pixels."""

    T_world_camera: np.ndarray  # [S,4,4] float64, camera -> world (world = frame 0's camera)
    K: np.ndarray  # [S,3,3] float64, at the recorded resolution
    depth: np.ndarray  # [S,H,W] float32, z-depth in VGGT's scale; 0 where unseen
    depth_conf: np.ndarray  # [S,H,W] float32, >= 1 where seen, 0 where unseen
    tracks: np.ndarray | None = None  # [S,N,2] float32, (x, y) recorded pixels; frame 0 = the queries
    track_vis: np.ndarray | None = None  # [S,N] float32 in (0,1)
    track_conf: np.ndarray | None = None  # [S,N] float32 in (0,1)

    @property
    def image_hw(self) -> tuple[int, int]:
        return tuple(self.depth.shape[1:])


def _as_tensor(x: torch.Tensor | np.ndarray) -> torch.Tensor:
    return x if isinstance(x, torch.Tensor) else torch.as_tensor(np.asarray(x))


def _single_info(infos: PreprocessInfo | Sequence[PreprocessInfo], frames: int) -> PreprocessInfo:
    if isinstance(infos, PreprocessInfo):
        return infos
    infos = list(infos)
    if len(infos) != frames:
        raise ModelError(f"got {len(infos)} PreprocessInfo for {frames} frames")
    if any(i != infos[0] for i in infos[1:]):
        raise ModelError("the adapter needs all frames of one run recorded at one size and preprocessed alike")
    return infos[0]


def camera_to_world(extrinsics: torch.Tensor) -> np.ndarray:
    """[S,3,4] camera-from-world [R|t] -> [S,4,4] float64 world-from-camera [R^T | -R^T t]."""
    e = extrinsics.detach().to("cpu", torch.float64).numpy()
    rot_t = np.swapaxes(e[:, :, :3], 1, 2)
    out = np.zeros((e.shape[0], 4, 4))
    out[:, :3, :3] = rot_t
    out[:, :3, 3] = -np.einsum("sij,sj->si", rot_t, e[:, :, 3])
    out[:, 3, 3] = 1.0
    return out


def model_to_recorded_matrix(info: PreprocessInfo) -> np.ndarray:
    """3x3 affine map of homogeneous pixel coordinates, model input -> recorded image."""
    sx, sy = info.scale_xy
    return np.array([[sx, 0.0, (0.5 - info.pad_left) * sx - 0.5],
                     [0.0, sy, (0.5 - info.pad_top + info.crop_top) * sy - 0.5],
                     [0.0, 0.0, 1.0]])


def resample_to_recorded(maps: torch.Tensor, info: PreprocessInfo, mode: str = "bilinear") -> torch.Tensor:
    """[S,h,w] maps at model resolution -> [S,H,W] float32 at the recorded resolution, 0 where unseen."""
    s, h, w = maps.shape
    rec_h, rec_w = info.recorded_hw
    u = torch.arange(rec_w, dtype=torch.float64)
    v = torch.arange(rec_h, dtype=torch.float64)
    sx, sy = info.scale_xy
    x = (u + 0.5) / sx - 0.5 + info.pad_left
    y = (v + 0.5) / sy - 0.5 + info.pad_top - info.crop_top
    valid = ((y >= -0.5) & (y <= h - 0.5))[:, None] & ((x >= -0.5) & (x <= w - 0.5))[None, :]
    gx = (2 * x / max(w - 1, 1) - 1).to(torch.float32)
    gy = (2 * y / max(h - 1, 1) - 1).to(torch.float32)
    grid = torch.stack(torch.broadcast_tensors(gx[None, :], gy[:, None]), dim=-1).to(maps.device)
    out = F.grid_sample(maps[:, None].float(), grid.expand(s, -1, -1, -1), mode=mode, padding_mode="border",
                        align_corners=True)[:, 0]
    return out * valid.to(out.device, out.dtype)


def to_prediction(outputs: Mapping[str, torch.Tensor | np.ndarray],
                  infos: PreprocessInfo | Sequence[PreprocessInfo], *, batch_index: int = 0,
                  depth_interpolation: str = "bilinear") -> VGGTPrediction:
    """Convert a VGGT output dict (batch item `batch_index`) to a VGGTPrediction.

    infos: the PreprocessInfo of each frame (from preprocess_images), or one shared by all frames.
    depth_interpolation: "bilinear" or "nearest" (nearest avoids blending across depth edges).
    """
    for key in ("pose_enc", "depth", "depth_conf"):
        if key not in outputs:
            raise ModelError(f"VGGT outputs lack {key!r} (is the head disabled?)")
    pose_enc = _as_tensor(outputs["pose_enc"])
    if pose_enc.dim() == 2:
        pose_enc = pose_enc[None]
    pose_enc = pose_enc[batch_index].detach().to("cpu", torch.float64)
    frames = pose_enc.shape[0]
    info = _single_info(infos, frames)
    depth = _as_tensor(outputs["depth"])
    depth = depth[batch_index] if depth.dim() == 5 else depth
    conf = _as_tensor(outputs["depth_conf"])
    conf = conf[batch_index] if conf.dim() == 4 else conf
    model_hw = (int(depth.shape[1]), int(depth.shape[2]))
    if model_hw != tuple(info.model_hw):
        raise ModelError(f"outputs are {model_hw} but preprocessing produced {info.model_hw}")

    extrinsics, k_model = pose_encoding_to_extri_intri(pose_enc[None], image_size_hw=model_hw)
    k = np.einsum("ij,sjk->sik", model_to_recorded_matrix(info), k_model[0].numpy())
    pred = VGGTPrediction(
        T_world_camera=camera_to_world(extrinsics[0]),
        K=k,
        depth=resample_to_recorded(depth[..., 0].detach(), info, depth_interpolation).cpu().numpy(),
        depth_conf=resample_to_recorded(conf.detach(), info, depth_interpolation).cpu().numpy(),
    )
    if "track" in outputs:
        tracks = _as_tensor(outputs["track"])
        tracks = tracks[batch_index] if tracks.dim() == 4 else tracks
        pred.tracks = info.to_recorded(tracks.detach().to("cpu", torch.float64).numpy()).astype(np.float32)
        for key, attr in (("vis", "track_vis"), ("conf", "track_conf")):
            val = _as_tensor(outputs[key])
            val = val[batch_index] if val.dim() == 3 else val
            setattr(pred, attr, val.detach().to("cpu", torch.float32).numpy())
    return pred
