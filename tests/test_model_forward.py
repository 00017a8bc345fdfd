"""Forward-pass behaviour of our VGGT on tiny random models (CPU, fp32 unless stated)."""

from __future__ import annotations

import pytest
import torch

from scenevggt.errors import ModelError
from scenevggt.model import VGGT, VGGTConfig, infer
from scenevggt.testing.stress_init import stress_init_

torch.set_num_threads(1)

TINY = dict(patch_embed="conv", embed_dim=64, depth=3, num_heads=2, camera_trunk_depth=1, camera_num_heads=2,
            dpt_features=16, dpt_out_channels=(8, 16, 32, 32), head_layers=(0, 1, 1, 2), track_features=16,
            track_hidden_size=32, track_dpt_out_channels=(8, 16, 32, 32))
S, H, W, N = 3, 140, 154, 5  # the track head's 7-level pyramid needs >= 128 px


@pytest.fixture(scope="module")
def model() -> VGGT:
    torch.manual_seed(0)
    return stress_init_(VGGT(VGGTConfig(**TINY)), seed=0).eval()


@pytest.fixture(scope="module")
def inputs():
    g = torch.Generator().manual_seed(3)
    images = torch.rand(S, 3, H, W, generator=g)
    queries = torch.rand(N, 2, generator=g) * torch.tensor([W - 1.0, H - 1.0])
    return images, queries


@pytest.fixture(scope="module")
def outputs(model, inputs):
    return infer(model, *inputs)


def test_output_keys_and_shapes(outputs, inputs):
    assert set(outputs) == {"pose_enc", "pose_enc_list", "depth", "depth_conf", "world_points", "world_points_conf",
                            "track", "vis", "conf", "images"}
    assert outputs["pose_enc"].shape == (1, S, 9)
    assert len(outputs["pose_enc_list"]) == 4 and all(p.shape == (1, S, 9) for p in outputs["pose_enc_list"])
    assert torch.equal(outputs["pose_enc_list"][-1], outputs["pose_enc"])
    assert outputs["depth"].shape == (1, S, H, W, 1)
    assert outputs["depth_conf"].shape == (1, S, H, W)
    assert outputs["world_points"].shape == (1, S, H, W, 3)
    assert outputs["world_points_conf"].shape == (1, S, H, W)
    assert outputs["track"].shape == (1, S, N, 2)
    assert outputs["vis"].shape == (1, S, N) and outputs["conf"].shape == (1, S, N)
    assert torch.equal(outputs["images"][0], inputs[0])
    assert (outputs["depth"] > 0).all() and (outputs["depth_conf"] >= 1).all()
    assert ((outputs["vis"] > 0) & (outputs["vis"] < 1)).all()
    assert all(v.dtype == torch.float32 for k, v in outputs.items() if k != "pose_enc_list")


def test_track_frame0_is_query(outputs, inputs):
    assert torch.equal(outputs["track"][0, 0], inputs[1])
    assert not torch.equal(outputs["track"][0, 1], inputs[1])


def test_deterministic_and_batched(model, inputs, outputs):
    images, queries = inputs
    again = infer(model, images, queries)
    for key in ("pose_enc", "depth", "world_points", "track", "vis", "conf"):
        assert torch.equal(again[key], outputs[key]), key
    batched = infer(model, torch.stack([images, images.flip(0)]), torch.stack([queries, queries]))
    assert batched["depth"].shape == (2, S, H, W, 1) and batched["track"].shape == (2, S, N, 2)
    torch.testing.assert_close(batched["depth"][0], outputs["depth"][0], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(batched["track"][0], outputs["track"][0], rtol=1e-5, atol=1e-4)


def test_lean_layers_equal_keep_all(model, inputs, outputs):
    layers, _ = model.aggregator(inputs[0][None], keep=model.config.needed_layers())
    assert [i for i, t in enumerate(layers) if t is not None] == [0, 1, 2]
    full = infer(model, *inputs, keep_all_layers=True)
    for key in ("pose_enc", "depth", "world_points", "track"):
        assert torch.equal(full[key], outputs[key]), key


def test_chunked_dense_heads_match_unchunked(model, inputs, outputs):
    model.config.dpt_chunk_size = 1
    try:
        chunked = infer(model, *inputs)
    finally:
        model.config.dpt_chunk_size = 8
    torch.testing.assert_close(chunked["depth"], outputs["depth"], rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(chunked["track"], outputs["track"], rtol=1e-4, atol=1e-3)


def test_bf16_autocast_close_to_fp32(model, inputs, outputs):
    low = infer(model, *inputs, precision="bf16")
    assert low["depth"].dtype == torch.float32  # dense heads compute in fp32 regardless
    torch.testing.assert_close(low["pose_enc"], outputs["pose_enc"], rtol=0.02, atol=0.02)
    torch.testing.assert_close(low["depth"], outputs["depth"], rtol=0.01, atol=0.01)
    torch.testing.assert_close(low["world_points"], outputs["world_points"], rtol=0.02, atol=0.01)
    torch.testing.assert_close(low["track"], outputs["track"], rtol=0.0, atol=0.5)  # pixels
    torch.testing.assert_close(low["vis"].float(), outputs["vis"], rtol=0.0, atol=0.02)  # autocast dtype, as upstream
    assert not torch.equal(low["pose_enc"], outputs["pose_enc"])  # bf16 really was used


def test_bf16_weights_close_to_fp32(model, inputs, outputs):
    half = VGGT(model.config).eval()
    half.load_state_dict(model.state_dict())
    half.aggregator.to(torch.bfloat16)
    low = infer(half, inputs[0], None, precision="bf16")
    assert low["depth"].dtype == torch.float32
    torch.testing.assert_close(low["pose_enc"], outputs["pose_enc"], rtol=0.1, atol=0.1)
    torch.testing.assert_close(low["depth"].log(), outputs["depth"].log(), rtol=0.1, atol=0.1)


def test_input_validation(model):
    with pytest.raises(ModelError, match="multiple of the patch size"):
        model(torch.rand(1, 3, 140, 150))
    with pytest.raises(ModelError, match=r"\[S,3,H,W\]"):
        model(torch.rand(140, 154))


def test_config_validation():
    with pytest.raises(ModelError, match="embed_dim"):
        VGGTConfig(patch_embed="dinov2_vits14_reg", embed_dim=128)
    with pytest.raises(ModelError, match="head_layers"):
        VGGTConfig(**{**TINY, "head_layers": (0, 1, 2, 3)})
    cfg = VGGTConfig(dpt_out_channels=[256, 512, 1024, 1024])
    assert cfg.dpt_out_channels == (256, 512, 1024, 1024) and cfg.needed_layers() == (4, 11, 17, 23)
