"""The floors of the house (ARCHITECTURE.md), checked from the import statements of every file.

Imports inside functions count too: a lazy import is still a dependency, and it is how cycles hide.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# The pipeline core: takes Frames, returns results; never opens a file or a recording.
CORE = ("scenevggt/geometry", "scenevggt/semantics", "scenevggt/memory", "scenevggt/pipeline", "scenevggt/model")
# Modules that read or write recordings, or drive runs (the I/O side of the house).
IO_MODULES = ("mcap", "mcap_protobuf", "data_schemas.reader", "data_schemas.writer", "data_schemas.frames",
              "converters", "recorders", "scenevggt.replay", "scenevggt.commands", "scenevggt.cli",
              "scenevggt.eval", "scenevggt.diff")
GROUND = ("converters", "recorders", "data_schemas")
# Helpers for tests and benchmarks only (toy scene, oracle geometry, stress weights): the library never needs them.
TESTING = "scenevggt/testing"


def library_parts(root: Path = ROOT) -> tuple[str, ...]:
    """Every folder and top-level module of the installed library, scenevggt/testing left out."""
    parts = [p.relative_to(root).as_posix() for p in sorted((root / "scenevggt").iterdir())
             if (p.is_dir() and (p / "__init__.py").exists()) or p.suffix == ".py"]
    return (*GROUND, *(part for part in parts if part != TESTING))


def imported_modules(path: Path, root: Path = ROOT) -> list[str]:
    """Absolute names of every module `path` imports (relative imports resolved against its package)."""
    package = path.relative_to(root).with_suffix("").parts[:-1]
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(package[: len(package) - node.level + 1])
                names.append(".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                names.append(node.module)
    return names


def violations(folders: tuple[str, ...], forbidden: tuple[str, ...], root: Path = ROOT) -> list[str]:
    found = []
    for folder in folders:
        paths = [root / folder] if folder.endswith(".py") else sorted((root / folder).rglob("*.py"))
        for path in paths:
            for name in imported_modules(path, root):
                if any(name == bad or name.startswith(bad + ".") for bad in forbidden):
                    found.append(f"{path.relative_to(root)} imports {name}")
    return found


def test_ground_floor_never_imports_the_pipeline():
    assert violations(GROUND, ("scenevggt",)) == []


def test_data_schemas_depends_on_nothing_of_ours():
    assert violations(("data_schemas",), ("scenevggt", "converters", "recorders")) == []


def test_pipeline_core_does_no_io():
    assert violations(CORE, IO_MODULES) == []


def test_the_library_never_imports_the_testing_helpers():
    parts = library_parts()
    assert {"scenevggt/cli.py", "scenevggt/pipeline", "scenevggt/eval", "data_schemas"} <= set(parts)
    assert TESTING not in parts
    assert violations(parts, ("scenevggt.testing",)) == []


def test_testing_rule_sees_top_level_modules_and_spares_the_testing_package(tmp_path):
    (tmp_path / "scenevggt" / "testing").mkdir(parents=True)
    (tmp_path / "scenevggt" / "testing" / "__init__.py").write_text("from scenevggt.testing import toy_scene\n")
    (tmp_path / "scenevggt" / "config.py").write_text("from .testing.toy_scene import toy_frames\n")
    parts = library_parts(tmp_path)
    assert "scenevggt/config.py" in parts and TESTING not in parts
    assert violations(parts, ("scenevggt.testing",), root=tmp_path) == [
        "scenevggt/config.py imports scenevggt.testing.toy_scene"]


@pytest.mark.parametrize("line, caught", [
    ("from scenevggt.errors import InputError", True),
    ("import scenevggt.cli", True),
    ("def f():\n    from scenevggt import config", True),
    ("from data_schemas.errors import InputError", False),
    ("import scenevggt_other", False),
])
def test_checker_sees_planted_imports(tmp_path, line, caught):
    planted = tmp_path / "converters" / "planted.py"
    planted.parent.mkdir()
    planted.write_text(line + "\n")
    assert bool(violations(("converters",), ("scenevggt",), root=tmp_path)) is caught


def test_relative_imports_resolve_to_their_package(tmp_path):
    planted = tmp_path / "scenevggt" / "semantics" / "planted.py"
    planted.parent.mkdir(parents=True)
    planted.write_text("from ..replay import runner\nfrom .masks import InstanceMask\n")
    assert imported_modules(planted, tmp_path) == ["scenevggt.replay", "scenevggt.semantics.masks"]
    assert violations(("scenevggt/semantics",), IO_MODULES, root=tmp_path) == [
        "scenevggt/semantics/planted.py imports scenevggt.replay"]
