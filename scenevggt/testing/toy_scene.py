"""A tiny ray-cast RGB-D room for geometry tests and benchmarks.

Why here and not the synthetic converter: geometry tests need frames in memory in milliseconds, with
exact ground truth, without writing an MCAP. The room is a box with a few crates, textured by a
hashed lattice of colour cells (many corners for ORB, gradients for photometric odometry).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterator

import numpy as np
import numpy.typing as npt

from data_schemas.records import CameraIntrinsics, Frame

if TYPE_CHECKING:
    import open3d as o3d

FPS = 30
EPOCH_NS = 1_000_000_000_000_000_000


def _box_mesh(lo: np.ndarray, hi: np.ndarray) -> o3d.geometry.TriangleMesh:
    import open3d as o3d

    box = o3d.geometry.TriangleMesh.create_box(*(hi - lo))
    box.translate(lo)
    return box


class ToyRoom:
    """A 5 x 4 x 2.6 m room with crates; `render(T_world_camera)` gives rgb, metric depth."""

    def __init__(self, intrinsics: CameraIntrinsics, seed: int = 0, cell: float = 0.07) -> None:
        import open3d as o3d

        self.intrinsics = intrinsics
        self.cell = cell
        rng = np.random.default_rng(seed)
        self.palette = rng.integers(20, 236, size=(4096, 3), dtype=np.int64).astype(np.uint8)
        room = _box_mesh(np.array([-2.513, -1.317, -2.011]), np.array([2.487, 1.283, 1.989]))
        room.triangles = o3d.utility.Vector3iVector(np.asarray(room.triangles)[:, ::-1])  # face inward
        crates = [((-1.2, 0.5, 0.7), (-0.6, 1.283, 1.3)), ((0.8, 0.7, 0.9), (1.5, 1.283, 1.5)),
                  ((-0.3, 0.9, 1.2), (0.3, 1.283, 1.8)), ((1.6, -0.2, -1.0), (2.2, 1.283, -0.4))]
        meshes = [room] + [_box_mesh(np.array(lo), np.array(hi)) for lo, hi in crates]
        self.scene = o3d.t.geometry.RaycastingScene()
        for mesh in meshes:
            self.scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))

    def render(self, T_world_camera: np.ndarray,
               size: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """rgb uint8 HxWx3 and depth float32 HxW (metres along the optical axis) for one camera pose."""
        import open3d as o3d
        import open3d.core as o3c

        K = self.intrinsics if size is None else self.intrinsics.scaled(*size)
        extrinsic = np.linalg.inv(T_world_camera)
        rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            o3c.Tensor(K.K, o3c.float64), o3c.Tensor(extrinsic, o3c.float64), K.width, K.height)
        hit = self.scene.cast_rays(rays)
        r = rays.numpy()
        t = hit["t_hit"].numpy()
        points = r[..., :3] + r[..., 3:] * t[..., None]
        cam = (points - T_world_camera[:3, 3]) @ T_world_camera[:3, :3]
        depth = cam[..., 2].astype(np.float32)
        depth[~np.isfinite(t)] = np.nan
        cells = np.floor(points / self.cell).astype(np.int64)
        coarse = np.floor(points / (self.cell * 4.3)).astype(np.int64)
        key = (cells[..., 0] * 73856093 ^ cells[..., 1] * 19349663 ^ cells[..., 2] * 83492791) % 4096
        key2 = (coarse[..., 0] * 19349663 ^ coarse[..., 1] * 83492791 ^ coarse[..., 2] * 73856093) % 4096
        rgb = ((self.palette[key].astype(np.uint16) + self.palette[key2]) // 2).astype(np.uint8)
        return rgb, depth


def look_at(eye: np.ndarray, target: np.ndarray, up: npt.ArrayLike = (0.0, -1.0, 0.0)) -> np.ndarray:
    """Camera-to-world pose (OpenCV axes: z forward, y down) looking from eye at target."""
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(np.asarray(up, float), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def yawed_view(yaw_deg: float, shift_m: float = 0.0, eye_z: float = -1.0) -> np.ndarray:
    """A camera at (shift_m, 0, eye_z) looking into the room, turned yaw_deg about its own vertical axis: the
    test views of the tracker and its pose graph (a turn of known size, a sideways step of known length)."""
    T = look_at(np.array([0.0, 0.0, eye_z]), np.array([0.0, 0.3, 1.5]))
    a = np.radians(yaw_deg)
    R = np.eye(4)
    R[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T = T @ R
    T[:3, 3] += [shift_m, 0.0, 0.0]
    return T


def handheld_path(num_frames: int, fps: int = FPS, seed: int = 0, loops: float = 1.0) -> np.ndarray:
    """A walking-speed loop with hand shake: [N, 4, 4] camera-to-world poses; revisits itself after `loops`."""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, size=6)
    period = 20.0 / loops  # seconds for one loop
    poses = []
    for i in range(num_frames):
        s = 2 * np.pi * i / (fps * period)
        t = i / fps
        eye = np.array([1.0 * np.sin(s), -0.2 + 0.05 * np.sin(2 * s), 0.6 * np.cos(s) - 0.3])
        eye += 0.004 * np.array([np.sin(7.1 * t + phase[0]), np.sin(8.3 * t + phase[1]), np.sin(6.7 * t + phase[2])])
        yaw = s + 0.3 * np.sin(0.5 * s)
        target = eye + np.array([np.sin(yaw), 0.4 + 0.05 * np.sin(3.1 * t + phase[3]), np.cos(yaw)])
        poses.append(look_at(eye, target))
    return np.stack(poses)


def toy_frames(num_frames: int, width: int = 320, height: int = 240, seed: int = 0, loops: float = 1.0,
               depth_noise: float = 0.0, depth_size: tuple[int, int] | None = None) -> Iterator[Frame]:
    """Yield `Frame`s of the toy room along the hand-held path, with ground truth poses.

    depth_noise: relative sigma (sigma = noise * z). depth_size: render depth at another size (phone LiDAR).
    """
    K = CameraIntrinsics(width, height, 0.85 * width, 0.85 * width, (width - 1) / 2, (height - 1) / 2)
    room = ToyRoom(K, seed=seed)
    rng = np.random.default_rng(seed + 1)
    for i, T in enumerate(handheld_path(num_frames, seed=seed, loops=loops)):
        rgb, depth = room.render(T)
        depth_K = K
        if depth_size is not None:
            _, depth = room.render(T, size=depth_size)
            depth_K = K.scaled(*depth_size)
        if depth_noise > 0:
            depth = depth * (1 + depth_noise * rng.standard_normal(depth.shape)).astype(np.float32)
        ts = EPOCH_NS + i * 1_000_000_000 // FPS
        yield Frame(index=i, timestamp_ns=ts, rgb=rgb, intrinsics=K, depth=depth.astype(np.float32),
                    depth_intrinsics=depth_K, depth_timestamp_ns=ts, gt_T_world_camera=T)
