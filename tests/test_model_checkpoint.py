"""Checkpoint compatibility of our VGGT with the published VGGT-1B names and shapes, and loader errors."""

from __future__ import annotations


import pytest
import torch
from safetensors.torch import save_file

from conftest import SHARED, require_shared
from scenevggt.errors import CheckpointError
from scenevggt.model import VGGT, VGGTConfig, file_sha256, load_vggt, load_weights, read_state_dict

torch.set_num_threads(1)

TINY = dict(patch_embed="conv", embed_dim=64, depth=2, num_heads=2, camera_trunk_depth=1, camera_num_heads=2,
            dpt_features=16, dpt_out_channels=(8, 16, 32, 32), head_layers=(0, 0, 1, 1), track_features=16,
            track_hidden_size=32, track_dpt_out_channels=(8, 16, 32, 32))
SMALL_DINO = dict(patch_embed="dinov2_vits14_reg", embed_dim=384, depth=2, num_heads=6, camera_trunk_depth=1,
                  camera_num_heads=4, dpt_features=16, dpt_out_channels=(8, 16, 32, 32), head_layers=(0, 1, 1, 1),
                  track_features=16, track_hidden_size=32, track_dpt_out_channels=(8, 16, 32, 32))


def _reference_keys() -> dict[str, tuple[int, ...]]:
    path = require_shared(SHARED / "reference" / "vggt_1b_state_dict.txt", "VGGT-1B reference key list")
    keys = {}
    for line in path.read_text().splitlines():
        if line.strip():
            name, shape = line.split(" ", 1)
            keys[name] = tuple(int(d) for d in shape.strip("() \n").split(",") if d.strip())
    return keys


def test_default_config_matches_published_state_dict():
    ref = _reference_keys()
    assert len(ref) == 1797
    with torch.device("meta"):
        model = VGGT()
    ours = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    assert [k for k in ref if k not in ours] == []
    assert [k for k in ours if k not in ref] == []
    assert {k: s for k, s in ref.items() if ours[k] != s} == {}
    assert list(ours) == list(ref)  # same registration order too
    assert "track_head.tracker.updateformer.virual_tracks" in ours
    assert sum(v.numel() for v in model.state_dict().values()) == 1_256_537_516


@pytest.mark.parametrize("cfg", [TINY, SMALL_DINO], ids=["conv", "dinov2_vits14_reg"])
def test_strict_round_trip(tmp_path, cfg):
    torch.manual_seed(0)
    src = VGGT(VGGTConfig(**cfg))
    state = src.state_dict()
    path = tmp_path / "w.safetensors"
    save_file({k: v.contiguous() for k, v in state.items()}, str(path))
    torch.manual_seed(1)
    dst = VGGT(VGGTConfig(**cfg))
    info = load_weights(dst, path)
    assert info.sha256 == file_sha256(path) and len(info.sha256) == 64
    assert info.num_tensors == len(state)
    for k, v in dst.state_dict().items():
        assert torch.equal(v, state[k]), k
    # .pt, onto a meta-built model (no random allocation)
    pt = tmp_path / "w.pt"
    torch.save(state, pt)
    model, info_pt = load_vggt(pt, VGGTConfig(**cfg))
    assert all(not p.is_meta for p in model.parameters())
    assert all(torch.equal(v, state[k]) for k, v in model.state_dict().items())
    assert info_pt.path == str(pt)


def test_bf16_aggregator_weights(tmp_path):
    src = VGGT(VGGTConfig(**TINY))
    path = tmp_path / "w.pt"
    torch.save(src.state_dict(), path)
    model, info = load_vggt(path, VGGTConfig(**TINY), aggregator_dtype=torch.bfloat16)
    assert model.aggregator.camera_token.dtype == torch.bfloat16
    assert model.depth_head.norm.weight.dtype == torch.float32
    assert info.dtype == "bfloat16"


def test_wrong_shapes_named(tmp_path):
    state = VGGT(VGGTConfig(**TINY)).state_dict()
    state["depth_head.norm.weight"] = torch.zeros(7)
    path = tmp_path / "bad.safetensors"
    save_file({k: v.contiguous() for k, v in state.items()}, str(path))
    with pytest.raises(CheckpointError, match=r"shape mismatches: depth_head\.norm\.weight"):
        load_weights(VGGT(VGGTConfig(**TINY)), path)


def test_missing_and_unexpected_named(tmp_path):
    state = VGGT(VGGTConfig(**TINY)).state_dict()
    del state["camera_head.empty_pose_tokens"]
    state["extra.thing"] = torch.zeros(1)
    path = tmp_path / "bad.pt"
    torch.save(state, path)
    with pytest.raises(CheckpointError) as err:
        load_weights(VGGT(VGGTConfig(**TINY)), path)
    assert "missing keys: camera_head.empty_pose_tokens" in str(err.value)
    assert "unexpected keys: extra.thing" in str(err.value)


def test_default_checkpoint_into_small_config_lists_problems(tmp_path):
    state = VGGT(VGGTConfig(**TINY)).state_dict()
    path = tmp_path / "tiny.pt"
    torch.save(state, path)
    with torch.device("meta"):
        other = VGGT(VGGTConfig(**{**TINY, "depth": 3, "head_layers": (0, 1, 2, 2)}))
    with pytest.raises(CheckpointError, match="missing keys: aggregator.frame_blocks.2"):
        load_weights(other, path)


def test_not_a_checkpoint(tmp_path):
    path = tmp_path / "notes.pt"
    path.write_text("this is not a checkpoint\n")
    with pytest.raises(CheckpointError, match="not a checkpoint file"):
        read_state_dict(path)
    broken = tmp_path / "broken.safetensors"
    broken.write_bytes(b"\x40\x00\x00\x00\x00\x00\x00\x00{\"a\": {\"dtype\":")
    with pytest.raises(CheckpointError, match="cannot be read"):
        read_state_dict(broken)
    torch.save({"step": 3}, tmp_path / "ints.pt")
    with pytest.raises(CheckpointError, match="state dict of tensors"):
        read_state_dict(tmp_path / "ints.pt")
    with pytest.raises(CheckpointError, match="not found"):
        load_weights(VGGT(VGGTConfig(**TINY)), tmp_path / "absent.safetensors")
    with pytest.raises(CheckpointError, match="not a checkpoint file"):
        load_weights(VGGT(VGGTConfig(**TINY)), tmp_path)


def test_offline_hub_id_says_how_to_pass_a_file(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(CheckpointError, match="pass its local path"):
        load_weights(VGGT(VGGTConfig(**TINY)), "facebook/VGGT-1B", cache_dir=str(tmp_path))
