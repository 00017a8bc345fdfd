"""The assistive scene's geometry: a room, a table with a laptop, six chairs in a 2x3 layout, people and bags.

World frame: metres, z up, floor at z = 0. The room spans x in [-3.0, 4.2], y in [-3.0, 3.0], z in
[0, 2.8]. Chairs face -x (towards where the camera starts); their backrests are on their +x side.
The room is an axis-aligned box; every object is a set of textured primitives (boxes, cylinders, spheres) in the object's own frame,
whose origin is on the floor; a placement is the world position of that origin (objects only
translate, never rotate, so a placement is a 3-vector). Structure (walls, floor, ceiling) has
instance id 0. Ids are stable per physical object: the bag that moves keeps its id.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from .textures import MATERIAL_INDEX

ROOM_MIN = (-3.0, -3.0, 0.0)
ROOM_MAX = (4.2, 3.0, 2.8)
SEAT_TOP_Z = 0.47

# chair id -> floor position of the chair's origin (below its seat centre); ids 1-3 front row left to right
# as seen from the start, 4-6 back row left to right
CHAIR_POSITIONS: dict[int, tuple[float, float, float]] = {
    1: (2.0, 0.75, 0.0), 2: (2.0, 0.0, 0.0), 3: (2.0, -0.75, 0.0),
    4: (2.9, 0.75, 0.0), 5: (2.9, 0.0, 0.0), 6: (2.9, -0.75, 0.0),
}
TABLE_POSITION = (-0.2, 2.3, 0.0)


@dataclass(frozen=True)
class Part:
    """One primitive: triangles in the owning object's frame, and its material."""

    vertices: np.ndarray  # (n, 3) float32
    triangles: np.ndarray  # (m, 3) int32
    material: int


@dataclass(frozen=True)
class SceneObject:
    object_id: int  # 0 = structure
    class_name: str  # COCO class name ("" for structure)
    parts: tuple[Part, ...]

    def bounds(self, anchor: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        pts = np.concatenate([p.vertices for p in self.parts]) + np.asarray(anchor, dtype=np.float32)
        return pts.min(axis=0).astype(np.float64), pts.max(axis=0).astype(np.float64)


def _part(mesh: o3d.geometry.TriangleMesh, material: str) -> Part:
    return Part(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.triangles, dtype=np.int32),
                MATERIAL_INDEX[material])


def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, material: str) -> Part:
    mesh = o3d.geometry.TriangleMesh.create_box(x1 - x0, y1 - y0, z1 - z0)
    mesh.translate((x0, y0, z0))
    return _part(mesh, material)


def cylinder(x: float, y: float, z0: float, z1: float, radius: float, material: str) -> Part:
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius, z1 - z0, resolution=16, split=1)
    mesh.translate((x, y, (z0 + z1) / 2))
    return _part(mesh, material)


def sphere(x: float, y: float, z: float, radius: float, material: str) -> Part:
    mesh = o3d.geometry.TriangleMesh.create_sphere(radius, resolution=12)
    mesh.translate((x, y, z))
    return _part(mesh, material)


@dataclass(frozen=True)
class Room:
    """The room's inside as an axis-aligned box (instance id 0), ray-cast analytically: its huge faces would
    slow every ray in a BVH. Faces are ordered (x lo, x hi, y lo, y hi, z lo = floor, z hi = ceiling)."""

    lo: tuple[float, float, float] = ROOM_MIN
    hi: tuple[float, float, float] = ROOM_MAX
    face_materials: tuple[int, ...] = tuple(MATERIAL_INDEX[m] for m in
                                            ("wall", "wall", "wall", "wall", "floor", "ceiling"))


def chair(object_id: int) -> SceneObject:
    legs = tuple(box(sx * 0.19 - 0.02, sx * 0.19 + 0.02, sy * 0.19 - 0.02, sy * 0.19 + 0.02, 0.0, 0.42, "chair_frame")
                 for sx in (-1, 1) for sy in (-1, 1))
    posts = tuple(box(0.19, 0.23, sy * 0.19 - 0.02, sy * 0.19 + 0.02, SEAT_TOP_Z, 0.95, "chair_frame") for sy in (-1, 1))
    seat = box(-0.23, 0.23, -0.23, 0.23, 0.42, SEAT_TOP_Z, "chair_seat")
    back = box(0.19, 0.23, -0.21, 0.21, 0.60, 0.93, "chair_seat")
    return SceneObject(object_id, "chair", legs + posts + (seat, back))


def seated_person(object_id: int, shirt: str) -> SceneObject:
    parts = []
    for side in (-1, 1):
        y0, y1 = sorted((side * 0.02, side * 0.17))
        parts += [box(-0.28, 0.12, y0, y1, SEAT_TOP_Z, 0.61, "trousers"),  # thigh
                  box(-0.34, -0.22, y0, y1, 0.06, 0.57, "trousers"),  # shin
                  box(-0.42, -0.20, y0, y1, 0.0, 0.08, "shoes")]
        a0, a1 = sorted((side * 0.19, side * 0.26))
        parts += [box(-0.02, 0.12, a0, a1, 0.70, 1.02, shirt),  # upper arm
                  box(-0.26, -0.02, a0, a1, 0.62, 0.71, "skin")]  # forearm on the thigh
    parts += [box(-0.04, 0.17, -0.19, 0.19, SEAT_TOP_Z, 1.05, shirt),  # torso
              cylinder(0.06, 0.0, 1.04, 1.13, 0.05, "skin"),  # neck
              sphere(0.06, 0.0, 1.23, 0.11, "skin")]
    return SceneObject(object_id, "person", tuple(parts))


def backpack(object_id: int) -> SceneObject:
    return SceneObject(object_id, "backpack", (
        box(-0.02, 0.17, -0.15, 0.15, SEAT_TOP_Z, 0.86, "backpack"),
        box(-0.07, -0.02, -0.11, 0.11, 0.52, 0.72, "backpack"),  # front pocket
        box(0.04, 0.10, -0.05, 0.05, 0.86, 0.90, "shoes"),  # carry loop
    ))


def handbag(object_id: int) -> SceneObject:
    return SceneObject(object_id, "handbag", (
        box(-0.12, 0.10, -0.14, 0.14, SEAT_TOP_Z, 0.68, "handbag"),
        box(-0.02, 0.0, -0.10, -0.08, 0.68, 0.80, "shoes"),
        box(-0.02, 0.0, 0.08, 0.10, 0.68, 0.80, "shoes"),
        box(-0.02, 0.0, -0.10, 0.10, 0.78, 0.80, "shoes"),
    ))


def dining_table(object_id: int) -> SceneObject:
    legs = tuple(box(sx * 0.64 - 0.03, sx * 0.64 + 0.03, sy * 0.34 - 0.03, sy * 0.34 + 0.03, 0.0, 0.72, "chair_frame")
                 for sx in (-1, 1) for sy in (-1, 1))
    return SceneObject(object_id, "dining table", legs + (box(-0.7, 0.7, -0.4, 0.4, 0.72, 0.76, "table"),))


def laptop(object_id: int) -> SceneObject:
    return SceneObject(object_id, "laptop", (
        box(-0.17, 0.17, -0.12, 0.11, 0.76, 0.78, "laptop"),
        box(-0.17, 0.17, 0.11, 0.125, 0.78, 1.00, "laptop"),
    ))


@dataclass(frozen=True)
class World:
    """Everything that can be in the room; which objects are where at a time is the script's business."""

    room: Room
    objects: dict[int, SceneObject]

    def classes(self) -> dict[int, str]:
        return {i: o.class_name for i, o in sorted(self.objects.items())}


# object ids (documented in the package docstring)
PERSON_LEAVING = 7  # sits on chair 1, leaves while the camera looks away
PERSON_STAYING = 8  # sits on chair 5 throughout
BACKPACK = 9  # on chair 3, moved to chair 4 while the camera looks away
HANDBAG = 10  # on chair 6 throughout
TABLE = 11
LAPTOP = 12


def build_world() -> World:
    objects: dict[int, SceneObject] = {cid: chair(cid) for cid in CHAIR_POSITIONS}
    objects[PERSON_LEAVING] = seated_person(PERSON_LEAVING, "shirt_a")
    objects[PERSON_STAYING] = seated_person(PERSON_STAYING, "shirt_b")
    objects[BACKPACK] = backpack(BACKPACK)
    objects[HANDBAG] = handbag(HANDBAG)
    objects[TABLE] = dining_table(TABLE)
    objects[LAPTOP] = laptop(LAPTOP)
    return World(Room(), objects)
