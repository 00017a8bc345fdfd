"""Issue 12, seed 2: a keyframe without depth (a colour-only frame) and a fast turn. Its points had no
prediction, so LK started where they were in frame 0 and locked onto the identical chair that the turn
had brought there; one tracked point then voted that chair's mask onto the first chair's tracklet.

The scene: two identically textured "chairs" side by side on a plain wall, seen by a camera that turns
about its vertical axis by exactly the angle that moves chair B onto chair A's old place. A pure rotation
is a homography whatever the depth, so frame 1 is frame 0 warped by K R K^-1, and the truth is known for
every point."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scenevggt.geometry.flow_tracks import median_depth, predict_tracks, track_points
from scenevggt.semantics.masks import InstanceMask
from scenevggt.semantics.tracking import TrackingParams, track_list

H, W, F = 120, 160, 100.0
K = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]])
SPACING_PX = 40  # chair B sits this far right of chair A
A_X, B_X, Y0, SIDE = 62, 62 + SPACING_PX, 45, 30


def _turn(yaw_rad: float) -> np.ndarray:
    """Camera 1's pose in camera 0's frame: turned right about its y axis (the scene moves left)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return T


def _scene() -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """(greys of frames 0 and 1, the homography from frame 0 to frame 1, the list poses)."""
    rng = np.random.default_rng(3)
    texture = cv2.GaussianBlur(rng.uniform(0, 255, (SIDE, SIDE)).astype(np.float32), (0, 0), 1.2)
    grey0 = np.full((H, W), 128, np.float32)
    for x in (A_X, B_X):  # the same chair twice
        grey0[Y0:Y0 + SIDE, x:x + SIDE] = texture
    # the turn that brings chair B's centre to where chair A's centre was
    u_a, u_b = A_X + SIDE / 2 - W / 2, B_X + SIDE / 2 - W / 2
    yaw = np.arctan(u_b / F) - np.arctan(u_a / F)
    T = np.stack([np.eye(4), _turn(yaw)])
    Hm = K @ T[1, :3, :3].T @ np.linalg.inv(K)
    grey1 = cv2.warpPerspective(grey0, Hm, (W, H), flags=cv2.INTER_LINEAR, borderValue=128)
    return [np.clip(g, 0, 255).astype(np.uint8) for g in (grey0, grey1)], Hm, T


def _mask(x: int) -> np.ndarray:
    m = np.zeros((H, W), bool)
    m[Y0:Y0 + SIDE, x:x + SIDE] = True
    return m


def _apply(Hm: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return cv2.perspectiveTransform(pts.reshape(-1, 1, 2).astype(np.float64), Hm).reshape(-1, 2)


def _depths(keyframe_has_depth: bool) -> np.ndarray:
    d = np.full((2, H, W), 2.0, np.float32)
    if not keyframe_has_depth:
        d[0] = np.nan  # the colour-only keyframe; frame 1 has depth, as the block's own frames do
    return d


@pytest.mark.parametrize("keyframe_has_depth", [False, True])
def test_points_of_a_chair_follow_the_turn_not_the_lookalike_that_took_its_place(keyframe_has_depth):
    greys, Hm, T = _scene()
    ys, xs = np.mgrid[Y0 + 4:Y0 + SIDE - 4:4, A_X + 4:A_X + SIDE - 4:4]
    query = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float32)  # chair A's points
    r = track_points(query, greys, _depths(keyframe_has_depth), [K, K], T)
    seen = r.visibility[1] > 0
    assert seen.mean() > 0.8  # the turn keeps chair A in view: most of its points are found again
    err = np.linalg.norm(r.points[1][seen] - _apply(Hm, query[seen]), axis=1)
    assert err.max() < 2.0  # on chair A, 40 px left of where it was; on chair B they would be 40 px off
    assert np.median(r.points[1][seen, 0] - query[seen, 0]) == pytest.approx(-SPACING_PX, abs=3)


def test_one_frame_of_a_turn_does_not_vote_the_lookalike_onto_the_first_chairs_tracklet():
    """Through the instance tracker: frame 0 shows both chairs, frame 1 (after the turn) shows chair A at its
    new place and chair B on A's old place. Each mask of frame 1 keeps its own chair's tracklet."""
    greys, Hm, T = _scene()
    depths = _depths(False)
    masks0 = [InstanceMask(_mask(A_X), "chair"), InstanceMask(_mask(B_X), "chair")]
    masks1 = [InstanceMask(_mask(B_X - SPACING_PX), "chair"),  # chair B, now on A's old place
              InstanceMask(_mask(A_X - SPACING_PX), "chair")]  # chair A, moved left by the turn

    def track(query: np.ndarray):
        return track_points(query, greys, depths, [K, K], T)

    out = track_list([masks0, masks1], (H, W), track, TrackingParams(grid_step_px=6))
    assert out.assignment[1].tolist() == [1, 0]  # B's mask -> B's tracklet, A's mask -> A's tracklet
    assert out.tracklets[0].masks == [0, 1] and out.tracklets[1].masks == [1, 0]


def test_prediction_without_depth_uses_the_prior_and_keeps_no_depth():
    """A point at the prior depth moves as a measured point at that depth would; np.inf turns with the rotation
    alone; its predicted depth stays NaN (nothing measured for the occlusion test); no prior: no prediction."""
    depth0 = np.full((H, W), np.nan, np.float32)
    depth0[10, 10] = 2.0
    T1 = _turn(0.1)
    T1[:3, 3] = [0.2, 0.0, 0.0]
    T = np.stack([np.eye(4), T1])
    query = np.array([[10.0, 10.0], [80.0, 60.0]])
    pred, pred_z = predict_tracks(query, depth0, [K, K], T, prior_depth=2.0)
    measured, _ = predict_tracks(query[:1], depth0, [K, K], T)
    np.testing.assert_allclose(pred[1, 0], measured[1, 0])
    depth_all = np.full((H, W), 2.0, np.float32)
    as_if, _ = predict_tracks(query, depth_all, [K, K], T)
    np.testing.assert_allclose(pred[1, 1], as_if[1, 1], atol=1e-9)
    assert np.isfinite(pred_z[1, 0]) and np.isnan(pred_z[1, 1])
    far, _ = predict_tracks(query, depth0, [K, K], T, prior_depth=np.inf)
    np.testing.assert_allclose(far[1, 1], _apply(K @ T1[:3, :3].T @ np.linalg.inv(K), query[1:])[0], atol=1e-9)
    none, _ = predict_tracks(query, depth0, [K, K], T)
    assert np.isnan(none[1, 1]).all()
    assert median_depth(np.stack([depth0, depth_all])) == 2.0
    assert median_depth(np.full((1, H, W), np.nan)) == np.inf
