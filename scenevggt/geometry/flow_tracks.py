"""Point tracks through a list for the semantic stage: geometry predicts, pyramidal Lucas-Kanade refines.

Each query pixel of list frame 0 is unprojected with its depth and reprojected into every frame with
the list's poses; that prediction seeds LK from frame 0 directly (no chaining drift). A pixel without depth
(a colour-only keyframe, a sensor hole) is seeded as if at the list's median depth: in a fast turn most of
the motion is the rotation, which needs no depth, and LK seeded where the point was in frame 0 latches onto
whatever looks alike there now (the next of a row of identical chairs). Visibility needs LK success, a
forward-backward error under a pixel, the image bounds and no occluder in front.
"""

from __future__ import annotations

import numpy as np

from data_schemas import camera
from data_schemas.records import CameraIntrinsics
from scenevggt.block_types import TrackResult

FB_MAX_PX = 1.0
OCCLUSION_TOLERANCE = camera.DepthTolerance(base_m=0.05, per_m=0.1)  # observed < 0.9 z - 0.05: occluded


def predict_tracks(query: np.ndarray, depth0: np.ndarray, K: list[np.ndarray], T_list_camera: np.ndarray,
                   prior_depth: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reprojected positions [S,N,2] and depths [S,N] of frame-0 pixels. Where frame 0 has no depth the
    positions assume `prior_depth` (np.inf: the rotation alone) and the depths stay NaN (nothing measured to
    test occlusion with); without a prior both are NaN there."""
    S, N = len(T_list_camera), len(query)
    h, w = depth0.shape
    u = np.clip(np.round(query[:, 0]).astype(int), 0, w - 1)
    v = np.clip(np.round(query[:, 1]).astype(int), 0, h - 1)
    z = depth0[v, u].astype(np.float64)
    measured = np.isfinite(z)
    z_seed = np.where(measured, z, np.nan if prior_depth is None else float(prior_depth))
    at_infinity = np.isinf(z_seed)  # such a point turns with the camera's rotation only
    p0 = camera.unproject(query[:, 0], query[:, 1], np.where(at_infinity, 1.0, z_seed),
                          CameraIntrinsics.from_K(K[0], w, h))  # [N,3] in camera 0
    pred = np.full((S, N, 2), np.nan)
    pred_z = np.full((S, N), np.nan)
    for s in range(S):
        T_s0 = np.linalg.inv(T_list_camera[s]) @ T_list_camera[0]
        moved = camera.transform_points(T_s0, p0)
        if at_infinity.any():
            moved[at_infinity] = p0[at_infinity] @ T_s0[:3, :3].T
        # no near plane: the prediction is the plain perspective division, whatever side of the camera
        with np.errstate(invalid="ignore", divide="ignore"):
            p = camera.project(moved, CameraIntrinsics.from_K(K[s], w, h), min_depth=-np.inf)
        pred[s] = np.stack([p.u, p.v], axis=1)
        pred_z[s] = np.where(measured, p.z, np.nan)
    return pred, pred_z


def median_depth(depths: np.ndarray, stride: int = 8) -> float:
    """The list's median measured depth (every `stride`-th pixel), np.inf when nothing was measured."""
    d = np.asarray(depths)[:, ::stride, ::stride]
    d = d[np.isfinite(d) & (d > 0)]
    return float(np.median(d)) if len(d) else float(np.inf)


def track_points(query_points: np.ndarray, greys: list[np.ndarray], depths: np.ndarray, K: list[np.ndarray],
                 T_list_camera: np.ndarray, window: int = 21, levels: int = 3) -> TrackResult:
    """Tracks of query pixels [N,2] of frame 0 through the list (greys: uint8 [H,W] per frame)."""
    import cv2

    q = np.asarray(query_points, dtype=np.float64).reshape(-1, 2)
    S, N = len(greys), len(q)
    points = np.zeros((S, N, 2), np.float32)
    visibility = np.zeros((S, N), np.float32)
    confidence = np.zeros((S, N), np.float32)
    if N == 0:
        return TrackResult(points, visibility, confidence)
    points[0] = q
    h, w = greys[0].shape
    inside0 = (q[:, 0] >= 0) & (q[:, 0] <= w - 1) & (q[:, 1] >= 0) & (q[:, 1] <= h - 1)
    visibility[0] = inside0
    confidence[0] = inside0
    pred, pred_z = predict_tracks(q, depths[0], K, T_list_camera, median_depth(depths))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    src = np.ascontiguousarray(q, dtype=np.float32).reshape(-1, 1, 2)
    previous = q.copy()
    for s in range(1, S):
        init = np.where(np.isfinite(pred[s]), pred[s], previous).astype(np.float32).reshape(-1, 1, 2)
        fwd, st1, _ = cv2.calcOpticalFlowPyrLK(greys[0], greys[s], src, init.copy(), winSize=(window, window),
                                               maxLevel=levels, criteria=criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(greys[s], greys[0], fwd, src.copy(), winSize=(window, window),
                                                maxLevel=levels, criteria=criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        fwd = fwd.reshape(-1, 2)
        fb = np.linalg.norm(back.reshape(-1, 2) - q, axis=1)
        inside = (fwd[:, 0] >= 0) & (fwd[:, 0] <= w - 1) & (fwd[:, 1] >= 0) & (fwd[:, 1] <= h - 1)
        ok = (st1.ravel() == 1) & (st2.ravel() == 1) & (fb < FB_MAX_PX) & inside & inside0
        # Occlusion: something observed clearly (5 cm + 10% of the depth) in front of where the point should be.
        ui = np.clip(np.round(fwd[:, 0]).astype(int), 0, w - 1)
        vi = np.clip(np.round(fwd[:, 1]).astype(int), 0, h - 1)
        observed = depths[s][vi, ui]
        occluded = np.isfinite(pred_z[s]) & ~camera.depth_test_passes(
            pred_z[s], observed, camera.DepthTest.NOT_BEHIND, OCCLUSION_TOLERANCE, camera.InvalidDepth.VISIBLE)
        ok &= ~occluded
        points[s] = np.where(ok[:, None], fwd, np.where(np.isfinite(pred[s]), pred[s], previous))
        visibility[s] = ok
        confidence[s] = np.where(ok, np.exp(-fb), 0.0)
        previous = np.where(ok[:, None], fwd, previous)
    return TrackResult(points, visibility, confidence)
