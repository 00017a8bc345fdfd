"""A tiny ray-cast scene for semantic tests: axis-aligned boxes in a room (floor + back wall).

Why: the faults of issue 12 live in the geometry (pose error, background depth under a mask edge, low
resolution), so the tests render frames whose depth and instance masks follow from a true camera pose,
and then hand the stage a pose, a mask or a resolution that carries the fault. World axes follow the
camera at identity: x right, y down, z forward; the floor is y = FLOOR_Y, the wall z = WALL_Z.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from data_schemas.records import CameraIntrinsics, Frame

FLOOR_Y, WALL_Z = 1.2, 6.0


@dataclass
class Thing:
    class_name: str
    instance_id: int
    boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]]  # (min xyz, max xyz)


def chair(iid: int, x: float, z: float) -> Thing:
    """Seat slab, back slab and four legs: thin parts, as a real chair has (0.45 m wide)."""
    y_seat = FLOOR_Y - 0.45
    legs = [((x + dx, y_seat, z + dz), (x + dx + 0.04, FLOOR_Y, z + dz + 0.04))
            for dx in (-0.225, 0.185) for dz in (-0.225, 0.185)]
    return Thing("chair", iid, [((x - 0.225, y_seat - 0.05, z - 0.225), (x + 0.225, y_seat, z + 0.225)),
                                ((x - 0.225, y_seat - 0.5, z + 0.185), (x + 0.225, y_seat - 0.05, z + 0.225))] + legs)


def block_thing(class_name: str, iid: int, centre, size) -> Thing:
    c, s = np.asarray(centre, float), np.asarray(size, float) / 2
    return Thing(class_name, iid, [(tuple(c - s), tuple(c + s))])


def intrinsics(width: int, height: int) -> CameraIntrinsics:
    """A 60 degree horizontal field of view at any resolution."""
    f = width / (2 * np.tan(np.radians(30)))
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


def look_at(eye, target) -> np.ndarray:
    """T_world_camera of a level camera at `eye` looking at `target` (y down)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(np.array([0.0, 1.0, 0.0]), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


def perturb(T: np.ndarray, dx_m=(0.0, 0.0, 0.0), yaw_deg: float = 0.0) -> np.ndarray:
    """The pose a tracker with this error would report: shifted in the world, turned about the camera's y."""
    a = np.radians(yaw_deg)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ R
    out[:3, 3] = T[:3, 3] + np.asarray(dx_m, float)
    return out


_RENDERED: dict = {}


def render(things: list[Thing], T_world_camera: np.ndarray, K: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(depth float32 HxW, instance ids uint16 HxW) by ray casting; a block's frames repeat, so views are cached."""
    key = (repr([(t.class_name, t.instance_id, t.boxes) for t in things]), np.asarray(T_world_camera).tobytes(),
           K.width, K.height, K.fx)
    if key not in _RENDERED:
        if len(_RENDERED) > 64:
            _RENDERED.clear()
        _RENDERED[key] = _cast(things, T_world_camera, K)
    depth, ids = _RENDERED[key]
    return depth.copy(), ids.copy()


def _cast(things: list[Thing], T_world_camera: np.ndarray, K: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.arange(K.width, dtype=np.float64), np.arange(K.height, dtype=np.float64))
    d_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)  # camera z = 1
    d = d_cam @ T_world_camera[:3, :3].T
    o = T_world_camera[:3, 3]
    best = np.full(u.shape, np.inf)
    ids = np.zeros(u.shape, np.uint16)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, value in ((1, FLOOR_Y), (2, WALL_Z)):
            t = (value - o[axis]) / d[..., axis]
            t = np.where(t > 0, t, np.inf)
            best = np.minimum(best, t)
        for thing in things:
            for lo, hi in thing.boxes:
                t1 = (np.asarray(lo) - o) / d
                t2 = (np.asarray(hi) - o) / d
                near = np.nanmax(np.minimum(t1, t2), axis=-1)
                far = np.nanmin(np.maximum(t1, t2), axis=-1)
                hit = (near <= far) & (near > 0) & (near < best)
                best = np.where(hit, near, best)
                ids[hit] = thing.instance_id
    depth = np.where(np.isfinite(best), best, np.nan).astype(np.float32)
    return depth, ids


def frame(index: int, things: list[Thing], T_true: np.ndarray, K: CameraIntrinsics,
          T_reported: np.ndarray | None = None, bleed_px: int = 0, depth_lag_px: int = 0) -> Frame:
    """A frame rendered from `T_true`; the pipeline is told `T_reported` (pose error). `bleed_px` dilates
    every instance mask, so its edge carries the depth behind the object; `depth_lag_px` shifts the depth
    image sideways against the colour (depth lag during a turn)."""
    depth, ids = render(things, T_true, K)
    if depth_lag_px:
        depth = np.roll(depth, depth_lag_px, axis=1)
    if bleed_px:
        grown = np.zeros_like(ids)
        kernel = np.ones((2 * bleed_px + 1, 2 * bleed_px + 1), np.uint8)
        for thing in sorted(things, key=lambda t: -int((ids == t.instance_id).sum())):
            m = cv2.dilate((ids == thing.instance_id).astype(np.uint8), kernel).astype(bool)
            grown[m] = thing.instance_id
        ids = grown
    classes = {t.instance_id: t.class_name for t in things}
    T = T_true if T_reported is None else T_reported
    return Frame(index, 1_000_000_000 + index * 33_333_333, np.zeros((K.height, K.width, 3), np.uint8), K, depth, K,
                 None, None, T.copy(), ids, classes)


def run_semantic_blocks(blocks, frames_per_block: int) -> list:
    """blocks[b](index, j) -> Frame of block b; each list = the previous block's last frame + the new ones.

    The semantic stage on oracle geometry (the frames' true poses and rendered depth), block by block."""
    from scenevggt.semantics.config import SemanticsConfig
    from scenevggt.semantics.stage import SemanticStage
    from scenevggt.testing.oracle_geometry import oracle_block

    stage = SemanticStage(SemanticsConfig(segmenter="recorded"), seed=0)
    results, carried, idx = [], [], 0
    for b, make in enumerate(blocks):
        frames = [make(idx + j, j) for j in range(frames_per_block)]
        idx += frames_per_block
        results.append(stage.process(oracle_block(b, carried + frames, len(carried))))
        carried = frames[-1:]
    return results
