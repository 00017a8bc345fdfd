"""Metadata differences (config, code version, input digest): reported, never a failure by themselves."""

from __future__ import annotations

import json
from typing import Any

from data_schemas import topics as T
from scenevggt.config import upgrade_legacy_keys
from scenevggt.errors import ConfigError


def _flatten(value: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    else:
        out[prefix] = value


def replay_settings(metadata: dict[str, dict[str, str]]) -> dict[str, Any]:
    """The replay record, with its JSON config expanded to `config.section.key` entries (a config written by
    the first release, with flat keys, in today's layout: only real differences are reported)."""
    record = dict(metadata.get(T.REPLAY_METADATA, {}))
    flat: dict[str, Any] = {}
    config = record.pop("config", None)
    if config:
        try:
            values = json.loads(config)
            try:
                values = upgrade_legacy_keys(values, warn=False)
            except ConfigError:
                pass  # old and new keys together: report the config as written
            _flatten(values, "config", flat)
        except ValueError:
            flat["config"] = config
    record.pop("input_recording", None)
    flat.update(record)
    return flat


def compare_metadata(a: dict[str, dict[str, str]], b: dict[str, dict[str, str]]) -> list[tuple[str, Any, Any]]:
    """(key, value in A, value in B) for every replay setting that differs (None = absent)."""
    fa, fb = replay_settings(a), replay_settings(b)
    return [(k, fa.get(k), fb.get(k)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
