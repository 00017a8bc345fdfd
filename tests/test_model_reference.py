"""Our VGGT against the reference implementation's own outputs (shared/reference/vggt_micro).

The reference (facebookresearch/vggt @ 44b3afb) was run once with a micro configuration and random
"stress" weights; loading those weights into our model must reproduce every output. fp32 on the CPU
matched bit for bit where the fixture was made and here. The fixture allows ~1e-5 across BLAS builds,
but that would miss a 1% change of a backbone LayerNorm in the depth (5e-6), so CI, which runs the same
torch build, holds the tighter bound.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import SHARED, require_shared
from scenevggt.model import VGGTConfig, infer, load_vggt, pose_encoding_to_extri_intri

REFERENCE = SHARED / "reference" / "vggt_micro"
TOLERANCE = 2e-6  # relative to each output's largest value; 0.0 measured here (same torch, CPU, fp32)


def _reference_dir() -> Path:
    require_shared(REFERENCE / "outputs.npz", "the VGGT reference fixture (reference/vggt_micro)")
    return REFERENCE


@pytest.fixture(scope="module")
def reference():
    folder = _reference_dir()
    meta = json.loads((folder / "meta.json").read_text())
    return folder, meta, dict(np.load(folder / "outputs.npz"))


def _micro_config(meta: dict) -> VGGTConfig:
    c = meta["config"]
    return VGGTConfig(embed_dim=c["embed_dim"], depth=c["depth"], num_heads=c["num_heads"],
                      patch_embed=c["patch_embed"], camera_trunk_depth=c["cam_trunk_depth"],
                      camera_num_heads=c["cam_num_heads"], dpt_features=c["dpt_features"],
                      dpt_out_channels=tuple(c["dpt_out_channels"]), head_layers=tuple(c["layer_idx"]),
                      track_features=c["track_features"], track_hidden_size=c["track_hidden"],
                      track_dpt_out_channels=tuple(c["track_dpt_out_channels"]))


@pytest.fixture(scope="module")
def ours(reference):
    folder, meta, ref = reference
    torch.set_num_threads(2)
    model, info = load_vggt(folder / "weights.safetensors", _micro_config(meta))
    assert info.num_tensors == meta["num_state_dict_keys"]
    images = torch.from_numpy(ref["input_images"])
    queries = torch.from_numpy(ref["input_query_points"])
    return model, infer(model, images, queries, precision="fp32")


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12))


@pytest.mark.parametrize("key", ["pose_enc", "depth", "depth_conf", "world_points", "world_points_conf", "track",
                                 "vis", "conf"])
def test_outputs_match_reference(ours, reference, key):
    _, out = ours
    ref = reference[2][key]
    got = out[key].detach().cpu().numpy()
    assert got.shape == ref.shape
    assert _relative_error(got, ref) <= TOLERANCE


def test_camera_iterations_match_reference(ours, reference):
    _, out = ours
    ref = reference[2]["pose_enc_list"]
    assert len(out["pose_enc_list"]) == ref.shape[0]
    for got, want in zip(out["pose_enc_list"], ref):
        assert _relative_error(got.numpy(), want) <= TOLERANCE


def test_decoded_cameras_match_reference(ours, reference):
    _, out = ours
    ref = reference[2]
    extrinsic, intrinsic = pose_encoding_to_extri_intri(out["pose_enc"], image_size_hw=ref["depth"].shape[2:4])
    assert _relative_error(extrinsic.numpy(), ref["extrinsic"]) <= TOLERANCE
    assert _relative_error(intrinsic.numpy(), ref["intrinsic"]) <= TOLERANCE


def test_comparison_sees_a_perturbed_weight(reference):
    """The check has power: one backbone LayerNorm nudged by 1% moves the depth past the tolerance."""
    folder, meta, ref = reference
    model, _ = load_vggt(folder / "weights.safetensors", _micro_config(meta))
    with torch.no_grad():
        dict(model.named_parameters())["aggregator.frame_blocks.0.norm1.weight"].mul_(1.01)
    out = infer(model, torch.from_numpy(ref["input_images"]), precision="fp32")
    for key in ("pose_enc", "depth", "world_points"):
        assert _relative_error(out[key].numpy(), ref[key]) > TOLERANCE, key
