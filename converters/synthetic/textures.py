"""Procedural, seeded, tileable colour textures, packed in one atlas so a frame is textured by one cv2.remap.

Feature trackers (ORB, optical flow, RGB-D odometry) need corners and contrast everywhere, so every
material is a base colour covered with random high-contrast rectangles, discs and strokes; a mild blur
keeps them from aliasing into noise at a distance. Tiles wrap seamlessly (shapes are drawn at their
periodic copies too), and each tile is padded by one texel of wrap so bilinear lookups never bleed
into a neighbouring material.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

TILE = 512  # texels per tile side


@dataclass(frozen=True)
class Material:
    name: str
    texel_m: float  # metres per texel: sets the size of the pattern in the world
    base: tuple[int, int, int]  # RGB
    accents: tuple[tuple[int, int, int], ...]
    shapes: int  # how many random shapes
    size_px: tuple[int, int]  # shape size range in texels
    checker_px: int = 0  # >0: a checkerboard of this period under the shapes


MATERIALS: tuple[Material, ...] = (
    Material("floor", 0.01, (150, 132, 110), ((60, 50, 40), (225, 215, 195), (120, 40, 30), (40, 70, 110)), 260,
             (4, 26), checker_px=30),
    Material("wall", 0.01, (205, 200, 185), ((40, 40, 40), (170, 40, 40), (40, 110, 160), (230, 190, 60),
                                              (60, 130, 70), (250, 250, 250)), 320, (6, 60)),
    Material("ceiling", 0.01, (225, 225, 220), ((90, 90, 95), (160, 160, 170)), 220, (3, 14)),
    Material("chair_seat", 0.004, (35, 75, 150), ((230, 230, 240), (15, 25, 60), (240, 180, 40)), 420, (4, 22)),
    Material("chair_frame", 0.004, (70, 70, 75), ((200, 200, 205), (20, 20, 20)), 300, (3, 16)),
    Material("table", 0.004, (150, 100, 55), ((90, 55, 25), (210, 170, 120), (40, 25, 10)), 420, (4, 30)),
    Material("laptop", 0.002, (180, 182, 188), ((20, 20, 25), (240, 240, 245), (60, 120, 200)), 380, (4, 20)),
    Material("shirt_a", 0.004, (190, 40, 50), ((250, 240, 230), (40, 20, 20), (250, 200, 60)), 420, (4, 22)),
    Material("shirt_b", 0.004, (50, 140, 80), ((240, 250, 240), (10, 40, 20), (200, 60, 160)), 420, (4, 22)),
    Material("trousers", 0.004, (40, 45, 70), ((140, 150, 190), (10, 10, 20)), 380, (3, 16)),
    Material("skin", 0.003, (215, 170, 135), ((170, 120, 90), (240, 205, 180), (80, 50, 40)), 240, (3, 12)),
    Material("shoes", 0.004, (30, 25, 25), ((120, 110, 100), (230, 230, 230)), 200, (3, 12)),
    Material("backpack", 0.003, (230, 140, 20), ((30, 30, 30), (250, 240, 200), (120, 40, 20)), 420, (4, 24)),
    Material("handbag", 0.003, (120, 40, 110), ((240, 210, 90), (30, 10, 30), (250, 250, 250)), 420, (4, 22)),
)
MATERIAL_INDEX = {m.name: i for i, m in enumerate(MATERIALS)}


def _draw_periodic(img: np.ndarray, draw) -> None:
    """Call `draw(dx, dy)` at the nine periodic copies so the tile wraps without seams."""
    for dy in (-TILE, 0, TILE):
        for dx in (-TILE, 0, TILE):
            draw(dx, dy)


def make_tile(material: Material, rng: np.random.Generator) -> np.ndarray:
    img = np.empty((TILE, TILE, 3), dtype=np.uint8)
    img[:] = material.base
    if material.checker_px:
        yy, xx = np.mgrid[0:TILE, 0:TILE]
        dark = ((xx // material.checker_px + yy // material.checker_px) % 2).astype(bool)
        img[dark] = (np.array(material.base) * 0.55).astype(np.uint8)
    palette = np.array(material.accents + (material.base,), dtype=np.int32)
    lo, hi = material.size_px
    for _ in range(material.shapes):
        colour = tuple(int(c) for c in np.clip(palette[rng.integers(len(palette))] + rng.integers(-25, 26, 3), 0, 255))
        kind = rng.integers(4)
        x, y = (int(v) for v in rng.integers(0, TILE, 2))
        a, b = (int(v) for v in rng.integers(lo, hi + 1, 2))
        if kind == 0:
            _draw_periodic(img, lambda dx, dy: cv2.rectangle(img, (x + dx, y + dy), (x + dx + a, y + dy + b), colour, -1))
        elif kind == 1:
            _draw_periodic(img, lambda dx, dy: cv2.circle(img, (x + dx, y + dy), max(2, a // 2), colour, -1))
        elif kind == 2:
            t = max(1, b // 6)
            _draw_periodic(img, lambda dx, dy: cv2.line(img, (x + dx, y + dy), (x + dx + a, y + dy + b), colour, t))
        else:  # a framed box ("poster", "label"): nested contrast
            inner = tuple(255 - c for c in colour)
            _draw_periodic(img, lambda dx, dy: (cv2.rectangle(img, (x + dx, y + dy), (x + dx + a, y + dy + b), colour, -1),
                                                cv2.rectangle(img, (x + dx + a // 4, y + dy + b // 4),
                                                              (x + dx + 3 * a // 4, y + dy + 3 * b // 4), inner, -1)))
    padded = np.pad(img, ((4, 4), (4, 4), (0, 0)), mode="wrap")
    blurred = cv2.GaussianBlur(padded, (0, 0), 0.8)
    return blurred[4:-4, 4:-4]


@dataclass(frozen=True)
class TextureAtlas:
    """All tiles stacked vertically, each with a 1-texel wrap border; `texel_m[m]` per material."""

    image: np.ndarray  # (n * (TILE + 2), TILE + 2, 3) uint8, RGB
    texel_m: np.ndarray  # (n,) float32

    def lookup_rows(self, row0: np.ndarray, tu: np.ndarray, tv: np.ndarray) -> np.ndarray:
        """Like `lookup_texels`, with each pixel's tile given as its first atlas row (float32, border included)."""
        x = np.remainder(tu, np.float32(TILE), dtype=np.float32)
        x += np.float32(1)
        y = np.remainder(tv, np.float32(TILE), dtype=np.float32)
        y += row0
        return cv2.remap(self.image, x, y, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
                         ).astype(np.float32)

    def lookup_texels(self, material: np.ndarray, tu: np.ndarray, tv: np.ndarray) -> np.ndarray:
        """Bilinear colour (float32 RGB, HxWx3) at texel coordinates (any real values: tiles wrap)."""
        x = np.mod(tu, TILE).astype(np.float32) + np.float32(1)
        y = (np.mod(tv, TILE) + (material * (TILE + 2) + 1)).astype(np.float32)
        return cv2.remap(self.image, x, y, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
                         ).astype(np.float32)


@lru_cache(maxsize=4)  # read-only once built; tests and the benchmark build several scenes per seed
def build_atlas(seed: int) -> TextureAtlas:
    tiles = []
    for i, material in enumerate(MATERIALS):
        rng = np.random.default_rng([seed, 1000 + i])
        tile = make_tile(material, rng)
        tiles.append(np.pad(tile, ((1, 1), (1, 1), (0, 0)), mode="wrap"))
    texel = np.array([m.texel_m for m in MATERIALS], dtype=np.float32)
    image = np.ascontiguousarray(np.concatenate(tiles, axis=0))
    image.setflags(write=False)
    texel.setflags(write=False)
    return TextureAtlas(image, texel)
