"""Open3D's multi-scale hybrid RGB-D odometry, on pyramids that each image builds once and that do not depend on
where its buffers happen to lie in memory.

`rgbd_odometry_multi_scale` rebuilds both images' pyramids (clipped depth, grey, an edge-preserving depth
pyramid, Gaussian image pyramid, vertex maps, Sobel gradients) at every call, while the tracker registers every
frame against the same keyframe, a new keyframe against its loop candidates and a weak frame twice. Worse, its
image pyramid (IPP's Gaussian) returns one of two results for the same input depending on the buffers'
alignment, so the same call twice in one process converged up to 0.4 mm apart, and a whole replay of the same
input twice differed by centimetres (tests/test_odometry_pyramid.py).

Here each `OdometryImage` keeps its levels (`pyramid`): the grey image is OpenCV's (the same floats as Open3D's),
the Sobel gradients Open3D's own kernel (the same bytes wherever the buffers lie), the Gaussian image pyramid
OpenCV's (Open3D's filter to a float rounding), and the edge-preserving depth reduction Open3D's kernel written
out (`pyrdown_depth`). The Gauss-Newton loop calls Open3D's one-iteration kernels
(`compute_odometry_result_hybrid`, `..._intensity`) with Open3D's schedule and early exit. So the finest level
is Open3D's to the bit, the coarser ones to a rounding, and the answer is the same every time. With `subpixel`
(the tracker's default) the hybrid method's levels are ours instead, sampled bilinearly (`subpixel_odometry`), on
the same pyramids.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .subpixel_odometry import refine_hybrid, source_points, target_maps

#: With `subpixel`, a level stops once a step moves its image by less than this many of its pixels. The finest
#: converges; a coarser one only has to bring the next level, twice as fine, within its reach: a quarter of a
#: pixel here is half a pixel there. Open3D's nearest-pixel kernel, which the coarse levels ran before, never
#: stopped early (its steps do not shrink below a fraction of a pixel): it ran 30 / 20 / 10 iterations at 40 / 80 /
#: 160 px on every registration, against 4.9 / 3.5 / 2.7 here. On the whole fr1/rpy, tracker alone: 66-68 s ->
#: 50 s (0.5 px: 53 s, more work left to the finest level); replayed with the defaults from six starting frames,
#: ATE SE3 16.3-23.9 mm (mean 20.3) -> 15.7-16.6 (16.2), the worst frame ~100 -> 59-67 mm. Stopping Open3D's own
#: coarse levels at a half-pixel step instead was as fast on the tracker's guesses, but from far-off starts it
#: stopped while still travelling: the first 90 fr1/rpy frames, registered from the identity, landed 11.3 mm
#: from the truth (median) against 3.7 consecutively and 57 against 12 three frames apart; this gives 3.7 and 7.6.
COARSE_TOLERANCE_PX = 0.25
FINEST_TOLERANCE_PX = 0.01

#: Open3D's 5-tap Gaussian of its depth pyramid (PyrDownDepth), by distance from the centre tap.
_DEPTH_TAPS = (0.375, 0.25, 0.0625)


def pyrdown_depth(depth: np.ndarray, depth_diff: float) -> np.ndarray:
    """Half-resolution depth, NaN invalid: at each even pixel the Gaussian-weighted mean of its 5x5 neighbours
    within `depth_diff` of it, so a depth edge does not blur across; NaN where the centre is. Open3D's
    `PyrDownDepth`, summed in its order (row by row) in float32."""
    import cv2

    rows, cols = depth.shape
    down_rows, down_cols = rows // 2, cols // 2
    padded = np.full((2 * down_rows + 4, 2 * down_cols + 4), np.nan, np.float32)  # outside: never near
    r, c = min(rows, 2 * down_rows + 2), min(cols, 2 * down_cols + 2)
    padded[2:2 + r, 2:2 + c] = depth[:r, :c]
    # The four polyphase parts (even/odd rows x even/odd columns), contiguous, so every tap is a plain slice.
    phases = [[np.ascontiguousarray(padded[py::2, px::2]) for px in range(2)] for py in range(2)]
    centre = phases[0][0][1:1 + down_rows, 1:1 + down_cols]
    v_sum = np.zeros((down_rows, down_cols), np.float32)
    w_sum = np.zeros((down_rows, down_cols), np.float32)
    limit = np.full((down_rows, down_cols), depth_diff, np.float32)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            oy, ox = (dy + 2) // 2, (dx + 2) // 2
            v = phases[(dy + 2) % 2][(dx + 2) % 2][oy:oy + down_rows, ox:ox + down_cols]
            near = cv2.compare(cv2.absdiff(v, centre), limit, cv2.CMP_LT)  # NaN: never
            w = float(np.float32(_DEPTH_TAPS[abs(dx)]) * np.float32(_DEPTH_TAPS[abs(dy)]))
            cv2.add(v_sum, cv2.multiply(v, w), dst=v_sum, mask=near)
            cv2.add(w_sum, w, dst=w_sum, mask=near)
    out = np.full((down_rows, down_cols), np.nan, np.float32)
    np.divide(v_sum, w_sum, out=out, where=w_sum != 0)
    return out


def pyrdown_image(image: np.ndarray) -> np.ndarray:
    """Half-resolution grey image: Open3D's `PyrDown` (5x5 Gaussian of sigma 1, replicated border, every
    second pixel), with OpenCV's Gaussian, which agrees to a float rounding; Open3D's own (IPP) returns
    different floats for the same input depending on where its buffers lie."""
    import cv2

    blurred = cv2.GaussianBlur(image, (5, 5), 1.0, borderType=cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(blurred[0:2 * (image.shape[0] // 2):2, 0:2 * (image.shape[1] // 2):2])


def sobel(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3x3 Sobel x and y derivatives with replicated borders: Open3D's own `FilterSobel` (IPP; the same bytes
    wherever the buffers lie, unlike its pyramid). NaN spreads to the neighbours, which the odometry skips."""
    import open3d as o3d
    import open3d.core as o3c

    dx, dy = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(image, np.float32)[..., None])).filter_sobel()
    return dx.as_tensor().numpy()[..., 0], dy.as_tensor().numpy()[..., 0]


def colour_float(rgb: np.ndarray) -> np.ndarray:
    """uint8 colour as the float32 [0, 1] image Open3D's odometry reads."""
    return np.ascontiguousarray(rgb, dtype=np.float32) / np.float32(255.0)


def _tensor(array: np.ndarray) -> Any:
    """A (rows, cols, channels) float32 Open3D tensor over the array's memory (kept alive by the level)."""
    import open3d.core as o3c

    array = np.ascontiguousarray(array, dtype=np.float32)
    return o3c.Tensor.from_numpy(array if array.ndim == 3 else array[..., None])


@dataclass
class _Level:
    depth: np.ndarray  # (rows, cols) float32 metres, NaN invalid (and beyond depth_max)
    intensity: np.ndarray  # (rows, cols) float32 grey in [0, 1]
    K: np.ndarray  # 3x3 at this level
    tensors: dict[str, Any] = field(default_factory=dict)  # Open3D views, made on first use (under the pyramid's lock)

    def tensor(self, name: str) -> Any:
        if name not in self.tensors:
            import open3d as o3d
            import open3d.core as o3c

            if name in ("depth", "intensity"):
                self.tensors[name] = _tensor(getattr(self, name))
            elif name == "vertex_map":  # as a source
                depth = o3d.t.geometry.Image(self.tensor("depth"))
                self.tensors[name] = depth.create_vertex_map(self.tensor("K"), float("nan")).as_tensor()
            elif name == "K":
                self.tensors[name] = o3c.Tensor(self.K, o3c.float64)
            elif name == "points":  # as the source of a bilinear level (`subpixel_odometry`)
                self.tensors[name] = source_points(self.depth, self.intensity, self.K)
            elif name == "maps":  # as its target
                self.tensors[name] = target_maps(self.depth, self.intensity)
            else:  # as a target: a gradient ("depth_dx", "intensity_dy", ...), made with its partner
                plane, _ = name.split("_")
                dx, dy = sobel(getattr(self, plane))
                self.tensors[f"{plane}_dx"], self.tensors[f"{plane}_dy"] = _tensor(dx), _tensor(dy)
        return self.tensors[name]


@dataclass
class Pyramid:
    """One image's levels, finest first, for one depth cut-off and outlier threshold; grown on demand.

    Loop registrations run side by side on threads against the same new keyframe, so growing the levels and
    making their tensors happen under a lock (`ready`)."""

    rgb: np.ndarray  # uint8 colour
    depth: np.ndarray  # metres, NaN (or 0) invalid
    K: np.ndarray
    depth_max: float
    depth_outlier_trunc: float
    levels: list[_Level] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def ready(self, i: int, names: tuple[str, ...]) -> _Level:
        """Level i with the named tensors made."""
        with self.lock:
            level = self._level(i)
            for name in names:
                level.tensor(name)
            return level

    def _level(self, i: int) -> _Level:
        while len(self.levels) <= i:
            if not self.levels:
                import cv2

                with np.errstate(invalid="ignore"):
                    depth = np.where((self.depth > 0) & (self.depth < self.depth_max), self.depth, np.nan)
                intensity = cv2.cvtColor(colour_float(self.rgb), cv2.COLOR_RGB2GRAY)  # Open3D's RGBToGray floats
                self.levels.append(_Level(depth.astype(np.float32), intensity, np.asarray(self.K, np.float64)))
            else:
                finer = self.levels[-1]
                K = finer.K / 2
                K[2, 2] = 1.0
                self.levels.append(_Level(pyrdown_depth(finer.depth, 2 * self.depth_outlier_trunc),
                                          pyrdown_image(finer.intensity), K))
        return self.levels[i]


def multi_scale(source: Pyramid, target: Pyramid, init_source_to_target: np.ndarray, criteria: list[Any],
                loss: Any, method: str = "hybrid", subpixel: bool = False) -> tuple[np.ndarray, float]:
    """Open3D's `rgbd_odometry_multi_scale` (depth scale 1, the source's intrinsics; `method` "hybrid" or
    "intensity") on the two pyramids: the source-to-target transformation and the fitness; `criteria` coarse to
    fine. `subpixel`: every hybrid level runs `refine_hybrid` instead, for up to its criterion's iterations, and
    stops once a step moves the image by less than `COARSE_TOLERANCE_PX` (`FINEST_TOLERANCE_PX` on the finest).
    Raises RuntimeError where Open3D does (a singular system)."""
    if subpixel and method == "hybrid":
        return _bilinear_multi_scale(source, target, init_source_to_target, criteria, loss)
    import open3d.core as o3c
    from open3d.t.pipelines import odometry

    n = len(criteria)
    T = o3c.Tensor(np.asarray(init_source_to_target, dtype=np.float64), o3c.float64)
    fitness, rmse = 1.0, 0.0  # Open3D's starting "previous" values
    for i, criterion in enumerate(criteria):
        gradients = ("intensity_dx", "intensity_dy") + (("depth_dx", "depth_dy") if method == "hybrid" else ())
        s = source.ready(n - 1 - i, ("depth", "intensity", "vertex_map", "K"))
        t = target.ready(n - 1 - i, ("depth", "intensity") + gradients)
        if method == "hybrid":
            kernel = odometry.compute_odometry_result_hybrid
            images: tuple[Any, ...] = (s.tensors["depth"], t.tensors["depth"], s.tensors["intensity"],
                                       t.tensors["intensity"], t.tensors["depth_dx"], t.tensors["depth_dy"])
            losses: tuple[float, ...] = (loss.depth_outlier_trunc, loss.depth_huber_delta, loss.intensity_huber_delta)
        elif method == "intensity":
            kernel = odometry.compute_odometry_result_intensity
            images = (s.tensors["depth"], t.tensors["depth"], s.tensors["intensity"], t.tensors["intensity"])
            losses = (loss.depth_outlier_trunc, loss.intensity_huber_delta)
        else:
            raise ValueError(f"odometry method {method!r}: this loop runs hybrid or intensity")
        args = images + (t.tensors["intensity_dx"], t.tensors["intensity_dy"], s.tensors["vertex_map"], s.tensors["K"])
        for _ in range(criterion.max_iteration):
            delta = kernel(*args, T, *losses)
            T = delta.transformation.matmul(T)
            if (_ratio(abs(fitness - delta.fitness), fitness) < criterion.relative_fitness
                    and _ratio(abs(rmse - delta.inlier_rmse), rmse) < criterion.relative_rmse):
                break
            rmse, fitness = delta.inlier_rmse, delta.fitness
    return T.numpy().astype(np.float64), float(fitness)


def _bilinear_multi_scale(source: Pyramid, target: Pyramid, init_source_to_target: np.ndarray, criteria: list[Any],
                          loss: Any) -> tuple[np.ndarray, float]:
    """`multi_scale`'s hybrid method with every level sampled bilinearly (`refine_hybrid`)."""
    n = len(criteria)
    T = np.asarray(init_source_to_target, dtype=np.float64)
    fitness = 1.0
    for i, criterion in enumerate(criteria):
        s = source.ready(n - 1 - i, ("points",))
        t = target.ready(n - 1 - i, ("maps",))
        T, fitness, _ = refine_hybrid(s.tensors["points"], t.tensors["maps"], s.K, T, criterion.max_iteration,
                                   loss.depth_outlier_trunc, loss.depth_huber_delta, loss.intensity_huber_delta,
                                   FINEST_TOLERANCE_PX if i == n - 1 else COARSE_TOLERANCE_PX)
    return T, float(fitness)


def _ratio(a: float, b: float) -> float:
    """a / b with C's IEEE semantics (Open3D divides by a zero rmse on its first iteration): never below a
    threshold where b is 0."""
    if b == 0:
        return float("nan") if a == 0 else float("inf")
    return a / b
