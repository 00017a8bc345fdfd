"""The hand-held camera path: smooth story motion (script.py's phases) plus seeded hand tremor and gait.

Orientation is yaw about world z, pitch about the camera's right axis and roll about its optical axis,
built into OpenCV camera axes (x right, y down, z forward). The story motion is C1-smooth (cosine
ease-in/out); with the default 300 frames the turn peaks at about 51 deg/s, and tremor adds a few
deg/s, so RGB-D odometry at 30 Hz keeps tracking. Tremor and gait run in seconds, not in u, so a
longer recording does not shake slower.

With `hand_held=True` (the kinect sensor model) two things a real hand-held recording has are added:
- jitter: physiological hand tremor, JITTER_HZ (8-12 Hz) sinusoids of JITTER_ROT_DEG rotation and
  JITTER_TRANS_M translation per axis (seeded), on top of the slow tremor;
- a fast glance: while the camera looks at the table it swings GLANCE_DEG further left and back within
  GLANCE_S seconds (raised cosine), peaking at pi * GLANCE_DEG / GLANCE_S = 183 deg/s, centred at
  u = GLANCE_U (between the two scripted changes, with the chairs out of view either way).
Poses are defined at any real frame index (`T_world_camera(12.4)`), which the sensor model uses for
depth captured between frames, rolling-shutter rows and the exposure.
"""

from __future__ import annotations

import math

import numpy as np

CAMERA_HEIGHT_M = 1.5
TURN_DEG = 85.0
TURN_AWAY = (0.19, 0.45)
TURN_BACK = (0.59, 0.85)
PITCH_CHAIRS_DEG = -13.0
PITCH_TABLE_DEG = -22.0
TREMOR_ROT_DEG = 0.25
TREMOR_TRANS_M = 0.004
STEP_HZ = 1.8
BOB_M = 0.012
JITTER_HZ = (8.0, 12.0)
JITTER_ROT_DEG = 0.12
JITTER_TRANS_M = 0.0008
GLANCE_DEG = 35.0
GLANCE_S = 0.6
GLANCE_U = 0.515


def _ease(u: float, start: float, end: float) -> float:
    """0 before start, 1 after end, cosine ease between."""
    if u <= start:
        return 0.0
    if u >= end:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (u - start) / (end - start))


def turned(u: float) -> float:
    """0 = looking at the chairs, 1 = looking at the table."""
    return _ease(u, *TURN_AWAY) - _ease(u, *TURN_BACK)


def rotation_from_angles(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """World-from-camera rotation (OpenCV camera axes, world z up); angles in radians."""
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    c, s = math.cos(roll), math.sin(roll)
    right, down = c * right + s * down, -s * right + c * down
    return np.stack([right, down, forward], axis=1)


class CameraPath:
    """`T_world_camera(index)` for a recording of `frames` frames at `fps`, tremor seeded by `seed`."""

    def __init__(self, frames: int, fps: int, seed: int, hand_held: bool = False) -> None:
        self.frames, self.fps, self.hand_held = frames, fps, hand_held
        rng = np.random.default_rng([seed, 7])
        # 6 channels (yaw, pitch, roll, x, y, z) x 3 sinusoids: frequency (Hz), phase, weight
        self.freq = rng.uniform(0.3, 1.6, (6, 3))
        self.phase = rng.uniform(0, 2 * math.pi, (6, 3))
        self.weight = rng.uniform(0.5, 1.0, (6, 3))
        self.weight /= self.weight.sum(axis=1, keepdims=True)
        self.gait_phase = float(rng.uniform(0, 2 * math.pi))
        jitter = np.random.default_rng([seed, 8])  # its own stream: the slow tremor stays as without it
        self.jitter_freq = jitter.uniform(*JITTER_HZ, (6, 3))
        self.jitter_phase = jitter.uniform(0, 2 * math.pi, (6, 3))
        self.glance_start_s = GLANCE_U * frames / fps - GLANCE_S / 2

    def _jitter(self, t: float) -> np.ndarray:
        return np.sin(2 * math.pi * self.jitter_freq * t + self.jitter_phase).sum(axis=1) / 3

    def glance(self, t: float) -> float:
        """Extra yaw (radians) of the fast glance at time t seconds (0 outside it)."""
        x = (t - self.glance_start_s) / GLANCE_S
        if not self.hand_held or not 0 < x < 1:
            return 0.0
        return math.radians(GLANCE_DEG) * (0.5 - 0.5 * math.cos(2 * math.pi * x))
    def _tremor(self, t: float) -> np.ndarray:
        return (self.weight * np.sin(2 * math.pi * self.freq * t + self.phase)).sum(axis=1)

    def T_world_camera(self, index: float) -> np.ndarray:
        """Camera-to-world at a (possibly fractional) frame index."""
        u = index / self.frames
        t = index / self.fps
        w = turned(u)
        tremor = self._tremor(t)
        rot = math.radians(TREMOR_ROT_DEG)
        yaw = math.radians(TURN_DEG) * w + rot * tremor[0]
        pitch = math.radians(PITCH_CHAIRS_DEG + (PITCH_TABLE_DEG - PITCH_CHAIRS_DEG) * w) + rot * tremor[1]
        roll = rot * tremor[2]
        shake = np.zeros(3)
        if self.hand_held:
            jitter = self._jitter(t)
            j = math.radians(JITTER_ROT_DEG)
            yaw, pitch, roll = yaw + j * jitter[0] + self.glance(t), pitch + j * jitter[1], roll + j * jitter[2]
            shake = JITTER_TRANS_M * jitter[3:]
        gait = 2 * math.pi * STEP_HZ * t + self.gait_phase
        position = np.array([
            -1.2 + 0.5 * u + TREMOR_TRANS_M * tremor[3],
            -0.15 + 0.25 * math.sin(math.pi * u) + TREMOR_TRANS_M * tremor[4] + 0.006 * math.sin(gait / 2),
            CAMERA_HEIGHT_M + BOB_M * math.sin(gait) + TREMOR_TRANS_M * tremor[5],
        ])
        T = np.eye(4)
        T[:3, :3] = rotation_from_angles(yaw, pitch, roll)
        T[:3, 3] = position + shake
        return T

    def angular_velocity(self, index: float) -> np.ndarray:
        """Camera-frame angular velocity (rad/s) at a frame index, by a central difference of 1 ms."""
        h = 0.001 * self.fps
        Ra, Rb = self.T_world_camera(index - h)[:3, :3], self.T_world_camera(index + h)[:3, :3]
        dR = Ra.T @ Rb
        w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2
        return w / 0.002
