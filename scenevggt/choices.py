"""String options are `Literal` types: the allowed values are written once, in the field's annotation.

The config loader reads them from there to reject a bad value with its key, and each section's
`validate()` reads them from there too (a dataclass built in code is checked by the same rule).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal


def literal_values(annotation: Any) -> tuple[Any, ...] | None:
    """The allowed values of a `Literal[...]` (or `Literal[...] | None`) annotation; None for other types."""
    if typing.get_origin(annotation) is Literal:
        return typing.get_args(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            values = literal_values(arg)
            if values is not None:
                return values
    return None


def choice_error(name: str, value: Any, allowed: tuple[Any, ...]) -> str:
    """The one wording of a wrong option, for the loader and for `validate()` alike."""
    return f"{name} must be one of {', '.join(repr(v) for v in allowed)}, got {value!r}"


def check_choices(obj: Any, prefix: str = "") -> list[str]:
    """Problems with the `Literal` fields of a dataclass (and of the dataclasses nested in it)."""
    problems = []
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            problems += check_choices(value, f"{prefix}{f.name}.")
            continue
        allowed = literal_values(hints.get(f.name))
        if allowed is not None and value not in allowed and not (value is None and _optional(hints[f.name])):
            problems.append(choice_error(prefix + f.name, value, allowed))
    return problems


def _optional(annotation: Any) -> bool:
    return typing.get_origin(annotation) in (typing.Union, types.UnionType) and type(None) in typing.get_args(annotation)
