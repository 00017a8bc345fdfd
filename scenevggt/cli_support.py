"""Small helpers shared by the CLI's subcommands."""

from __future__ import annotations

import importlib.util


def module_exists(module_name: str) -> bool:
    """Subcommands and converters are optional modules; a missing one is simply not offered."""
    try:
        return importlib.util.find_spec(module_name) is not None
    except ModuleNotFoundError:
        return False
