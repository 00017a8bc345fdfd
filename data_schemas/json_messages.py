"""Our own message types (no Foxglove schema fits), as JSON with an embedded JSON Schema.

Encoding is canonical (sorted keys, fixed separators, floats rounded to fixed digits) so that the same
values always give the same bytes.

A field without a value (None, or a non-finite float) is left out of the message, never written as
null: Foxglove and Lichtblick read one type string per field (no `["number", "null"]`), so every
schema here keeps to the subset `schema_subset.foxglove_schema_problems` checks. Readers treat a
missing optional field as None, and still accept the nulls that files written before this rule hold.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from typing import Any

from .errors import ContractError
from .records import OBJECT_STATE_NAMES, ChangeEvent, ImuSample, ObjectState, SeatAnswer, vec3

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_OPTIONAL_NUM = {"type": "number", "description": "left out when unknown"}

_OBJECT_STATE = {
    "type": "object",
    "properties": {
        "object_id": {"type": "integer"}, "class_name": {"type": "string"},
        "state": {"type": "string", "enum": list(OBJECT_STATE_NAMES)},
        "confidence": {"type": "number"}, "position": _VEC3, "box_min": _VEC3, "box_max": _VEC3,
        "first_seen_ns": {"type": "integer"}, "last_seen_ns": {"type": "integer"},
        "distance_m": _OPTIONAL_NUM, "bearing_deg": _OPTIONAL_NUM,
    },
    "required": ["object_id", "class_name", "state", "confidence", "position"],
}
_EVENT = {
    "type": "object",
    "properties": {
        "timestamp_ns": {"type": "integer"}, "object_id": {"type": "integer"}, "class_name": {"type": "string"},
        "kind": {"type": "string", "enum": ["appeared", "left_view", "reappeared", "removed", "moved"]},
        "position": dict(_VEC3, description="left out when unknown"), "detail": {"type": "string"},
        "from_position": dict(_VEC3, description="moved: where the object was before; left out otherwise"),
    },
    "required": ["timestamp_ns", "object_id", "class_name", "kind"],
}
_SEAT = {
    "type": "object",
    "properties": {
        "seat_id": {"type": "integer"}, "class_name": {"type": "string"},
        "status": {"type": "string", "enum": ["free", "occupied", "unknown"]}, "position": _VEC3,
        "distance_m": _OPTIONAL_NUM, "bearing_deg": _OPTIONAL_NUM,
        "occupant_ids": {"type": "array", "items": {"type": "integer"}},
    },
    "required": ["seat_id", "class_name", "status", "position"],
}

JSON_SCHEMAS: dict[str, dict[str, Any]] = {
    "scenevggt.ObjectStates": {
        "title": "scenevggt.ObjectStates", "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}, "block_index": {"type": "integer"},
                       "objects": {"type": "array", "items": _OBJECT_STATE}},
        "required": ["timestamp_ns", "objects"],
    },
    "scenevggt.ChangeEvents": {
        "title": "scenevggt.ChangeEvents", "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}, "events": {"type": "array", "items": _EVENT}},
        "required": ["timestamp_ns", "events"],
    },
    "scenevggt.SeatAnswers": {
        "title": "scenevggt.SeatAnswers", "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}, "seats": {"type": "array", "items": _SEAT}},
        "required": ["timestamp_ns", "seats"],
    },
    "scenevggt.InstanceClasses": {
        "title": "scenevggt.InstanceClasses", "description": "instance id -> COCO class name",
        "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"},
                       "classes": {"type": "object", "additionalProperties": {"type": "string"}},
                       "scores": {"type": "object", "additionalProperties": {"type": "number"}}},
        "required": ["timestamp_ns", "classes"],
    },
    "scenevggt.Imu": {
        "title": "scenevggt.Imu", "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}, "linear_acceleration": _VEC3,
                       "angular_velocity": dict(_VEC3, description="left out when the IMU has no gyroscope")},
        "required": ["timestamp_ns", "linear_acceleration"],
    },
    "scenevggt.PoseError": {
        "title": "scenevggt.PoseError",
        "description": "one frame's raw pose against ground truth, after the SE3 fit published as world -> gt_world",
        "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}, "translation_m": {"type": "number"},
                       "rotation_deg": {"type": "number"}},
        "required": ["timestamp_ns", "translation_m", "rotation_deg"],
    },
    "scenevggt.Diagnostics": {
        "title": "scenevggt.Diagnostics",
        "description": "stage timings and memory; wall-clock based, NOT deterministic, ignored by diff",
        "type": "object",
        "properties": {"timestamp_ns": {"type": "integer"}},
        "additionalProperties": True,
    },
}

_DIGITS = 9


def _canonical(value: Any) -> Any:
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return round(value, _DIGITS) + 0.0
    if isinstance(value, dict):  # no nulls: a field without a value is left out (see the module docstring)
        items = ((str(k), _canonical(v)) for k, v in value.items())
        return {k: v for k, v in items if v is not None}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return _canonical(value.item())
    return value


def encode_json(payload: dict[str, Any]) -> bytes:
    return json.dumps(_canonical(payload), sort_keys=True, separators=(",", ":")).encode()


def decode_json(data: bytes, where: str = "message") -> dict[str, Any]:
    try:
        return json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ContractError(f"{where}: not valid JSON ({exc})") from None


def _vec3(v: Any, field: str) -> tuple[float, float, float]:
    """A 3-vector field; anything but three numbers breaks the contract (its schema says 3 items)."""
    try:
        return vec3(v)
    except (TypeError, ValueError):
        raise ContractError(f"{field}: expected 3 numbers, got {v!r}") from None


def _optional_vec3(v: Any, field: str) -> tuple[float, float, float] | None:
    return None if v is None else _vec3(v, field)


def object_states_message(timestamp_ns: int, objects: list[ObjectState], block_index: int | None = None) -> dict:
    msg = {"timestamp_ns": int(timestamp_ns), "objects": [asdict(o) for o in objects]}
    if block_index is not None:
        msg["block_index"] = int(block_index)
    return msg


def decode_object_states(msg: dict) -> list[ObjectState]:
    out = []
    for o in msg.get("objects", []):
        out.append(ObjectState(
            object_id=int(o["object_id"]), class_name=o["class_name"], state=o["state"],
            confidence=float(o["confidence"]), position=_vec3(o["position"], "object_states.position"),
            box_min=_vec3(o.get("box_min", o["position"]), "object_states.box_min"),
            box_max=_vec3(o.get("box_max", o["position"]), "object_states.box_max"),
            first_seen_ns=int(o.get("first_seen_ns", 0)), last_seen_ns=int(o.get("last_seen_ns", 0)),
            distance_m=o.get("distance_m"), bearing_deg=o.get("bearing_deg")))
    return out


def change_events_message(timestamp_ns: int, events: list[ChangeEvent]) -> dict:
    return {"timestamp_ns": int(timestamp_ns), "events": [asdict(e) for e in events]}


def decode_change_events(msg: dict) -> list[ChangeEvent]:
    return [ChangeEvent(int(e["timestamp_ns"]), int(e["object_id"]), e["class_name"], e["kind"],
                        _optional_vec3(e.get("position"), "change_events.position"), e.get("detail", ""), _from_position(e))
            for e in msg.get("events", [])]


def _from_position(event: dict) -> tuple[float, float, float] | None:
    """The typed field; files written before it existed carry a move's old place as 'from=x,y,z' in the detail."""
    if event.get("from_position") is not None:
        return _vec3(event["from_position"], "change_events.from_position")
    if event.get("kind") != "moved":
        return None
    for part in (event.get("detail") or "").split(";"):
        if part.startswith("from="):
            try:
                values = tuple(float(v) for v in part[5:].split(","))
            except ValueError:
                raise ContractError(f"moved event of object {event.get('object_id')}: detail {part!r} is not "
                                    f"'from=x,y,z'") from None
            if len(values) == 3:
                return values
            raise ContractError(f"moved event of object {event.get('object_id')}: detail {part!r} is not "
                                f"'from=x,y,z'")
    return None


def seat_answers_message(timestamp_ns: int, seats: list[SeatAnswer]) -> dict:
    return {"timestamp_ns": int(timestamp_ns), "seats": [asdict(s) for s in seats]}


def decode_seat_answers(msg: dict) -> list[SeatAnswer]:
    return [SeatAnswer(int(s["seat_id"]), s["class_name"], s["status"], _vec3(s["position"], "seat_answers.position"),
                       s.get("distance_m"), s.get("bearing_deg"), [int(i) for i in s.get("occupant_ids", [])])
            for s in msg.get("seats", [])]


def instance_classes_message(timestamp_ns: int, classes: dict[int, str], scores: dict[int, float] | None = None) -> dict:
    """`scores` (a segmenter's confidence per id, 0..1) is optional; readers that do not know it ignore it."""
    msg = {"timestamp_ns": int(timestamp_ns), "classes": {str(k): v for k, v in sorted(classes.items())}}
    if scores is not None:
        msg["scores"] = {str(k): float(v) for k, v in sorted(scores.items())}
    return msg


def decode_instance_classes(msg: dict) -> dict[int, str]:
    return {int(k): v for k, v in msg.get("classes", {}).items()}


def decode_instance_scores(msg: dict) -> dict[int, float] | None:
    """The optional "scores" of an instance-classes message; None when the writer left them out (exact masks,
    files written before scores existed)."""
    scores = msg.get("scores")
    if scores is None:
        return None
    try:
        return {int(k): float(v) for k, v in scores.items()}
    except (AttributeError, TypeError, ValueError):
        raise ContractError(f"instance_classes.scores must map instance ids to numbers, got {scores!r}") from None


def imu_message(sample: ImuSample) -> dict:
    msg = {"timestamp_ns": sample.timestamp_ns, "linear_acceleration": list(sample.linear_acceleration)}
    if sample.angular_velocity is not None:
        msg["angular_velocity"] = list(sample.angular_velocity)
    return msg


def decode_imu(msg: dict) -> ImuSample:
    av = msg.get("angular_velocity")
    return ImuSample(int(msg["timestamp_ns"]), _vec3(msg["linear_acceleration"], "imu.linear_acceleration"),
                     _optional_vec3(av, "imu.angular_velocity"))
