"""VGGT's 9-number camera encoding and its conversion to and from [R|t] extrinsics and intrinsics.

Encoding: translation t (3), quaternion (x, y, z, w) scalar-last (4), vertical and horizontal field
of view (2). The extrinsic is camera-from-world (world -> camera) in OpenCV axes; the world is the
first input frame's camera. Intrinsics come from the FoV with the principal point at the image centre
(W/2, H/2). The quaternion need not be unit: the rotation divides by |q|^2.
"""

from __future__ import annotations

from typing import Literal, overload

import torch
import torch.nn.functional as F


def quat_to_mat(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) xyzw quaternions (any norm) -> (..., 3, 3) rotation matrices."""
    x, y, z, w = torch.unbind(q, -1)
    s = 2.0 / (q * q).sum(-1)
    m = torch.stack([
        1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
        s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w),
        s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y),
    ], dim=-1)
    return m.reshape(q.shape[:-1] + (3, 3))


def mat_to_quat(m: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations -> (..., 4) unit xyzw quaternions with w >= 0.

    Of the four algebraically equivalent candidates, the one with the largest denominator is used,
    which keeps the conversion well conditioned for every rotation.
    """
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"expected (..., 3, 3) rotation matrices, got {tuple(m.shape)}")
    batch = m.shape[:-2]
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = torch.unbind(m.reshape(batch + (9,)), dim=-1)
    sq = torch.stack([1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22,
                      1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22], dim=-1)
    root = torch.where(sq > 0, torch.sqrt(sq.clamp_min(0)), torch.zeros_like(sq))
    # Candidate quaternions (w, x, y, z) each scaled by 4 times its largest component.
    cand = torch.stack([
        torch.stack([root[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], dim=-1),
        torch.stack([m21 - m12, root[..., 1] ** 2, m10 + m01, m02 + m20], dim=-1),
        torch.stack([m02 - m20, m10 + m01, root[..., 2] ** 2, m12 + m21], dim=-1),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, root[..., 3] ** 2], dim=-1),
    ], dim=-2)
    floor = torch.tensor(0.1, dtype=root.dtype, device=root.device)
    cand = cand / (2.0 * root[..., None].max(floor))
    best = F.one_hot(root.argmax(dim=-1), num_classes=4) > 0.5
    wxyz = cand[best, :].reshape(batch + (4,))
    xyzw = wxyz[..., [1, 2, 3, 0]]
    return torch.where(xyzw[..., 3:4] < 0, -xyzw, xyzw)


@overload
def pose_encoding_to_extri_intri(pose_enc: torch.Tensor, image_size_hw: tuple[int, int] | None = None,
                                 build_intrinsics: Literal[True] = True) -> tuple[torch.Tensor, torch.Tensor]: ...
@overload
def pose_encoding_to_extri_intri(pose_enc: torch.Tensor, image_size_hw: tuple[int, int] | None = None, *,
                                 build_intrinsics: Literal[False]) -> tuple[torch.Tensor, None]: ...
@overload
def pose_encoding_to_extri_intri(pose_enc: torch.Tensor, image_size_hw: tuple[int, int] | None = None,
                                 build_intrinsics: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]: ...


def pose_encoding_to_extri_intri(pose_enc: torch.Tensor, image_size_hw: tuple[int, int] | None = None,
                                 build_intrinsics: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]:
    """[B,S,9] -> (extrinsics [B,S,3,4] camera-from-world, intrinsics [B,S,3,3] or None)."""
    t = pose_enc[..., :3]
    rot = quat_to_mat(pose_enc[..., 3:7])
    extrinsics = torch.cat([rot, t[..., None]], dim=-1)
    if not build_intrinsics:
        return extrinsics, None
    if image_size_hw is None:
        raise ValueError("image_size_hw is needed to build intrinsics")
    h, w = image_size_hw
    fy = (h / 2.0) / torch.tan(pose_enc[..., 7] / 2.0)
    fx = (w / 2.0) / torch.tan(pose_enc[..., 8] / 2.0)
    k = torch.zeros(pose_enc.shape[:-1] + (3, 3), device=pose_enc.device, dtype=pose_enc.dtype)
    k[..., 0, 0] = fx
    k[..., 1, 1] = fy
    k[..., 0, 2] = w / 2
    k[..., 1, 2] = h / 2
    k[..., 2, 2] = 1.0
    return extrinsics, k


def extri_intri_to_pose_encoding(extrinsics: torch.Tensor, intrinsics: torch.Tensor,
                                 image_size_hw: tuple[int, int]) -> torch.Tensor:
    """(extrinsics [B,S,3,4] camera-from-world, intrinsics [B,S,3,3]) -> [B,S,9] float32."""
    quat = mat_to_quat(extrinsics[..., :3, :3])
    t = extrinsics[..., :3, 3]
    h, w = image_size_hw
    fov_h = 2 * torch.atan((h / 2) / intrinsics[..., 1, 1])
    fov_w = 2 * torch.atan((w / 2) / intrinsics[..., 0, 0])
    return torch.cat([t, quat, fov_h[..., None], fov_w[..., None]], dim=-1).float()
