"""Pose encoding, preprocessing and the adapter to project conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from scenevggt.errors import ModelError
from scenevggt.model import (VGGT, PreprocessInfo, VGGTConfig, extri_intri_to_pose_encoding, infer, pil_bicubic_resize,
                             pose_encoding_to_extri_intri, preprocess_images, to_prediction)
from scenevggt.model.pose_encoding import mat_to_quat, quat_to_mat
from scenevggt.testing.stress_init import stress_init_

torch.set_num_threads(1)


def _random_rotations(n: int, seed: int = 0) -> torch.Tensor:
    q = torch.randn(n, 4, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return quat_to_mat(q)


def test_pose_encoding_round_trip():
    rot = _random_rotations(6)
    rot[0] = torch.eye(3, dtype=torch.float64)
    rot[1] = torch.diag(torch.tensor([1.0, -1.0, -1.0], dtype=torch.float64))  # 180 deg about x
    t = torch.randn(6, 3, dtype=torch.float64)
    ext = torch.cat([rot, t[..., None]], dim=-1)[None]
    h, w = 392, 518
    k = torch.zeros(1, 6, 3, 3, dtype=torch.float64)
    k[..., 0, 0], k[..., 1, 1] = 400.0, 420.0
    k[..., 0, 2], k[..., 1, 2], k[..., 2, 2] = w / 2, h / 2, 1.0
    enc = extri_intri_to_pose_encoding(ext, k, (h, w))
    assert enc.shape == (1, 6, 9) and enc.dtype == torch.float32
    assert (enc[..., 6] >= 0).all()  # w >= 0
    ext2, k2 = pose_encoding_to_extri_intri(enc.double(), (h, w))
    torch.testing.assert_close(ext2, ext, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(k2, k, atol=1e-3, rtol=1e-6)
    assert math.isclose(enc[0, 0, 7].item(), 2 * math.atan(h / 2 / 420.0), rel_tol=1e-6)


def test_quaternion_scale_invariance_and_orthonormality():
    q = torch.tensor([[0.1, -0.3, 0.2, 0.9]], dtype=torch.float64)
    r1, r2 = quat_to_mat(q), quat_to_mat(3.7 * q)
    torch.testing.assert_close(r1, r2)
    torch.testing.assert_close(r1[0] @ r1[0].T, torch.eye(3, dtype=torch.float64))
    q_unit = q / q.norm()
    torch.testing.assert_close(mat_to_quat(r1), q_unit)


@pytest.mark.parametrize(("hw", "crop", "pad"), [((480, 640), (392, 518), (518, 518)),
                                                 ((640, 480), (518, 518), (518, 518)),
                                                 ((700, 1024), (350, 518), (518, 518))])
def test_preprocess_sizes(hw, crop, pad):
    img = np.random.default_rng(0).integers(0, 256, hw + (3,), dtype=np.uint8)
    out, infos = preprocess_images([img], mode="crop")
    assert out.shape == (1, 3) + crop and out.dtype == torch.float32
    assert 0.0 <= out.min() and out.max() <= 1.0
    assert infos[0].model_hw == crop
    out, infos = preprocess_images([img], mode="pad")
    assert out.shape == (1, 3) + pad


def test_preprocess_crop_and_pad_geometry():
    _, (info,) = preprocess_images([np.zeros((640, 480, 3), np.uint8)], mode="crop")
    assert info.resized_hw == (686, 518) and info.crop_top == 84
    out, (info,) = preprocess_images([np.zeros((480, 640, 3), np.uint8)], mode="pad")
    assert info.resized_hw == (392, 518) and info.pad_top == 63 and info.pad_left == 0
    assert torch.all(out[0, :, :63] == 1.0) and torch.all(out[0, :, 63:455] == 0.0)
    mixed, infos = preprocess_images([np.zeros((480, 640, 3), np.uint8), np.zeros((700, 1024, 3), np.uint8)])
    assert mixed.shape == (2, 3, 392, 518) and infos[1].pad_top == 21
    pts = np.array([[0.0, 0.0], [517.0, 391.0], [100.5, 200.25]])
    np.testing.assert_allclose(infos[1].to_model(infos[1].to_recorded(pts)), pts, atol=1e-9)


def test_bicubic_resize_matches_pil():
    import PIL.Image as image_mod  # pillow is a core dependency: this check always runs
    rng = np.random.default_rng(1)
    for h, w, nh, nw in [(480, 640, 392, 518), (123, 77, 300, 518), (1000, 1500, 350, 518)]:
        img = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        ref = np.asarray(image_mod.fromarray(img).resize((nw, nh), image_mod.Resampling.BICUBIC))
        assert np.array_equal(pil_bicubic_resize(img, nw, nh), ref)


def test_preprocess_rejects_bad_input():
    with pytest.raises(ModelError):
        preprocess_images([])
    with pytest.raises(ModelError, match="uint8"):
        preprocess_images([np.zeros((10, 10, 3), np.float32)])
    with pytest.raises(ModelError, match="mode"):
        preprocess_images([np.zeros((10, 10, 3), np.uint8)], mode="stretch")


def _fake_outputs(s: int, h: int, w: int):
    rot = _random_rotations(s, seed=4).float()
    t = torch.randn(s, 3)
    fov = torch.tensor([0.9, 1.1])
    quat = mat_to_quat(rot)
    pose = torch.cat([t, quat, fov.expand(s, 2)], dim=-1)[None]
    yy = torch.arange(h, dtype=torch.float32)[:, None].expand(h, w)
    depth = (1.0 + yy / h)[None, None, ..., None].expand(1, s, h, w, 1).clone()
    conf = torch.full((1, s, h, w), 2.0)
    return {"pose_enc": pose, "depth": depth, "depth_conf": conf}, rot, t


def test_adapter_crop_portrait():
    s, rec_h, rec_w = 2, 640, 480
    _, infos = preprocess_images([np.zeros((rec_h, rec_w, 3), np.uint8)] * s, mode="crop")
    out, rot, t = _fake_outputs(s, 518, 518)
    out["track"] = torch.tensor([[[[10.0, 20.0]], [[30.0, 40.0]]]])
    out["vis"] = torch.full((1, s, 1), 0.5)
    out["conf"] = torch.full((1, s, 1), 0.25)
    pred = to_prediction(out, infos)
    assert pred.T_world_camera.shape == (s, 4, 4) and pred.T_world_camera.dtype == np.float64
    for i in range(s):  # T_world_camera is the inverse of VGGT's camera-from-world
        ext = np.eye(4)
        ext[:3, :3], ext[:3, 3] = rot[i].double().numpy(), t[i].double().numpy()
        np.testing.assert_allclose(pred.T_world_camera[i] @ ext, np.eye(4), atol=1e-5)
    assert pred.depth.shape == (s, rec_h, rec_w) and pred.depth.dtype == np.float32
    assert pred.depth_conf.shape == (s, rec_h, rec_w)
    # rows cropped away are unseen (0); the centre row band is seen
    band = slice(int(84 * 640 / 686) + 2, int((84 + 518) * 640 / 686) - 2)
    assert (pred.depth[:, :40] == 0).all() and (pred.depth_conf[:, -40:] == 0).all()
    assert (pred.depth[:, band] > 0.99).all()
    np.testing.assert_allclose(pred.depth_conf[:, band], 2.0, rtol=1e-6)
    # K maps model pixels to recorded pixels the same way the tracks do
    info = infos[0]
    fx_model = 259.0 / math.tan(1.1 / 2)
    np.testing.assert_allclose(pred.K[0, 0, 0], fx_model * 480 / 518, rtol=1e-6)
    np.testing.assert_allclose(pred.K[0, :2, 2], info.to_recorded(np.array([259.0, 259.0])), rtol=1e-9)
    np.testing.assert_allclose(pred.tracks[1, 0], info.to_recorded(np.array([30.0, 40.0])), rtol=1e-6)
    assert pred.track_vis.shape == (s, 1) and pred.track_conf[0, 0] == 0.25


def test_adapter_rejects_mismatched_info():
    out, _, _ = _fake_outputs(1, 392, 518)
    info = PreprocessInfo((480, 640), (392, 518), 0, 0, 0, (350, 518))
    with pytest.raises(ModelError, match="preprocessing produced"):
        to_prediction(out, [info])


def test_backend_end_to_end():
    cfg = VGGTConfig(patch_embed="conv", embed_dim=32, depth=1, num_heads=2, camera_trunk_depth=1,
                     camera_num_heads=2, dpt_features=8, dpt_out_channels=(4, 8, 8, 8), head_layers=(0, 0, 0, 0),
                     track_features=8, track_hidden_size=16, track_dpt_out_channels=(4, 8, 8, 8))
    torch.manual_seed(0)
    model = stress_init_(VGGT(cfg))
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(2)]
    queries = np.array([[10.0, 20.0], [80.0, 60.0]])
    batch, infos = preprocess_images(frames)
    out = infer(model, batch, torch.from_numpy(infos[0].to_model(queries).astype(np.float32)))
    pred = to_prediction(out, infos)
    assert pred.depth.shape == (2, 120, 160) and pred.K.shape == (2, 3, 3)
    np.testing.assert_allclose(pred.tracks[0], queries, atol=1e-3)
    assert np.isfinite(pred.T_world_camera).all()
