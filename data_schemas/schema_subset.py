"""The subset of JSON Schema that Foxglove and Lichtblick turn into message definitions, as a checker.

Why: the viewers do not validate with a general JSON-Schema library; they walk `properties` and map
each field's single `type` string to a message field. Anything else (a type array such as
`["number", "null"]`, an array of arrays, a field without a type) raises an error alert and the
whole channel shows nothing. The rules below are read from Lichtblick's `parseJsonSchema`
(packages/mcap-support), which Foxglove Studio shares:
- the root and every nested object have `"type": "object"`;
- each property has one `type` string: boolean, string (no contentEncoding, or base64), number,
  integer, object (checked recursively) or array; or a `oneOf` whose alternatives are number consts;
- an array's `items` is one schema whose type is boolean, string (no contentEncoding), number,
  integer or object (so no arrays of arrays).
Keywords the viewer ignores (required, enum, description, additionalProperties, ...) are allowed.
"""

from __future__ import annotations

from typing import Any

_SCALARS = ("boolean", "string", "number", "integer")


def foxglove_schema_problems(schema: dict[str, Any], name: str = "schema") -> list[str]:
    """Every place where `schema` leaves the viewer's subset, as 'path: problem' lines (empty = fine)."""
    problems: list[str] = []
    _check_object(schema, name, problems)
    return problems


def _check_object(schema: Any, path: str, problems: list[str]) -> None:
    if not isinstance(schema, dict) or schema.get("type") != "object":
        got = schema.get("type") if isinstance(schema, dict) else schema
        problems.append(f"{path}: expected \"type\": \"object\", got {got!r}")
        return
    properties = schema.get("properties", {})
    if not isinstance(properties, dict):
        problems.append(f"{path}: properties must be an object")
        return
    for key, field in properties.items():
        _check_field(field, f"{path}.{key}", problems)


def _check_field(field: Any, path: str, problems: list[str]) -> None:
    if not isinstance(field, dict):
        problems.append(f"{path}: a field schema must be an object")
        return
    if isinstance(field.get("oneOf"), list):
        if not all(isinstance(alt, dict) and isinstance(alt.get("const"), (int, float)) for alt in field["oneOf"]):
            problems.append(f"{path}: oneOf alternatives must all be number consts")
        return
    kind = field.get("type")
    if kind in _SCALARS:
        if kind == "string" and field.get("contentEncoding") not in (None, "base64"):
            problems.append(f"{path}: contentEncoding {field['contentEncoding']!r} (only base64)")
    elif kind == "object":
        _check_object(field, path, problems)
    elif kind == "array":
        found = field.get("items")
        items: dict[str, Any] = found if isinstance(found, dict) else {}
        item_kind = items.get("type")
        if item_kind == "object":
            _check_object(items, f"{path}[]", problems)
        elif item_kind not in _SCALARS:
            problems.append(f"{path}[]: array items need one type of {', '.join(_SCALARS)} or object, "
                            f"got {item_kind!r}")
        elif item_kind == "string" and items.get("contentEncoding") is not None:
            problems.append(f"{path}[]: array items of strings cannot have a contentEncoding")
    else:
        problems.append(f"{path}: type must be one string of {', '.join(_SCALARS)}, object or array, got {kind!r}")
