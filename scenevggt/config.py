"""The full pipeline configuration: one dataclass tree, loadable from TOML and flags, written into outputs.

TOML layout (every key optional; unknown keys are an error so typos never pass silently):

    seed = 0
    threads = 2
    device = "cpu"
    [geometry]
    block_size = 10
    [semantics]
    segmenter = "none"
    [semantics.reid]
    chamfer_threshold_m = 0.3

Sections are read generically from the dataclass fields, so the geometry and semantics owners can add
fields to their dataclasses without touching this file; a `Literal` annotation lists a string option's
values. Precedence: defaults < TOML file < flags. A section class may declare `LEGACY_KEYS` (old key ->
its new dotted place: loaded with a ConfigDeprecationWarning) and `DERIVED` (fields that follow another
setting: refused as keys, left out of the written config).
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
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from scenevggt.choices import choice_error
from scenevggt.errors import ConfigError
from scenevggt.geometry.config import GeometryConfig
from scenevggt.semantics.config import SemanticsConfig

SECTIONS = ("geometry", "semantics")
_DEVICE = re.compile(r"^(cpu|cuda(:\d+)?|mps)$")


class ConfigDeprecationWarning(FutureWarning):
    """A config key that still loads but has moved (shown by default: FutureWarning is for users)."""


@dataclass
class PipelineConfig:
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    semantics: SemanticsConfig = field(default_factory=SemanticsConfig)
    seed: int = 0
    threads: int = 2
    device: str = "cpu"  # "cpu", "cuda", "cuda:N"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (tuples become lists, DERIVED fields left out); `from_dict(to_dict())`
        round-trips."""
        values = _jsonable(dataclasses.asdict(self))
        for path in _derived_paths():
            *parents, name = path.split(".")
            table = values
            for part in parents:
                table = table[part]
            table.pop(name, None)
        return values

    def to_json(self) -> str:
        """Canonical text (sorted keys): the form stored in output metadata and compared by diff."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @staticmethod
    def from_dict(values: dict[str, Any], where: str = "config") -> "PipelineConfig":
        """From `to_dict()` output, or a config written by the first release (flat keys, with a warning)."""
        config = PipelineConfig()
        values = upgrade_legacy_keys(values, where)
        try:
            update_from_dict(config, values, "config")
            validate(config)
        except ConfigError as exc:
            if where == "config":
                raise
            raise ConfigError(f"{where}: {exc}") from None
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


def _section_classes() -> dict[str, type]:
    hints = typing.get_type_hints(PipelineConfig)
    return {name: hints[name] for name in SECTIONS}


def _derived_paths() -> dict[str, str]:
    """Full dotted key of every DERIVED field -> the full key of the setting it follows."""
    return {f"{section}.{path}": f"{section}.{source}" for section, cls in _section_classes().items()
            for path, source in getattr(cls, "DERIVED", {}).items()}


def _legacy_paths() -> dict[str, str]:
    """Full dotted old key -> its full dotted place now."""
    return {f"{section}.{old}": f"{section}.{new}" for section, cls in _section_classes().items()
            for old, new in getattr(cls, "LEGACY_KEYS", {}).items()}


def _warn_moved(where: str, old: str, new: str) -> None:
    warnings.warn(f"{where}: config key {old} is deprecated and goes in the next release; use {new} "
                  f"([{new.rpartition('.')[0]}] {new.rpartition('.')[2]})", ConfigDeprecationWarning, stacklevel=4)


def upgrade_legacy_keys(values: dict[str, Any], where: str = "config", warn: bool = True) -> dict[str, Any]:
    """A copy of a (TOML) dict with the first release's flat keys moved to their sections (each one warned
    about unless `warn` is False); an old key given together with its new place is an error."""
    if not isinstance(values, dict):
        return values
    out = dict(values)
    for old, new in _legacy_paths().items():
        section, _, key = old.partition(".")
        table = out.get(section)
        if not isinstance(table, dict) or key not in table:
            continue
        table = out[section] = dict(table)
        value = table.pop(key)
        *parents, leaf = new.split(".")[1:]
        target, place = table, section
        for part in parents:
            place = f"{place}.{part}"
            if not isinstance(target.get(part, {}), dict):
                raise ConfigError(f"{where}: {place}: expected a table, got {target[part]!r}")
            target[part] = dict(target.get(part, {}))
            target = target[part]
        if leaf in target:
            raise ConfigError(f"{where}: {old} and {new} are the same setting; give only {new}")
        if warn:
            _warn_moved(where, old, new)
        target[leaf] = value
    return out


def _coerce(value: Any, annotation: Any, where: str) -> Any:
    """Check (TOML values) or convert (flag strings) `value` to the field's declared type."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(choice_error(where, value, args))
        return value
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
    derived = _derived_paths()
    for key, value in values.items():
        name = f"{where}.{key}" if where != "config" else key
        if key not in types_:
            known = ", ".join(sorted(k for k in types_ if f"{where}.{k}" not in derived))
            raise ConfigError(f"{where}: unknown key {key!r} (known: {known})")
        if name in derived:
            raise ConfigError(f"{name} is not a setting of its own: it follows {derived[name]}")
        current = getattr(obj, key)
        if dataclasses.is_dataclass(current):
            update_from_dict(current, value, name)
        else:
            setattr(obj, key, _coerce(value, types_[key], name))


def set_value(config: PipelineConfig, dotted: str, value: Any) -> None:
    """`--set section.key=value` / flag override; strings are converted to the field's type."""
    moved = _legacy_paths().get(dotted)
    if moved is not None:
        _warn_moved("--set", dotted, moved)
        dotted = moved
    derived = _derived_paths()
    if dotted in derived:
        raise ConfigError(f"{dotted} is not a setting of its own: it follows {derived[dotted]}")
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
    if getattr(g, "keyframes", 0) < 0:
        raise ConfigError(f"geometry.keyframes must be >= 0, got {g.keyframes}")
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
        data = upgrade_legacy_keys(data, str(p))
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
