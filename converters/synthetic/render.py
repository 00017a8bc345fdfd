"""Ray-cast one frame with Open3D (CPU, headless): colour, z-depth in metres, instance ids.

Rays go through pixel centres (OpenCV convention: pixel (u, v) looks along K^-1 [u, v, 1]; Open3D's own
`create_rays_pinhole` uses pixel edges, so we build the rays ourselves); the ray direction keeps z = 1 in
the camera frame, so Open3D's hit parameter `t_hit` is the z-depth along the optical axis, not the ray
length. Colour is a texture lookup at the hit point in the hit object's own frame (so a moved object
keeps its pattern), by triplanar mapping on the hit triangle's dominant normal axis, shaded with
Lambert's law under a fixed directional light plus ambient. Everything per triangle (normal, axis,
shade, material, instance) is tabulated once per arrangement, so a frame costs one cast and a few
gathers.

Rolling shutter (`render_rows`): each image row may have its own camera pose (the pose at the instant
that row was exposed); rays are still cast in one batch, and texturing uses each ray's own origin.
`depth_with_reflectance` also returns each pixel's surface reflectance (the material's mean texture
luminance in [0, 1] times its Lambert shade), which the Kinect model uses for dark-surface dropouts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from data_schemas import camera
from data_schemas.records import CameraIntrinsics

from .scene import World
from .textures import TILE, TextureAtlas

LIGHT_DIR = np.array([-0.35, 0.25, 0.90]) / np.linalg.norm([-0.35, 0.25, 0.90])  # towards the light
AMBIENT = 0.42
DIFFUSE = 0.62
_AXIS_U = np.array([1, 0, 0])  # in-plane coordinates for a normal along x, y, z
_AXIS_V = np.array([2, 2, 1])
_AXIS_SHIFT = np.array([0.0, 0.37, 0.71]) * TILE  # texels, so the three planes of a box do not repeat each other


@dataclass
class RenderResult:
    rgb: np.ndarray  # uint8 HxWx3
    depth: np.ndarray  # float32 HxW metres (z), NaN where nothing was hit
    instance_ids: np.ndarray  # uint16 HxW, 0 = structure / nothing


@dataclass
class _CastScene:
    """An Open3D scene of the objects of one arrangement, with per-triangle lookup tables (object triangles,
    then the room's six faces, then a row for a ray that leaves the room, which cannot happen inside it)."""

    scene: o3d.t.geometry.RaycastingScene
    first_triangle: np.ndarray  # geometry id -> index of its first triangle in the tables
    room_first: int  # table row of the room's first face
    room_lo: np.ndarray
    room_hi: np.ndarray
    instance: np.ndarray  # uint16
    shade: np.ndarray  # float32 Lambert factor
    u_index: np.ndarray  # int64: which world axis is the texture's u (0..2)
    v_index: np.ndarray
    u_origin: np.ndarray  # float32: object origin along that axis (texture frame)
    v_origin: np.ndarray
    u_shift: np.ndarray  # float32 texels
    material: np.ndarray  # int64
    atlas_row: np.ndarray  # float32: first texel row of the material's tile in the atlas (+1 border)
    scale: np.ndarray  # float32 texels per metre
    reflectance: np.ndarray  # float32: material mean luminance (0..1) times shade, per table row


def material_albedo(atlas: TextureAtlas) -> np.ndarray:
    """Mean luminance (0..1, Rec. 601 weights) of each material's tile."""
    tiles = atlas.image.reshape(len(atlas.texel_m), TILE + 2, TILE + 2, 3).astype(np.float32)
    return (tiles @ np.array([0.299, 0.587, 0.114], dtype=np.float32)).mean(axis=(1, 2)) / 255


def build_cast_scene(world: World, placements: dict[int, tuple[float, float, float]],
                     atlas: TextureAtlas) -> _CastScene:
    scene = o3d.t.geometry.RaycastingScene()
    first, normals, instance, material, origin = [], [], [], [], []
    count = 0
    for obj, anchor in [(world.objects[i], placements[i]) for i in sorted(placements)]:
        for part in obj.parts:
            v = (part.vertices + np.asarray(anchor, dtype=np.float32)).astype(np.float32)
            gid = scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(part.triangles.astype(np.uint32)))
            assert gid == len(first), "Open3D assigns geometry ids in insertion order"
            tri = v[part.triangles]
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            normals.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12))
            m = len(part.triangles)
            first.append(count)
            count += m
            instance.append(np.full(m, obj.object_id))
            material.append(np.full(m, part.material))
            origin.append(np.tile(np.asarray(anchor, dtype=np.float32), (m, 1)))
    room_first = count  # then the room's 6 faces (inward normals), then one row for a miss
    n = np.concatenate(normals + [np.repeat(np.eye(3), 2, axis=0) * np.tile([1.0, -1.0], 3)[:, None], np.zeros((1, 3))])
    axis = np.argmax(np.abs(n), axis=1)
    o = np.concatenate(origin + [np.zeros((7, 3), dtype=np.float32)])
    mat = np.concatenate(material + [np.array(world.room.face_materials + (0,))]).astype(np.int64)
    instance.append(np.zeros(7))
    ui, vi = _AXIS_U[axis], _AXIS_V[axis]
    rows = np.arange(len(axis))
    shade = (AMBIENT + DIFFUSE * np.clip(n @ LIGHT_DIR, 0.0, None)).astype(np.float32)
    return _CastScene(
        scene, np.array(first + [count], dtype=np.int64), room_first, np.array(world.room.lo, dtype=np.float32),
        np.array(world.room.hi, dtype=np.float32), np.concatenate(instance).astype(np.uint16),
        shade, ui, vi, o[rows, ui].astype(np.float32), o[rows, vi].astype(np.float32),
        _AXIS_SHIFT[axis].astype(np.float32), mat, (mat * (TILE + 2) + 1).astype(np.float32),
        (1.0 / atlas.texel_m[mat]).astype(np.float32), (material_albedo(atlas)[mat] * shade).astype(np.float32))


def _room_hits(origin: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exit parameter and face (2 * axis + 1 for the high side) of rays from one origin inside an axis-aligned box."""
    with np.errstate(divide="ignore", invalid="ignore"):
        per_axis = [np.where(d > 0, hi[j] - origin[j], lo[j] - origin[j]) / d for j, d in enumerate(dirs)]
    t01 = np.minimum(per_axis[0], per_axis[1])
    t = np.minimum(t01, per_axis[2])
    axis = np.where(per_axis[2] <= t01, 2, np.where(per_axis[1] <= per_axis[0], 1, 0))
    high = np.take_along_axis(dirs, axis[None], axis=0)[0] > 0
    return t.astype(np.float32), 2 * axis + high


class Renderer:
    """Keeps one Open3D scene per arrangement and the ray grid per image size."""

    def __init__(self, world: World, atlas: TextureAtlas, threads: int = 0) -> None:
        self.world, self.atlas, self.threads = world, atlas, threads
        self._scenes: dict[object, _CastScene] = {}
        self._rays: dict[CameraIntrinsics, tuple[np.ndarray, np.ndarray]] = {}

    def _scene(self, key, placements) -> _CastScene:
        if key not in self._scenes:
            self._scenes[key] = build_cast_scene(self.world, placements, self.atlas)
        return self._scenes[key]

    def _cast(self, key, placements, T_world_camera: np.ndarray, intr: CameraIntrinsics):
        if intr not in self._rays:
            d = camera.pixel_rays(intr).astype(np.float32)
            self._rays[intr] = (np.ascontiguousarray(d[:, 0]), np.ascontiguousarray(d[:, 1]),
                                np.empty((len(d), 6), dtype=np.float32), np.empty((3, len(d)), dtype=np.float32))
        x, y, rays, world_dirs = self._rays[intr]
        cam = self._scene(key, placements)
        R = T_world_camera[:3, :3].astype(np.float32)
        # d_world = R (x, y, 1): per component, in place (BLAS on a 3-wide product is slow under contention)
        for j, buf in enumerate(world_dirs):
            np.multiply(x, R[j, 0], out=buf)
            buf += y * R[j, 1]
            buf += R[j, 2]
            rays[:, 3 + j] = buf
        rays[:, :3] = T_world_camera[:3, 3].astype(np.float32)
        hit = cam.scene.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
        t = hit["t_hit"].numpy()
        gid = hit["geometry_ids"].numpy()
        missed = ~np.isfinite(t)
        tri = cam.first_triangle[np.minimum(gid, len(cam.first_triangle) - 1)] + hit["primitive_ids"].numpy()
        if missed.any():  # no object on the ray: it meets the room's inside
            t_room, face = _room_hits(T_world_camera[:3, 3].astype(np.float32), world_dirs, cam.room_lo, cam.room_hi)
            t = np.where(missed, t_room, t)
            tri = np.where(missed, cam.room_first + face, tri)
            missed = ~(t > 0) | ~np.isfinite(t)
            tri[missed] = len(cam.instance) - 1
        return cam, world_dirs, t, tri, missed

    def _cast_rows(self, key, placements, R_rows: np.ndarray, o_rows: np.ndarray, intr: CameraIntrinsics):
        """As `_cast`, with a rotation (H, 3, 3) and an origin (H, 3) per image row (rolling shutter)."""
        h, w = intr.height, intr.width
        if intr not in self._rays:
            self._cast(key, placements, np.eye(4), intr)  # builds the ray grid for this size
        x, y = (a.reshape(h, w) for a in self._rays[intr][:2])
        cam = self._scene(key, placements)
        R = R_rows.astype(np.float32)
        world_dirs = np.stack([x * R[:, j, 0, None] + y * R[:, j, 1, None] + R[:, j, 2, None] for j in range(3)])
        world_dirs = world_dirs.reshape(3, -1)
        origins = np.repeat(o_rows.astype(np.float32), w, axis=0)  # (H*W, 3)
        rays = np.ascontiguousarray(np.concatenate([origins, world_dirs.T], axis=1))
        hit = cam.scene.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
        t = hit["t_hit"].numpy()
        gid = hit["geometry_ids"].numpy()
        missed = ~np.isfinite(t)
        tri = cam.first_triangle[np.minimum(gid, len(cam.first_triangle) - 1)] + hit["primitive_ids"].numpy()
        if missed.any():
            t_room, face = _room_hits(origins.T, world_dirs, cam.room_lo, cam.room_hi)
            t = np.where(missed, t_room, t)
            tri = np.where(missed, cam.room_first + face, tri)
            missed = ~(t > 0) | ~np.isfinite(t)
            tri[missed] = len(cam.instance) - 1
        return cam, world_dirs, origins, t, tri, missed

    def render_rows(self, key, placements, R_rows: np.ndarray, o_rows: np.ndarray,
                    intr: CameraIntrinsics) -> RenderResult:
        """Colour, z-depth (in each row's own camera) and instance ids with a pose per row."""
        cam, (dx, dy, dz), origins, t, tri, missed = self._cast_rows(key, placements, R_rows, o_rows, intr)
        t = np.where(missed, np.float32(0), t)
        shape = (intr.height, intr.width)
        u_is_y, v_is_y = cam.u_index[tri] == 1, cam.v_index[tri] == 1  # u is x or y, v is y or z (_AXIS_U/_V)
        pu = np.where(u_is_y, dy, dx)
        pu *= t
        pu += np.where(u_is_y, origins[:, 1], origins[:, 0])
        pv = np.where(v_is_y, dy, dz)
        pv *= t
        pv += np.where(v_is_y, origins[:, 1], origins[:, 2])
        scale = cam.scale[tri]
        u = (pu - cam.u_origin[tri]) * scale + cam.u_shift[tri]
        v = (pv - cam.v_origin[tri]) * scale
        colour = self.atlas.lookup_rows(cam.atlas_row[tri].reshape(shape), u.reshape(shape).astype(np.float32),
                                        v.reshape(shape).astype(np.float32))
        rgb = np.clip(colour * cam.shade[tri].reshape(shape + (1,)) + 0.5, 0, 255).astype(np.uint8)
        rgb[missed.reshape(shape)] = 0
        depth = t.reshape(shape).astype(np.float32, copy=True)
        depth[missed.reshape(shape)] = np.nan
        return RenderResult(rgb, depth, cam.instance[tri].reshape(shape))

    def depth_with_reflectance(self, key, placements, T_world_camera: np.ndarray,
                               intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
        """z-depth (NaN = no hit) and the hit surface's reflectance (0..1), both HxW float32."""
        cam, _, t, tri, missed = self._cast(key, placements, T_world_camera, intr)
        shape = (intr.height, intr.width)
        depth = t.astype(np.float32).reshape(shape)
        depth[missed.reshape(shape)] = np.nan
        return depth, cam.reflectance[tri].reshape(shape)

    def depth(self, key, placements, T_world_camera: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
        _, _, t, _, missed = self._cast(key, placements, T_world_camera, intr)
        depth = t.astype(np.float32).reshape(intr.height, intr.width)
        depth[missed.reshape(depth.shape)] = np.nan
        return depth

    def render(self, key, placements, T_world_camera: np.ndarray, intr: CameraIntrinsics) -> RenderResult:
        cam, (dx, dy, dz), t, tri, missed = self._cast(key, placements, T_world_camera, intr)
        t = np.where(missed, np.float32(0), t)
        shape = (intr.height, intr.width)
        # texel coordinates: (origin + t d)[axis] - object origin, times texels per metre, + shift; the
        # per-triangle constants are folded into small tables first
        origin = T_world_camera[:3, 3].astype(np.float32)
        cu = (origin[cam.u_index] - cam.u_origin) * cam.scale + cam.u_shift
        cv = (origin[cam.v_index] - cam.v_origin) * cam.scale
        ts = t * cam.scale[tri]
        u_is_y, v_is_y = cam.u_index[tri] == 1, cam.v_index[tri] == 1
        u = np.where(u_is_y, dy, dx)
        u *= ts
        u += cu[tri]
        v = np.where(v_is_y, dy, dz)
        v *= ts
        v += cv[tri]
        colour = self.atlas.lookup_rows(cam.atlas_row[tri].reshape(shape), u.reshape(shape), v.reshape(shape))
        shade = cam.shade[tri].reshape(shape + (1,))
        rgb = np.clip(colour * shade + 0.5, 0, 255).astype(np.uint8)
        rgb[missed.reshape(shape)] = 0
        depth = t.reshape(shape).astype(np.float32, copy=True)
        depth[missed.reshape(shape)] = np.nan
        return RenderResult(rgb, depth, cam.instance[tri].reshape(shape))
