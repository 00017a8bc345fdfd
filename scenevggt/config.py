"""The full pipeline configuration: one dataclass tree, loadable from TOML and flags, written into outputs.

TOML layout (every key optional; unknown keys are an error so typos never pass silently):

    seed = 0
    threads = 2
    device = "cpu"
    [geometry]
    block_size = 10
    [semantics]
    segmenter = "none"

Sections are read generically from the dataclass fields, so the geometry and semantics owners can add
fields to their dataclasses without touching this file. Precedence: defaults < TOML file < flags.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from scenevggt.errors import ConfigError
from scenevggt.geometry.config import GeometryConfig
from scenevggt.semantics.config import SemanticsConfig

SECTIONS = ("geometry", "semantics")
_DEVICE = re.compile(r"^(cpu|cuda(:\d+)?|mps)$")
KNOWN_BACKENDS = ("rgbd", "vggt")
KNOWN_SEGMENTERS = ("none", "recorded", "yolo")


@dataclass
class PipelineConfig:
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    semantics: SemanticsConfig = field(default_factory=SemanticsConfig)
    seed: int = 0
    threads: int = 2
    device: str = "cpu"  # "cpu", "cuda", "cuda:N"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (tuples become lists); `from_dict(to_dict())` round-trips."""
        return _jsonable(dataclasses.asdict(self))

    def to_json(self) -> str:
        """Canonical text (sorted keys): the form stored in output metadata and compared by diff."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @staticmethod
    def from_dict(values: dict[str, Any], where: str = "config") -> "PipelineConfig":
        config = PipelineConfig()
        update_from_dict(config, values, where)
        validate(config)
        return config


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _field_types(obj: Any) -> dict[str, Any]:
    """Resolved annotations (the config modules use `from __future__ import annotations`)."""
    hints = typing.get_type_hints(type(obj))
    return {f.name: hints.get(f.name, Any) for f in dataclasses.fields(obj)}


def _coerce(value: Any, annotation: Any, where: str) -> Any:
    """Check (TOML values) or convert (flag strings) `value` to the field's declared type."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null") and type(None) in args):
            if type(None) in args:
                return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: invalid value {value!r}")
    if annotation is Any:
        return value
    if origin in (tuple, list):
        items = value
        if isinstance(value, str):
            items = [v for v in (s.strip() for s in value.strip("[]()").split(",")) if v]
        if not isinstance(items, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        inner = args[0] if args else Any
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(items):
                raise ConfigError(f"{where}: expected {len(args)} values, got {len(items)}")
            return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(items, args)))
        out = [_coerce(v, inner, f"{where}[{i}]") for i, v in enumerate(items)]
        return tuple(out) if origin is tuple else out
    if annotation is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no", "on", "off"):
            return value.lower() in ("true", "1", "yes", "on")
        raise ConfigError(f"{where}: expected true/false, got {value!r}")
    if annotation is int:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, str):
            try:
                return int(value, 0)
            except ValueError:
                pass
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    if annotation is float:
        if isinstance(value, bool):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        number = None
        if isinstance(value, (int, float)):
            number = float(value)
        elif isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                pass
        if number is not None and not math.isfinite(number):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        if number is not None:
            return number
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    if annotation is str:
        if isinstance(value, str):
            return value
        raise ConfigError(f"{where}: expected a string, got {value!r}")
    if isinstance(annotation, type) and dataclasses.is_dataclass(annotation):
        raise ConfigError(f"{where}: is a section, set its keys (e.g. {where}.<key>)")
    return value


def update_from_dict(obj: Any, values: dict[str, Any], where: str) -> None:
    """Set dataclass fields from a (TOML) dict, recursing into nested dataclass sections."""
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: expected a table, got {values!r}")
    types_ = _field_types(obj)
    for key, value in values.items():
        if key not in types_:
            known = ", ".join(sorted(types_))
            raise ConfigError(f"{where}: unknown key {key!r} (known: {known})")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            update_from_dict(current, value, f"{where}.{key}" if where != "config" else key)
        else:
            name = f"{where}.{key}" if where != "config" else key
            setattr(obj, key, _coerce(value, types_[key], name))


def set_value(config: PipelineConfig, dotted: str, value: Any) -> None:
    """`--set section.key=value` / flag override; strings are converted to the field's type."""
    parts = dotted.split(".")
    obj: Any = config
    for i, part in enumerate(parts):
        types_ = _field_types(obj)
        path = ".".join(parts[: i + 1])
        if part not in types_:
            known = ", ".join(sorted(types_))
            raise ConfigError(f"unknown config key {path!r} (known here: {known})")
        if i == len(parts) - 1:
            if dataclasses.is_dataclass(getattr(obj, part)):
                raise ConfigError(f"{path} is a section, set one of its keys ({path}.<key>=value)")
            setattr(obj, part, _coerce(value, types_[part], path))
        else:
            obj = getattr(obj, part)
            if not dataclasses.is_dataclass(obj):
                raise ConfigError(f"{path} is not a section")


def parse_set(item: str) -> tuple[str, str]:
    """`section.key=value` -> (key path, value string)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value")
    key, value = item.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"--set {item!r}: empty key")
    return key, value.strip()


def validate(config: PipelineConfig) -> None:
    """Reject values the pipeline cannot run with; sub-configs may add their own `validate()`."""
    if config.seed < 0:
        raise ConfigError(f"seed must be >= 0, got {config.seed}")
    if config.threads < 1:
        raise ConfigError(f"threads must be >= 1, got {config.threads}")
    if not _DEVICE.match(config.device):
        raise ConfigError(f"device must be cpu, cuda, cuda:N or mps, got {config.device!r}")
    _check_device_present(config.device)
    g, s = config.geometry, config.semantics
    if getattr(g, "block_size", 1) < 1:
        raise ConfigError(f"geometry.block_size must be >= 1, got {g.block_size}")
    if getattr(g, "keyframes", 0) < 0:
        raise ConfigError(f"geometry.keyframes must be >= 0, got {g.keyframes}")
    if getattr(g, "backend", "rgbd") not in KNOWN_BACKENDS:
        raise ConfigError(f"geometry.backend must be one of {', '.join(KNOWN_BACKENDS)}, got {g.backend!r}")
    if getattr(s, "segmenter", "none") not in KNOWN_SEGMENTERS:
        raise ConfigError(f"semantics.segmenter must be one of {', '.join(KNOWN_SEGMENTERS)}, got {s.segmenter!r}")
    for section in (g, s):
        check = getattr(section, "validate", None)
        if callable(check):
            try:
                check()
            except (ValueError, TypeError) as exc:
                raise ConfigError(str(exc)) from None


def _check_device_present(device: str) -> None:
    """A device that is not on this machine fails here, before any input is read or output written."""
    if device == "cpu":
        return
    import torch

    if device == "mps":
        if not (getattr(torch.backends, "mps", None) and torch.backends.mps.is_available()):
            raise ConfigError("device mps: not available on this machine")
        return
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    index = int(device.partition(":")[2] or 0)
    if index >= count:
        have = f"{count} CUDA device(s): cuda:0..cuda:{count - 1}" if count else "no CUDA device"
        raise ConfigError(f"device {device}: no such device (this machine has {have})")


def load_config(path: str | os.PathLike | None = None, *, sets: Iterable[str] = (),
                overrides: dict[str, Any] | None = None) -> PipelineConfig:
    """Defaults, then the TOML file, then `overrides` ({"geometry.block_size": 5}, None = not given),
    then `--set` items; validated at the end."""
    config = PipelineConfig()
    if path is not None:
        p = Path(path)
        try:
            with open(p, "rb") as f:
                data = tomllib.load(f)
        except FileNotFoundError:
            raise ConfigError(f"{p}: config file not found") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{p}: not valid TOML ({exc})") from None
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read config ({exc.strerror})") from None
        try:
            update_from_dict(config, data, "config")
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
    for key, value in (overrides or {}).items():
        if value is not None:
            set_value(config, key, value)
    sets = list(sets)
    for item in sets:
        set_value(config, *parse_set(item))
    try:
        validate(config)
    except ConfigError as exc:
        if path is None:
            raise
        flags = sets or any(v is not None for v in (overrides or {}).values())
        raise ConfigError(f"{path}{' (with flag overrides)' if flags else ''}: {exc}") from None
    return config
