"""Per-block state update of the objects not observed in the block (paper, Change detection, Alg. 1).

tau_area is the visible projected area as a fraction of the image; objects whose visible projection is
smaller than max(`min_missable_pixels`, `min_missable_fraction` of the image) are never penalised (a
segmenter drops masks that small), so the rule means the same at 160x120 as at 640x480.

Decisions survive pose error (issue 12): the depth tolerance grows with distance and with the block's
pose uncertainty; a same-class mask counts as seeing the object when it covers its projection up to a
pixel radius that the pose uncertainty implies; a miss needs the visible part to be at least
`min_absence_share` of the in-view (expected) points; and one block can take at most `max_block_decay`
of confidence, so a single block of misses never removes an object that was seen with confidence 1.

An object observed in the block is RECENT with c = 1 (the stage does that when it adds the observation).
Every other object is projected into the block's cameras: out of view in all of them -> RETAINED, no
penalty; in view, passing the depth test (f_vis > tau_vis, in-view share > tau_area) and no detection
associated -> c -= eta (per such frame, or once per block); c at 0 -> REMOVED.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from data_schemas.records import CameraIntrinsics, ChangeEvent, vec3

from .class_families import CONFUSABLE, Families, family
from .memory_object import RECENT, REMOVED, RETAINED, MemoryObject
from .object_memory import ObjectMemory
from .visibility import object_visibility

DecayUnit = Literal["frame", "block"]  # paper: per frame without an associated detection; authors: per block


@dataclass
class FrameView:
    """One camera of the block as the memory test needs it."""

    timestamp_ns: int
    T_world_camera: np.ndarray
    intrinsics: CameraIntrinsics
    depth: np.ndarray  # metric, NaN = invalid
    labels: np.ndarray | None = None  # int32 mask-label image (index + 1, 0 = background)
    label_classes: list[str] | None = None  # class of each mask index


@dataclass
class DecayRules:
    """The state-update rule; also the config section [semantics.decay], where the pipeline's tolerances
    replace the paper's zeros (see `semantics.config`)."""

    eta: float = 0.1  # confidence decay per miss
    decay_unit: DecayUnit = "frame"  # "frame" (paper) or "block" (authors)
    depth_tolerance_m: float = 0.001  # delta of z_proj <= z_obs + delta (paper: 1 mm)
    tau_vis: float = 0.0  # decay only if f_vis > tau_vis (paper 0; authors 0.5)
    tau_area: float = 0.0  # skip decay when the visible projection covers <= this fraction of the image
    untracked_counts_as_detection: bool = True  # an "untracked" same-class mask over the object's projection
    association_overlap: float = 0.25  # ... covering this fraction of its visible points counts as seeing it
    removed_epsilon: float = 1e-5  # c <= this is REMOVED (authors)
    moved_radius_m: float = 5.0  # a removed object and a same-class newcomer within this distance = "moved"
    # ... and farther apart than this (nearer, re-identification would have joined them; the pipeline sets
    # it to semantics.reid.chamfer_threshold_m)
    min_moved_distance_m: float = 0.3
    # a visible projection smaller than this is no evidence of absence (the pipeline sets it to
    # semantics.min_mask_pixels: the segmenter drops smaller masks)
    min_missable_pixels: int = 0
    min_missable_fraction: float = 0.0  # ... nor one smaller than this share of the image
    depth_tolerance_per_m: float = 0.0  # the depth tolerance grows by this per metre of depth
    pose_sigma_m: float = 0.0  # the block's pose uncertainty: added to the depth tolerance ...
    pose_sigma_deg: float = 0.0  # ... and, with the translation, turned into a pixel radius for the mask test
    min_absence_share: float = 0.0  # a miss needs visible / in-view points >= this (evidence over the area)
    max_block_decay: float = 1.0  # confidence one block can take away at most
    families: Families = CONFUSABLE  # a mask of a confusable class (a "couch" over a chair) sees the object

    def pixel_radius(self, fx: float, depth_m: float) -> int:
        """How far (px) the pose uncertainty can move an object's projection at this depth."""
        if not np.isfinite(depth_m) or depth_m <= 0:
            depth_m = 1.0
        r = fx * (np.tan(np.radians(self.pose_sigma_deg)) + self.pose_sigma_m / depth_m)
        return int(np.ceil(max(0.0, r)))


def _class_pixels(view: FrameView, class_name: str, cache: dict, families: Families = ()) -> np.ndarray | None:
    """Summed-area table (cv2.integral, (H+1)x(W+1)) of the pixels a mask of this class's family covers in this
    view, cached per view and family: any window's count is four lookups, so each object's own radius costs
    no dilation of the image."""
    if view.labels is None or view.label_classes is None:
        return None  # a view without masks covers nothing
    fam = family(class_name, families)
    key = (view.timestamp_ns, id(view.labels), fam)
    if key not in cache:
        same = np.array([False] + [family(c, families) == fam for c in view.label_classes])  # 0 = background
        cache[key] = cv2.integral(same[view.labels].astype(np.uint8)) if same.any() else None
    return cache[key]


def _detected_by_mask(obj: MemoryObject, view: FrameView, u: np.ndarray, v: np.ndarray, overlap: float,
                      radius_px: int = 0, cache: dict | None = None, families: Families = ()) -> bool:
    """A same-class mask (even an untracked one) covers enough of the object's visible projection, up to
    `radius_px` (the projection's uncertainty under pose error): a point counts when a mask pixel lies in the
    (2 radius + 1)^2 window around it (the mask dilated by that square)."""
    if len(u) == 0:
        return False
    table = _class_pixels(view, obj.class_name, {} if cache is None else cache, families)
    if table is None:
        return False
    h, w = table.shape[0] - 1, table.shape[1] - 1
    r = max(0, int(radius_px))
    y0, y1 = np.clip(v - r, 0, h), np.clip(v + r + 1, 0, h)
    x0, x1 = np.clip(u - r, 0, w), np.clip(u + r + 1, 0, w)
    covered = (table[y1, x1] - table[y0, x1] - table[y1, x0] + table[y0, x0]) > 0
    return float(covered.mean()) >= overlap


@dataclass
class BlockCheck:
    """What the block's cameras say about one object that no tracklet observed."""

    misses: int = 0  # frames where it should have been seen and was not (capped at 1 per block if so configured)
    in_view: bool = False  # projected into at least one camera
    seen_untracked_ns: list[int] = field(default_factory=list)  # frames where an untracked same-class mask covered it


def check_block(obj: MemoryObject, views: list[FrameView], rules: DecayRules, cache: dict | None = None) -> BlockCheck:
    out = BlockCheck()
    cache = {} if cache is None else cache
    for view in views:
        vis = object_visibility(obj.points, view.T_world_camera, view.intrinsics, view.depth,
                                rules.depth_tolerance_m + rules.pose_sigma_m, rules.depth_tolerance_per_m)
        if vis.in_view == 0:
            continue
        out.in_view = True
        radius = rules.pixel_radius(view.intrinsics.fx, vis.median_depth)
        if rules.untracked_counts_as_detection and _detected_by_mask(obj, view, vis.visible_u, vis.visible_v,
                                                                     rules.association_overlap, radius, cache,
                                                                     rules.families):
            out.seen_untracked_ns.append(view.timestamp_ns)
            continue
        if vis.f_vis <= rules.tau_vis or vis.f_vis < rules.min_absence_share or (
                rules.tau_area > 0 and vis.area_fraction <= rules.tau_area):
            continue  # mostly occluded (depth test fails) or a sliver at the border: no evidence of absence
        floor_px = max(rules.min_missable_pixels, rules.min_missable_fraction * vis.image_pixels)
        if floor_px > 0 and vis.visible_pixels < floor_px:
            continue  # too small to have been segmented: not seeing it says nothing
        out.misses += 1
    if rules.decay_unit == "block":
        out.misses = min(out.misses, 1)
    return out


def update_unobserved(memory: ObjectMemory, observed: set[int], views: list[FrameView], rules: DecayRules,
                      now_ns: int) -> list[ChangeEvent]:
    """Decay / retain / remove every object not observed in this block; returns the events.

    An object that only an untracked detection covered (a mask that got no id, e.g. because the object
    entered the view after the list's first frame) counts as seen: RECENT, c = 1, last seen then."""
    events: list[ChangeEvent] = []
    cache: dict = {}
    for obj in memory.live():
        if obj.object_id in observed or obj.state == REMOVED:
            continue
        was = obj.state
        check = check_block(obj, views, rules, cache)
        pos = vec3(obj.position)
        if check.seen_untracked_ns:
            obj.state, obj.confidence = RECENT, 1.0
            obj.last_seen_ns = max(obj.last_seen_ns, max(check.seen_untracked_ns))
            if was == RETAINED:
                events.append(ChangeEvent(min(check.seen_untracked_ns), obj.object_id, obj.class_name, "reappeared",
                                          pos, "seen by an untracked detection"))
            continue
        if check.misses and rules.eta > 0:
            obj.confidence = max(0.0, obj.confidence - min(rules.eta * check.misses, rules.max_block_decay))
        if obj.confidence <= rules.removed_epsilon:
            obj.state, obj.confidence, obj.removed_ns = REMOVED, 0.0, now_ns
            events.append(ChangeEvent(now_ns, obj.object_id, obj.class_name, "removed", pos,
                                      "in view but not detected"))
            continue
        obj.state = RETAINED
        if was == RECENT:
            why = "not detected where expected" if check.misses else ("occluded" if check.in_view else "out of view")
            events.append(ChangeEvent(now_ns, obj.object_id, obj.class_name, "left_view", pos, why))
    return events


def pair_moved(memory: ObjectMemory, rules: DecayRules, now_ns: int) -> list[ChangeEvent]:
    """moved = removed here and seen elsewhere: a REMOVED object and a same-class object that first appeared
    while it was gone (after its last sighting), farther than re-identification reaches, within a radius."""
    events = []
    for old in memory.live():
        if old.state != REMOVED or old.moved_to is not None:
            continue
        best, best_d = None, np.inf
        for new in memory.live():
            if (new is old or family(new.class_name, rules.families) != family(old.class_name, rules.families)
                    or new.state == REMOVED or new.moved_from is not None
                    or new.first_seen_ns <= old.last_seen_ns):
                continue
            d = float(np.linalg.norm(new.position - old.position))
            if rules.min_moved_distance_m < d <= rules.moved_radius_m and d < best_d:
                best, best_d = new, d
        if best is not None:
            old.moved_to, best.moved_from = best.object_id, old.object_id
            events.append(ChangeEvent(now_ns, old.object_id, old.class_name, "moved",
                                      vec3(best.position),
                                      f"now object {best.object_id}, {best_d:.2f} m from where it was",
                                      from_position=vec3(old.position)))
    return events
