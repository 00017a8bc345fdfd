"""Was the seat's top seen? A seat is answered "free" only when it was (issue 12: a blind user must be able
to trust "free").

Why: a chair seen only by its back (a back-row chair behind a front chair and a bag) has no occupant in
the memory, because whatever sits on it was never seen; the occupancy test alone calls it free.

The seat surface is the plane, tilted at most `top_max_tilt_deg` from the estimated up, that holds the most
of the seat's points within `top_plane_m` and spans at least `top_min_extent_m` both ways (a seat seen from
above is such a plane; a back rest or legs are not). It is fitted, not taken as "horizontal", because the
estimated up leans by the camera's pitch (13 degrees on the built-in scene), while the seat's own points
show its surface. No such plane (only the back was seen): no seat top, "unknown".

The seat top is sampled on a `top_samples` x `top_samples` grid over the central `top_inner_fraction` of
that surface, `top_layer_m` above it. A sample is seen in a frame when the camera looks down on the plane
and the depth observed at the sample's pixel is a surface in the seat's layer: nothing nearer than the
sample (a bag, a person, a front chair's back), and not farther than where the same ray drops
`top_layer_m` below the surface (the seat is there, not the floor seen through a gap). Both comparisons
allow the block's depth tolerance (it grows with distance and the block's pose uncertainty, `DecayRules`).
A sample on a pixel without depth (a sensor shadow) neither shows nor refutes the seat. The seat top is
seen when `top_visible_share` of the measured samples, and at least `top_min_seen` samples, are.
"""

from __future__ import annotations

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics

from .seats import SeatRule, gravity_basis


def _candidate_normals(up: np.ndarray, max_tilt_deg: float, step_deg: float = 10.0) -> np.ndarray:
    """Unit directions on a cone around `up`: every `step_deg` of tilt up to `max_tilt_deg`, 8 azimuths each
    (coarse: the least-squares refit of the best one's inliers finds the exact normal)."""
    basis = gravity_basis(up)
    out = [basis[2]]
    for tilt in np.radians(np.arange(step_deg, max_tilt_deg + 1e-9, step_deg)):
        for az in np.radians(np.arange(0.0, 360.0, 45.0)):
            out.append(np.cos(tilt) * basis[2] + np.sin(tilt) * (np.cos(az) * basis[0] + np.sin(az) * basis[1]))
    return np.asarray(out)


def _footprint(points: np.ndarray, normal: np.ndarray, quantile: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(basis with the normal last, low and high corner of the points' [q, 1-q] box in the plane's two axes)."""
    basis = gravity_basis(normal)
    s = points @ basis[:2].T
    lo, hi = np.quantile(s, [quantile, 1 - quantile], axis=0) if quantile > 0 else (s.min(axis=0), s.max(axis=0))
    return basis, lo, hi


def seat_plane(points: np.ndarray, up: np.ndarray, rule: SeatRule) -> tuple[np.ndarray, float, np.ndarray] | None:
    """(unit normal, offset d of n.x = d, inlier points) of the seat surface: of the planes tilted at most
    `top_max_tilt_deg` from the rough `up` (a search over normals on that cone, then a least-squares refit),
    the one holding the most of the seat's points within `top_plane_m` whose inliers span at least
    `top_min_extent_m` both ways (a tilted plane through a back rest or legs holds a thin band of points).
    None when no such plane holds `top_min_points` (of at most 512 tested)."""
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    pts = pts[::max(1, len(pts) // 512)]  # every k-th point: a plane does not need them all (deterministic)
    if len(pts) < rule.top_min_points:
        return None
    up = np.asarray(up, np.float64) / np.linalg.norm(up)
    width = 2 * rule.top_plane_m

    def wide(inliers: np.ndarray, normal: np.ndarray) -> bool:
        _, lo, hi = _footprint(inliers, normal, rule.quantile)
        return float((hi - lo).min()) >= rule.top_min_extent_m

    best: tuple[int, np.ndarray, float] | None = None
    for n in _candidate_normals(up, rule.top_max_tilt_deg):
        h_all = pts @ n
        h = np.sort(h_all)
        counts = np.searchsorted(h, h + width, side="right") - np.arange(len(h))  # points in [h_i, h_i + width]
        k = int(np.argmax(counts))
        if counts[k] < rule.top_min_points or (best is not None and counts[k] <= best[0]):
            continue
        d = float(np.median(h[k:k + counts[k]]))  # the window's median height
        if wide(pts[np.abs(h_all - d) <= rule.top_plane_m], n):
            best = (int(counts[k]), n, d)
    if best is None:
        return None
    _, n, d = best
    inliers = pts[np.abs(pts @ n - d) <= rule.top_plane_m]
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]  # least-squares plane
    normal = normal if normal @ up >= 0 else -normal
    if normal @ up < np.cos(np.radians(rule.top_max_tilt_deg)):
        return None
    d = float(normal @ centre)
    inliers = pts[np.abs(pts @ normal - d) <= rule.top_plane_m]
    if len(inliers) < rule.top_min_points or not wide(inliers, normal):
        return None
    return normal, d, inliers


def seat_top_samples(points: np.ndarray, up: np.ndarray, rule: SeatRule) -> tuple[np.ndarray, np.ndarray] | None:
    """(world samples [K, 3] `top_layer_m` above the seat surface, the surface's unit normal), or None when the
    points show no seat surface (`seat_plane`)."""
    plane = seat_plane(points, up, rule)
    if plane is None:
        return None
    normal, d, inliers = plane
    basis, lo, hi = _footprint(inliers, normal, rule.quantile)
    centre, extent = 0.5 * (lo + hi), hi - lo
    offsets = np.linspace(-0.5, 0.5, rule.top_samples) * rule.top_inner_fraction
    g1, g2 = np.meshgrid(centre[0] + offsets * extent[0], centre[1] + offsets * extent[1])
    grid = np.stack([g1.ravel(), g2.ravel(), np.full(g1.size, d + rule.top_layer_m)], axis=1)
    return grid @ basis, normal  # basis rows are orthonormal: back to world


def seat_top_seen_share(samples: np.ndarray, normal: np.ndarray, T_world_camera: np.ndarray,
                        intrinsics: CameraIntrinsics, depth: np.ndarray, tolerance: camera.DepthTolerance,
                        rule: SeatRule) -> float:
    """Share of the seat-top samples this camera sees (module docstring); 0 when it does not look down on
    the seat."""
    if len(samples) == 0:
        return 0.0
    drop = float((T_world_camera[:3, 3] - samples[0]) @ normal)  # the camera above the samples' plane by this
    if drop <= 0:
        return 0.0
    # nothing in front of the sample (one-sided depth test); a pixel without depth cannot confirm it
    p = camera.project(samples, intrinsics, T_world_camera, depth, camera.DepthTest.NOT_BEHIND, tolerance,
                       camera.InvalidDepth.HIDDEN)
    if not p.visible.any():
        return 0.0
    seen = p.visible.copy()
    z = p.z[seen]
    z_obs = depth[p.vi[seen], p.ui[seen]].astype(np.float64)
    z_low = z * (drop + 2 * rule.top_layer_m) / drop  # the same ray, 2 x top_layer_m lower: under the seat
    seen[seen] = camera.depth_test_passes(z_obs, z_low, camera.DepthTest.NOT_BEHIND, tolerance)
    # a sample in the image whose pixel has no depth (a sensor shadow behind the back rest) neither shows nor
    # refutes the seat; one outside the image or behind something refutes it
    measured = ~(p.inside & np.isnan(_depth_at(depth, p.vi, p.ui)))
    if int(seen.sum()) < rule.top_min_seen or not measured.any():
        return 0.0
    return float(seen.sum() / measured.sum())


def _depth_at(depth: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Observed depth at pixels (clipped into the image; callers mask the outside ones)."""
    h, w = depth.shape[:2]
    return depth[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)].astype(np.float64)
