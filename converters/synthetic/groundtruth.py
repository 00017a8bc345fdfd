"""Ground-truth object states, change events and free seats, derived frame by frame from the render.

Definitions (what eval scores against; also in the package docstring):
- visible: an object is visible in a frame when its instance id covers at least
  `visible_min_pixels(width, height)` pixels of that frame's colour-resolution instance image
  (occlusion included: it is what the camera actually sees).
- GT object states (one list per colour frame, at its timestamp; no block_index: align by time): an object appears in the list from the
  first frame it is visible; its state is RECENT when visible in this frame, RETAINED when it exists
  but is not visible, REMOVED once it has left the scene (from the change time on, whether or not the
  camera looks). confidence is 1 for RECENT / RETAINED, 0 for REMOVED. position is the centre of the
  object's axis-aligned world box (box_min / box_max) where it physically is now (a moved object
  reports its new place even before the camera sees it there; a removed one keeps its last place).
  first_seen_ns / last_seen_ns are the first and latest frame times at which it was visible.
  distance_m is from the camera centre to position; bearing_deg is atan2(x_cam, z_cam) of position in
  the camera frame (positive = to the user's right).
- events: at the change frame's time; 'removed' for the person who left (position = where they sat),
  'moved' for the backpack (position = new place; detail names both chairs, from_position the old place). Ids are
  stable per physical object: the moved backpack keeps its id. An evaluator that does not re-identify
  may score the move as 'removed' at the old place plus 'appeared' at the new one.
- seats: every chair every frame; 'occupied' when a person or a bag rests on it (occupant_ids), else
  'free'; position = the centre of the seat's top surface; distance / bearing as for objects.
"""

from __future__ import annotations

import math

import numpy as np

from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer

from . import scene as S
from .script import BACKPACK_FROM_CHAIR, BACKPACK_TO_CHAIR, SceneState, Timeline

VISIBLE_FRACTION = 0.0002  # of the image; 61 px at 640x480


def visible_min_pixels(width: int, height: int) -> int:
    return max(1, int(round(VISIBLE_FRACTION * width * height)))


def _where(T_world_camera: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    R, t = T_world_camera[:3, :3], T_world_camera[:3, 3]
    pc = R.T @ (np.asarray(p, dtype=np.float64) - t)
    return float(np.linalg.norm(p - t)), float(math.degrees(math.atan2(pc[0], pc[2])))


def _xyz(p) -> tuple[float, float, float]:
    return tuple(float(v) for v in p)


def seat_position(chair_id: int) -> np.ndarray:
    x, y, _ = S.CHAIR_POSITIONS[chair_id]
    return np.array([x, y, S.SEAT_TOP_Z])


class GroundTruthTracker:
    """Feed frames in order; returns that frame's object states, seats and events."""

    def __init__(self, world: S.World, timeline: Timeline) -> None:
        self.world, self.timeline = world, timeline
        self.first_seen: dict[int, int] = {}
        self.last_seen: dict[int, int] = {}
        self.last_box: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.previous: SceneState | None = None

    def update(self, index: int, timestamp_ns: int, instance_ids: np.ndarray, T_world_camera: np.ndarray,
               state: SceneState) -> tuple[list[ObjectState], list[SeatAnswer], list[ChangeEvent]]:
        h, w = instance_ids.shape
        counts = np.bincount(instance_ids.ravel(), minlength=max(self.world.objects) + 1)
        visible = {i for i in self.world.objects if counts[i] >= visible_min_pixels(w, h)}
        placements = state.placements()
        for i in visible:
            self.first_seen.setdefault(i, timestamp_ns)
            self.last_seen[i] = timestamp_ns
        objects = []
        for i, obj in sorted(self.world.objects.items()):
            if i in placements:
                self.last_box[i] = obj.bounds(placements[i])
            if i not in self.first_seen:
                continue
            lo, hi = self.last_box[i]
            centre = (lo + hi) / 2
            present = i in placements
            dist, bearing = _where(T_world_camera, centre)
            objects.append(ObjectState(
                object_id=i, class_name=obj.class_name,
                state="REMOVED" if not present else ("RECENT" if i in visible else "RETAINED"),
                confidence=1.0 if present else 0.0, position=_xyz(centre), box_min=_xyz(lo), box_max=_xyz(hi),
                first_seen_ns=self.first_seen[i], last_seen_ns=self.last_seen[i], distance_m=dist,
                bearing_deg=bearing))
        seating = state.seating()
        seats = []
        for chair_id in sorted(S.CHAIR_POSITIONS):
            occupants = sorted(o for o, c in seating.items() if c == chair_id)
            p = seat_position(chair_id)
            dist, bearing = _where(T_world_camera, p)
            seats.append(SeatAnswer(chair_id, "chair", "occupied" if occupants else "free", _xyz(p), dist, bearing,
                                    occupants))
        events = self._events(timestamp_ns, state)
        self.previous = state
        return objects, seats, events

    def _events(self, timestamp_ns: int, state: SceneState) -> list[ChangeEvent]:
        before = self.previous or SceneState(False, False)
        events = []
        if state.person_left and not before.person_left:
            lo, hi = self.last_box[S.PERSON_LEAVING]
            events.append(ChangeEvent(timestamp_ns, S.PERSON_LEAVING, "person", "removed", _xyz((lo + hi) / 2),
                                      "left chair 1"))
        if state.backpack_moved and not before.backpack_moved:
            obj = self.world.objects[S.BACKPACK]
            old = np.add(*obj.bounds(S.CHAIR_POSITIONS[BACKPACK_FROM_CHAIR])) / 2
            new = np.add(*obj.bounds(S.CHAIR_POSITIONS[BACKPACK_TO_CHAIR])) / 2
            events.append(ChangeEvent(
                timestamp_ns, S.BACKPACK, "backpack", "moved", _xyz(new),
                f"from_chair={BACKPACK_FROM_CHAIR};to_chair={BACKPACK_TO_CHAIR}", from_position=_xyz(old)))
        return events
