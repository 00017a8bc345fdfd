"""Ray-cast one frame with Open3D (CPU, headless): colour, z-depth in metres, instance ids.

Rays go through pixel centres (OpenCV convention: pixel (u, v) looks along K^-1 [u, v, 1]; Open3D's own
`create_rays_pinhole` uses pixel edges, so we build the rays ourselves); the ray direction keeps z = 1 in
the camera frame, so Open3D's hit parameter `t_hit` is the z-depth along the optical axis, not the ray
length. Colour is a texture lookup at the hit point in the hit object's own frame (so a moved object
keeps its pattern), by triplanar mapping on the hit triangle's dominant normal axis, shaded with
Lambert's law under a fixed directional light plus ambient. Everything per triangle (normal, axis,
shade, material, instance) is tabulated once per arrangement, so a frame costs one cast and a few
gathers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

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
    """An Open3D scene for one arrangement, with per-triangle lookup tables (last row = a miss)."""

    scene: o3d.t.geometry.RaycastingScene
    first_triangle: np.ndarray  # geometry id -> index of its first triangle in the tables
    instance: np.ndarray  # uint16
    shade: np.ndarray  # float32 Lambert factor
    u_index: np.ndarray  # int64: which world axis is the texture's u (0..2)
    v_index: np.ndarray
    u_origin: np.ndarray  # float32: object origin along that axis (texture frame)
    v_origin: np.ndarray
    u_shift: np.ndarray  # float32 texels
    material: np.ndarray  # int64
    scale: np.ndarray  # float32 texels per metre


def build_cast_scene(world: World, placements: dict[int, tuple[float, float, float]],
                     atlas: TextureAtlas) -> _CastScene:
    scene = o3d.t.geometry.RaycastingScene()
    first, normals, instance, material, origin = [], [], [], [], []
    count = 0
    placed = [(world.structure, (0.0, 0.0, 0.0))] + [(world.objects[i], placements[i]) for i in sorted(placements)]
    for obj, anchor in placed:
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
    n = np.concatenate(normals + [np.zeros((1, 3))])
    axis = np.argmax(np.abs(n), axis=1)
    o = np.concatenate(origin + [np.zeros((1, 3), dtype=np.float32)])
    mat = np.concatenate(material + [np.zeros(1, dtype=np.int64)]).astype(np.int64)
    ui, vi = _AXIS_U[axis], _AXIS_V[axis]
    rows = np.arange(len(axis))
    return _CastScene(
        scene, np.array(first + [count], dtype=np.int64),
        np.concatenate(instance + [np.zeros(1)]).astype(np.uint16),
        (AMBIENT + DIFFUSE * np.clip(n @ LIGHT_DIR, 0.0, None)).astype(np.float32),
        ui, vi, o[rows, ui].astype(np.float32), o[rows, vi].astype(np.float32),
        _AXIS_SHIFT[axis].astype(np.float32), mat, (1.0 / atlas.texel_m[mat]).astype(np.float32))


def pixel_rays(intr: CameraIntrinsics) -> np.ndarray:
    """Camera-frame ray directions (H*W, 3) float32 with z = 1."""
    u, v = np.meshgrid(np.arange(intr.width, dtype=np.float64), np.arange(intr.height, dtype=np.float64))
    d = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], axis=-1)
    return d.reshape(-1, 3).astype(np.float32)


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
            self._rays[intr] = (pixel_rays(intr), np.empty((intr.height * intr.width, 6), dtype=np.float32))
        cam_dirs, rays = self._rays[intr]
        cam = self._scene(key, placements)
        R = T_world_camera[:3, :3].astype(np.float32)
        # d_world = R d_cam with d_cam = (x, y, 1); broadcasting, not BLAS (tiny inner size, thread contention)
        rays[:, 3:] = cam_dirs[:, 0:1] * R[:, 0] + cam_dirs[:, 1:2] * R[:, 1] + R[:, 2]
        rays[:, :3] = T_world_camera[:3, 3].astype(np.float32)
        hit = cam.scene.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
        t = hit["t_hit"].numpy()
        gid = hit["geometry_ids"].numpy()
        missed = ~np.isfinite(t)
        tri = cam.first_triangle[np.minimum(gid, len(cam.first_triangle) - 1)] + hit["primitive_ids"].numpy()
        tri[missed] = len(cam.instance) - 1
        return cam, rays, t, tri, missed

    def depth(self, key, placements, T_world_camera: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
        _, _, t, _, missed = self._cast(key, placements, T_world_camera, intr)
        depth = t.astype(np.float32).reshape(intr.height, intr.width)
        depth[missed.reshape(depth.shape)] = np.nan
        return depth

    def render(self, key, placements, T_world_camera: np.ndarray, intr: CameraIntrinsics) -> RenderResult:
        cam, rays, t, tri, missed = self._cast(key, placements, T_world_camera, intr)
        t = np.where(missed, np.float32(0), t)
        n = len(t)
        flat = rays.reshape(-1)
        rows = np.arange(n, dtype=np.int64) * 6
        ui, vi = cam.u_index[tri], cam.v_index[tri]
        u = flat[rows + ui] + t * flat[rows + 3 + ui] - cam.u_origin[tri]
        v = flat[rows + vi] + t * flat[rows + 3 + vi] - cam.v_origin[tri]
        scale = cam.scale[tri]
        shape = (intr.height, intr.width)
        colour = self.atlas.lookup_texels(cam.material[tri].reshape(shape), (u * scale + cam.u_shift[tri]).reshape(shape),
                                          (v * scale).reshape(shape))
        shade = cam.shade[tri].reshape(shape + (1,))
        rgb = np.clip(colour * shade + 0.5, 0, 255).astype(np.uint8)
        rgb[missed.reshape(shape)] = 0
        depth = t.reshape(shape).astype(np.float32, copy=True)
        depth[missed.reshape(shape)] = np.nan
        return RenderResult(rgb, depth, cam.instance[tri].reshape(shape))
