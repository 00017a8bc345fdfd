"""What a batch runs on: recording files, folders (every `.mcap` inside) and manifests (TOML or JSON).

A manifest lists inputs with their own config overrides and ground truth (paths relative to the manifest):

    [defaults]
    set = ["semantics.segmenter=recorded"]   # applied to every input of this manifest
    [[input]]
    path = "sessions/kitchen.mcap"
    name = "kitchen"                         # optional; default: the file name without .mcap
    set = ["geometry.block_size=8"]          # optional, after the defaults
    ground_truth = "gt/kitchen.mcap"         # optional; default: the input's own /groundtruth channels

JSON: the same keys, `{"defaults": {...}, "input": [{...}, ...]}`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from scenevggt.errors import ConfigError, InputError

MANIFEST_SUFFIXES = (".toml", ".json")
INPUT_KEYS = {"path", "name", "set", "ground_truth"}
DEFAULT_KEYS = {"set"}


@dataclass(frozen=True)
class BatchInput:
    name: str  # output file stem: OUTDIR/<name>.mcap
    path: Path
    sets: tuple[str, ...] = ()  # config overrides, `section.key=value`
    ground_truth: Path | None = None  # None: the input itself, if it has ground-truth poses


def _name_of(path: Path) -> str:
    return path.name[:-5] if path.name.endswith(".mcap") else path.stem


def _folder(path: Path) -> list[BatchInput]:
    files = sorted(p for p in path.iterdir() if p.is_file() and p.name.endswith(".mcap")
                   and not p.name.startswith(".") and not p.name.endswith(".incomplete.mcap"))
    if not files:
        raise InputError(f"{path}: folder has no .mcap files")
    return [BatchInput(_name_of(p), p) for p in files]


def _strings(value, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: `set` must be a list of \"section.key=value\" strings")
    return tuple(value)


def _read_manifest(path: Path) -> dict:
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read manifest ({exc.strerror})") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: not a valid {path.suffix[1:].upper()} manifest ({one_line_text(exc)})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: manifest must be a table / object with an `input` list")
    return data


def one_line_text(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _manifest(path: Path) -> list[BatchInput]:
    data = _read_manifest(path)
    unknown = sorted(set(data) - {"defaults", "input"})
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {', '.join(unknown)} (allowed: defaults, input)")
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict) or set(defaults) - DEFAULT_KEYS:
        raise ConfigError(f"{path}: [defaults] may only hold: {', '.join(sorted(DEFAULT_KEYS))}")
    base_sets = _strings(defaults.get("set", []), f"{path} [defaults]")
    entries = data.get("input", [])
    if not isinstance(entries, list) or not entries:
        raise ConfigError(f"{path}: manifest lists no inputs ([[input]] with path = FILE)")
    out = []
    for k, raw in enumerate(entries):
        where = f"{path} input #{k + 1}"
        if not isinstance(raw, dict) or "path" not in raw:
            raise ConfigError(f"{where}: needs path = FILE")
        extra = sorted(set(raw) - INPUT_KEYS)
        if extra:
            raise ConfigError(f"{where}: unknown key(s) {', '.join(extra)} (allowed: {', '.join(sorted(INPUT_KEYS))})")
        file = path.parent / raw["path"]
        if not file.is_file():
            raise InputError(f"{where}: {file}: no such file")
        gt = path.parent / raw["ground_truth"] if raw.get("ground_truth") else None
        if gt is not None and not gt.is_file():
            raise InputError(f"{where}: ground truth {gt}: no such file")
        name = str(raw.get("name") or _name_of(file))
        if not name or "/" in name or os.sep in name or name.startswith("."):
            raise ConfigError(f"{where}: bad name {name!r} (a plain file name, used as OUTDIR/<name>.mcap)")
        out.append(BatchInput(name, file, base_sets + _strings(raw.get("set", []), where), gt))
    return out


def expand_inputs(inputs: list[str | os.PathLike]) -> list[BatchInput]:
    """Every input in order; two inputs that would write the same output name are an error."""
    items: list[BatchInput] = []
    for raw in inputs:
        path = Path(raw)
        if path.is_dir():
            items += _folder(path)
        elif path.is_file() and path.suffix.lower() in MANIFEST_SUFFIXES:
            items += _manifest(path)
        elif path.is_file():
            items.append(BatchInput(_name_of(path), path))
        else:
            raise InputError(f"{path}: no such file or folder")
    seen: dict[str, Path] = {}
    for item in items:
        if item.name in seen:
            raise ConfigError(f"two inputs would write the same output {item.name}.mcap: {seen[item.name]} and "
                              f"{item.path} (give them names in a manifest)")
        seen[item.name] = item.path
    if not items:
        raise InputError("no inputs given")
    return items
