"""When a Kinect-like sensor captures depth, relative to colour, and which colour frames get no depth.

Colour and depth run on two unsynchronised 30 Hz clocks. The depth frame that belongs to colour frame i
is captured DEPTH_OFFSET_MS later: the offset drifts slowly (a sinusoid of period DRIFT_PERIOD_S with
a seeded phase) plus OFFSET_JITTER_MS of per-frame jitter, clipped to DEPTH_OFFSET_MS = (2, 16) ms.
Real recordings show 0-20 ms; the top is kept below half a frame period (16.7 ms at 30 Hz) so the
nearest colour frame of every depth frame is its own and TUM-style association pairs them as made.
Stamps are whole microseconds (TUM's six decimals carry them exactly).

A colour frame gets no depth at all (a dropped depth frame, as the 29 of 723 in TUM fr1/rpy) with
probability COLOUR_ONLY_RATE = 4 %, drawn per frame; frame 0 always has depth, so a replay can start.
"""

from __future__ import annotations

import math

import numpy as np

DEPTH_OFFSET_MS = (2.0, 16.0)
DRIFT_PERIOD_S = 7.0
OFFSET_JITTER_MS = 1.0
COLOUR_ONLY_RATE = 0.04


class SensorTiming:
    """Depth offsets and colour-only frames of one recording (seeded, random access)."""

    def __init__(self, frames: int, fps: int, seed: int) -> None:
        rng = np.random.default_rng([seed, 21])
        lo, hi = DEPTH_OFFSET_MS
        t = np.arange(frames) / fps
        phase = rng.uniform(0, 2 * math.pi)
        drift = (lo + hi) / 2 + (hi - lo) / 2 * 0.85 * np.sin(2 * math.pi * t / DRIFT_PERIOD_S + phase)
        jitter = OFFSET_JITTER_MS * rng.uniform(-1, 1, frames)
        self.offset_us = np.rint(np.clip(drift + jitter, lo, hi) * 1000).astype(np.int64)
        self.colour_only = rng.random(frames) < COLOUR_ONLY_RATE
        self.colour_only[0] = False

    def depth_offset_ns(self, index: int) -> int:
        return int(self.offset_us[index]) * 1000

    def has_depth(self, index: int) -> bool:
        return not bool(self.colour_only[index])
