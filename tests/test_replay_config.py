"""PipelineConfig: TOML sections read generically, flag overrides, validation -> ConfigError."""

from __future__ import annotations

import pytest

from scenevggt.config import PipelineConfig, load_config
from scenevggt.errors import ConfigError


def test_toml_then_flags_then_set(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('seed = 7\nthreads = 1\n[geometry]\nblock_size = 6\nbackend = "rgbd"\n')
    c = load_config(p, overrides={"geometry.block_size": 8, "device": None}, sets=["geometry.keyframes=3",
                                                                                 "seed=9"])
    assert (c.seed, c.threads, c.geometry.block_size, c.geometry.keyframes, c.device) == (9, 1, 8, 3, "cpu")
    assert PipelineConfig.from_dict(c.to_dict()) == c
    assert load_config(sets=["geometry.weights=none"]).geometry.weights is None
    assert load_config(sets=["geometry.weights=/w.safetensors"]).geometry.weights == "/w.safetensors"


@pytest.mark.parametrize("text,message", [
    ("sed = 1\n", "unknown key 'sed'"),
    ("[geometry]\nblok_size = 3\n", "unknown key 'blok_size'"),
    ("[colour]\nx = 1\n", "unknown key 'colour'"),
    ("[geometry]\nblock_size = \"ten\"\n", "geometry.block_size: expected an integer"),
    ("[geometry]\nblock_size = 0\n", "block_size must be >= 1"),
    ('device = "gpu"\n', "device must be"),
    ('[geometry]\nbackend = "magic"\n', "geometry.backend must be one of"),
    ("seed = [\n", "not valid TOML"),
])
def test_bad_config_files(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[")) as info:
        load_config(p)
    if "TOML" not in message:
        assert str(p) in str(info.value)


def test_bad_overrides():
    with pytest.raises(ConfigError, match="unknown config key 'geometry.nope'"):
        load_config(sets=["geometry.nope=1"])
    with pytest.raises(ConfigError, match="is a section"):
        load_config(sets=["geometry=1"])
    with pytest.raises(ConfigError, match="expected section.key=value"):
        load_config(sets=["seed"])
    with pytest.raises(ConfigError, match="threads must be >= 1"):
        load_config(overrides={"threads": 0})
    with pytest.raises(ConfigError, match="no such|not found"):
        load_config("/nonexistent/config.toml")
