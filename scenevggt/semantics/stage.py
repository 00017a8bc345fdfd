"""The semantic stage: one call per block, after geometry (2D instances -> tracklets -> objects -> memory).

Per list (previous keyframes + block): segment every frame (keyframes reuse their masks and ids from the
block that produced them), erode, track grid points of the first frame's masks with the geometry
backend, vote masks onto tracklets, give each tracklet a global id (carried over from the keyframe, or
by re-identification, or new), lift the block frames' instances to 3D, update the object memory and its
states, and answer the ego-centric questions. No I/O: results are returned, the replay writes them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from data_schemas.camera import DepthTolerance
from data_schemas.records import ChangeEvent, ObjectState, SeatAnswer, vec3
from data_schemas.transforms import relative_rotation_angles_deg
from scenevggt.memory.change_detector import DecayRules, FrameView, pair_moved, update_unobserved
from scenevggt.memory.class_families import compatible
from scenevggt.memory.memory_object import REMOVED, RETAINED, MemoryObject
from scenevggt.memory.object_memory import ObjectMemory
from scenevggt.block_types import BlockGeometry, TrackResult
from scenevggt.memory.robust_box import robust_box

from .config import SemanticsConfig
from .ego import distance_and_bearing
from .lifting import lift_mask
from .masks import InstanceMask, cut_by_border, erode_masks
from .reid import ReidCandidate, ReidParams, ReidTarget, assign_reid, match_score
from .odometer import Odometer, drift_m
from .seat_top import seat_top_samples, seat_top_seen_share
from .seats import SeatRule, seat_answers
from .segmenter import Segmenter, build_segmenter
from .tracking import ListTracking, Tracklet, TrackingParams, track_list


@dataclass
class SemanticResult:
    instance_ids: list[np.ndarray | None]  # uint16 per block frame (colour resolution), 0 = none, global ids
    objects: list[ObjectState] = field(default_factory=list)
    events: list[ChangeEvent] = field(default_factory=list)
    seats: list[SeatAnswer] = field(default_factory=list)
    diagnostics: dict[str, float] = field(default_factory=dict)  # stage timings (s) and sizes


@dataclass
class _CachedFrame:
    """A processed frame's masks and the global id each mask got (0 = untracked), for reuse as keyframe."""

    masks: list[InstanceMask]
    ids: list[int]


_ListMasks = list[list[InstanceMask]]  # per list frame, its instance masks


@dataclass
class _Lifted:
    points: np.ndarray  # [P, 3] all frames together
    medians: np.ndarray  # [F, 3] one per frame with points
    frame_ts: list[int]  # timestamps of those frames
    whole: bool = True  # seen at least once not cut by the image border (or too big to fit anyway)


def _seen_in(lifted: _Lifted | None, block_ts: set[int]) -> bool:
    """The tracklet has 3-D points from at least one of this block's own frames (not only its keyframes)."""
    return lifted is not None and any(ts in block_ts for ts in lifted.frame_ts)


def _block_votes(tracklet: Tracklet, masks: Sequence[Sequence[InstanceMask]], start: int) -> dict[str, float]:
    """Class votes (mask scores) of a tracklet's masks in the block's own frames (keyframes voted before)."""
    votes: dict[str, float] = {}
    for s in range(start, len(tracklet.masks)):
        m_idx = tracklet.masks[s]
        if m_idx is not None:
            m = masks[s][m_idx]
            votes[m.class_name] = votes.get(m.class_name, 0.0) + float(m.score)
    return votes


def _missed(obj: MemoryObject) -> bool:
    """The memory has evidence the object is not where it was: removed, or missed since last seen."""
    return obj.state == REMOVED or obj.confidence < 1.0


class SemanticStage:
    def __init__(self, config: SemanticsConfig, seed: int, segmenter: Segmenter | None = None) -> None:
        self.config = config.validate()
        self.seed = int(seed)
        self.segmenter = segmenter if segmenter is not None else build_segmenter(config)
        self.memory = ObjectMemory(seed=self.seed, max_points=config.max_points_per_object,
                                   max_medians=config.max_median_history, max_objects=config.max_objects)
        self._cache: dict[int, _CachedFrame] = {}
        self._pending: list[list] = []  # deferred new-object candidates: [class, position, blocks deferred]
        self._pending_seen: list[list] = []
        self._block_points: dict[int, np.ndarray] = {}  # object id -> the points it was observed with this block
        self._odometer = Odometer()
        self._up_sum = np.zeros(3)
        # the config's sections are the rules; `rules` fills in the fields that follow a stage setting
        self._tracking: TrackingParams = config.rules("tracking")
        self._reid: ReidParams = config.rules("reid")
        self._decay: DecayRules = config.rules("decay")
        self._seats: SeatRule = config.rules("seats")

    # ------------------------------------------------------------------ public
    def process(self, block: BlockGeometry) -> SemanticResult:
        block_frames = block.block_frames
        segmenter = self.segmenter
        if segmenter is None:
            return SemanticResult([None] * len(block_frames))
        timings: dict[str, float] = {}
        t_all = time.perf_counter()

        t0 = time.perf_counter()
        masks = self._segment_list(block, segmenter)
        timings["semantics.segment_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        shape = block.frames[0].rgb.shape[:2]
        track_time = [0.0]

        def timed_track(query: np.ndarray) -> TrackResult:
            t = time.perf_counter()
            out = block.track(query)
            track_time[0] += time.perf_counter() - t
            return out

        tracking = track_list(masks, shape, timed_track, self._tracking)
        timings["semantics.track_backend_s"] = track_time[0]
        timings["semantics.vote_s"] = time.perf_counter() - t0 - track_time[0]

        t0 = time.perf_counter()
        lifted = self._lift_tracklets(block, masks, tracking)
        timings["semantics.lift_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        self._pending_seen = []
        self._block_points = {}
        self._odometer.add([f.timestamp_ns for f in block.frames], block.T_world_camera_raw)
        ids, events = self._assign_ids(block, masks, tracking, lifted)
        self._pending = self._pending_seen  # deferred candidates not seen again are forgotten
        events += self._merge_duplicates(block)
        ids = {k: self.memory.resolve(v) for k, v in ids.items()}
        timings["semantics.reid_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        now_ns = block_frames[-1].timestamp_ns if block_frames else block.frames[-1].timestamp_ns
        views = self._views(block, masks, tracking)
        block_ts = self._block_ts(block)
        observed = {self.memory.resolve(ids[t.index]) for t in tracking.tracklets
                    if ids[t.index] and _seen_in(lifted[t.index], block_ts)}
        block_rules = self._block_rules(block)
        events += update_unobserved(self.memory, observed, views, block_rules, now_ns)
        events += pair_moved(self.memory, self._decay, now_ns)
        timings["semantics.memory_s"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        instance_ids = self._instance_images(block, masks, tracking, ids)
        self._remember_frames(block, masks, tracking, ids)
        T_user = block.T_world_camera_raw[-1]
        objects = self._object_states(T_user)
        self._up_sum += -block.T_world_camera_raw[block.num_keyframes:, :3, 1].sum(axis=0)
        t_top = time.perf_counter()
        self._note_seat_tops(views, block_rules, now_ns,
                             self._untracked_points(block, masks, tracking, self._seats.seat_classes))
        timings["semantics.seat_top_s"] = time.perf_counter() - t_top
        seats = seat_answers(self.memory.live(), T_user, self.world_up(), now_ns, self._seats,
                             self._untracked_occupants(block, masks, tracking))
        timings["semantics.ego_s"] = time.perf_counter() - t0

        live = self.memory.live()
        self._odometer.forget(min(((o.observed_frames or [o.first_seen_ns])[-1] for o in live), default=now_ns))
        timings["semantics.total_s"] = time.perf_counter() - t_all
        timings["semantics.objects"] = float(len(self.memory.objects))
        timings["semantics.memory_points"] = float(self.memory.total_points())
        timings["semantics.query_points"] = float(tracking.num_query_points)
        events.sort(key=lambda e: (e.timestamp_ns, e.object_id, e.kind))
        return SemanticResult(instance_ids, objects, events, seats, timings)

    def world_up(self) -> np.ndarray:
        """Configured up, or the mean of the cameras' -y axes so far (a handheld camera is roughly level)."""
        if self.config.world_up is not None:
            up = np.asarray(self.config.world_up, dtype=np.float64)
        else:
            up = self._up_sum if np.linalg.norm(self._up_sum) > 0 else np.array([0.0, -1.0, 0.0])
        return up / np.linalg.norm(up)

    # ------------------------------------------------------------------ steps
    def _segment_list(self, block: BlockGeometry, segmenter: Segmenter) -> list[list[InstanceMask]]:
        out = []
        for frame in block.frames:
            cached = self._cache.get(frame.timestamp_ns)
            if cached is not None:
                out.append(cached.masks)
                continue
            raw = segmenter.segment(frame)
            out.append(erode_masks(raw, self.config.erosion_px, self.config.min_mask_pixels))
        return out

    @staticmethod
    def _block_ts(block: BlockGeometry) -> set[int]:
        return {f.timestamp_ns for f in block.block_frames}

    def _lift_tracklets(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking) -> list[_Lifted | None]:
        """Points of each tracklet: block frames always; keyframes too for tracklets without a known id
        (they were never lifted under an id, and more views make re-identification surer)."""
        c = self.config
        out: list[_Lifted | None] = []
        first = self._cache.get(block.frames[0].timestamp_ns)
        for t in tracking.tracklets:
            known = first is not None and first.ids[t.index] != 0
            start = block.num_keyframes if known else 0
            pts, meds, ts = [], [], []
            whole = False
            for s in range(start, len(block.frames)):
                m = t.masks[s]
                if m is None:
                    continue
                whole = whole or not cut_by_border(masks[s][m].mask, c.border_px)
                conf = block.depth_conf[s] if block.depth_conf is not None else None
                p = lift_mask(masks[s][m].mask, block.depth[s], conf, block.intrinsics[s],
                              block.T_world_camera_raw[s], c.min_depth_conf, c.max_points_per_frame_instance,
                              masks[s][m].bbox, c.lift_edge_jump_rel, c.lift_layer_mad_k, c.lift_layer_floor_m)
                if len(p) == 0:
                    continue
                pts.append(p)
                meds.append(np.median(p, axis=0) if c.reid.use_median else p.mean(axis=0))
                ts.append(block.frames[s].timestamp_ns)
            out.append(_Lifted(np.concatenate(pts), np.stack(meds).astype(np.float32), ts, whole) if pts else None)
        return out

    def _assign_ids(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking,
                    lifted: list[_Lifted | None]) -> tuple[dict[int, int], list[ChangeEvent]]:
        """Global id per tracklet (by frame-0 mask index): carried over, re-identified, or new."""
        events: list[ChangeEvent] = []
        ids: dict[int, int] = {}
        first = self._cache.get(block.frames[0].timestamp_ns)
        block_ts = self._block_ts(block)
        claimed: set[int] = set()
        fresh: list[tuple[int, _Lifted]] = []  # tracklets with no carried-over id, and their points
        for t in tracking.tracklets:
            prior = self.memory.resolve(first.ids[t.index]) if first is not None else 0
            lf = lifted[t.index]
            if prior and prior in self.memory.objects and prior not in claimed:
                ids[t.index] = prior
                claimed.add(prior)
            else:
                ids[t.index] = 0
                if lf is not None:
                    fresh.append((t.index, lf))
        # re-identification of the new tracklets against the memory (class-consistent, one-to-one)
        q = self.config.box_quantile
        cands, targets = [], []
        rules = self._block_rules(block)  # once per block, not once per remembered object
        for i, lf in fresh:
            lo, hi = robust_box(lf.points, q)
            cands.append(ReidCandidate(tracking.tracklets[i].class_name, lf.medians, lo, hi))
        for obj in self.memory.live():
            if obj.object_id in claimed:
                continue
            lo, hi = obj.box(q)
            targets.append(ReidTarget(obj.object_id, obj.class_name, obj.medians, lo, hi, _missed(obj),
                                      self._reid_slack(obj, block, rules)))
        matches = assign_reid(cands, targets, self._reid) if cands and targets else [None] * len(cands)
        for (i, lf), match in zip(fresh, matches):
            seen_block = [ts for ts in lf.frame_ts if ts in block_ts]
            first_ts = min(lf.frame_ts)
            if match is not None:
                obj = self.memory.objects[match]
                was = obj.state
                ids[i] = match
                claimed.add(match)
                if was in (RETAINED, REMOVED) and seen_block:
                    events.append(ChangeEvent(min(seen_block), match, obj.class_name, "reappeared",
                                              None, "reactivated after removal" if was == REMOVED
                                              else "re-identified"))
                self._observe(obj, lf, block, block_ts, seen_block)
                obj.vote_class(tracking.tracklets[i].class_votes or {})
            elif self._defer(tracking.tracklets[i].class_name, lf, claimed):
                continue  # stays "untracked" for now (see _defer)
            elif seen_block:
                obj = self.memory.create(tracking.tracklets[i].class_name, lf.points, lf.medians, first_ts,
                                         max(lf.frame_ts), block.block_index)
                obj.vote_class(tracking.tracklets[i].class_votes or {})
                obj.note_observed(lf.frame_ts)
                obj.note_observed(seen_block)
                ids[i] = obj.object_id
                claimed.add(obj.object_id)
                events.append(ChangeEvent(first_ts, obj.object_id, obj.class_name, "appeared",
                                          vec3(obj.position), ""))
        fresh_index = {i for i, _ in fresh}
        for t in tracking.tracklets:  # carried-over ids: add this block's observations
            oid = ids[t.index]
            lf = lifted[t.index]
            if oid and t.index not in fresh_index and lf is not None:
                obj = self.memory.objects[oid]
                seen_block = [ts for ts in lf.frame_ts if ts in block_ts]
                if seen_block:
                    if obj.state in (RETAINED, REMOVED):
                        events.append(ChangeEvent(min(seen_block), oid, obj.class_name, "reappeared", None,
                                                  "tracked again"))
                    self._observe(obj, lf, block, block_ts, seen_block)
                    obj.vote_class(_block_votes(t, masks, block.num_keyframes))
        for e in events:
            if e.position is None:
                e.position = vec3(self.memory.objects[e.object_id].position)
        return ids, events

    def _reid_slack(self, obj: MemoryObject, block: BlockGeometry, rules: DecayRules) -> float:
        """How much wider than `chamfer_threshold_m` the object's re-identification gate is: the block's pose
        uncertainty (raw poses against the smoothed ones, as `_block_rules`) plus the drift the camera's motion
        since the object's points were last added may carry (odometer.py), both at the object's distance; the whole
        gate stays within `ambiguity_radius_m` (nearer, a same-class view may be that object: `_defer`)."""
        r = self._reid
        dist = float(np.linalg.norm(obj.position - block.T_world_camera_raw[-1, :3, 3]))
        if not np.isfinite(dist):
            return 0.0
        # since its points were last added (an untracked mask over it refreshes last_seen_ns, not its points)
        path_m, turn_deg = self._odometer.since(obj.observed_frames[-1] if obj.observed_frames else obj.first_seen_ns)
        slack = (rules.pose_sigma_m + dist * float(np.tan(np.radians(rules.pose_sigma_deg)))
                 + drift_m(path_m, turn_deg, dist, r.drift_per_m, r.drift_deg_per_deg))
        return float(np.clip(slack, 0.0, max(0.0, self.config.ambiguity_radius_m - r.chamfer_threshold_m)))

    def _defer(self, class_name: str, lf: _Lifted, claimed: set[int]) -> bool:
        """Found no object yet on an ambiguous first view — one cut by the image border, or one near a
        same-class object that nothing observed in this block (it may be that object, seen from a side
        that does not overlap what we stored: the other leg of a chair behind its sitter). The view stays
        untracked until it re-identifies or is unambiguous; a candidate deferred `max_defer_blocks`
        blocks in a row is founded anyway."""
        c = self.config
        where = np.median(lf.medians, axis=0)
        ambiguous = (c.defer_border_objects and not lf.whole) or any(
            compatible(o.class_name, class_name, self._reid.families) and o.state != REMOVED and o.object_id not in claimed
            and float(np.linalg.norm(o.position - where)) <= c.ambiguity_radius_m for o in self.memory.live())
        if not ambiguous or c.max_defer_blocks <= 0:
            return False
        for entry in self._pending:
            if entry[0] == class_name and float(np.linalg.norm(entry[1] - where)) <= c.reid.chamfer_threshold_m:
                entry[1], entry[2] = where, entry[2] + 1
                self._pending_seen.append(entry)
                return entry[2] <= c.max_defer_blocks
        entry = [class_name, where, 1]
        self._pending_seen.append(entry)
        return True

    def _merge_duplicates(self, block: BlockGeometry) -> list[ChangeEvent]:
        """Objects that turn out to be one (re-identification tests), never seen in the same frame, merge into
        the older id; every stored id follows (aliases). Catches an object first seen in disjoint fragments
        (the two legs of a chair behind its sitter) that a later full view connects."""
        q = self.config.box_quantile
        live = [o for o in self.memory.live() if o.state != REMOVED]
        pairs = []
        for i, a in enumerate(live):
            for b in live[i + 1:]:
                if not compatible(a.class_name, b.class_name, self._reid.families) or a.co_observed(b):
                    continue
                if block.block_index not in (a.last_seen_block, b.last_seen_block):
                    continue
                lo_b, hi_b = b.box(q)
                lo_a, hi_a = a.box(q)
                ok, d, overlap = match_score(ReidCandidate(b.class_name, b.medians, lo_b, hi_b),
                                             ReidTarget(a.object_id, a.class_name, a.medians, lo_a, hi_a,
                                                        _missed(a) or _missed(b)), self._reid)
                if ok:
                    pairs.append((d, -overlap, a.object_id, b.object_id))
        events = []
        for _, _, keep, drop in sorted(pairs):
            keep, drop = self.memory.resolve(keep), self.memory.resolve(drop)
            if keep == drop or keep not in self.memory.objects or drop not in self.memory.objects:
                continue
            keep, drop = min(keep, drop), max(keep, drop)
            if self.memory.objects[keep].co_observed(self.memory.objects[drop]):
                continue
            self.memory.merge(keep, drop, block.block_index)
            obj = self.memory.objects[keep]
            events.append(ChangeEvent(block.block_frames[-1].timestamp_ns if block.block_frames else 0, keep,
                                      obj.class_name, "reappeared", vec3(obj.position),
                                      f"object {drop} was the same object: merged"))
        return events

    def _observe(self, obj: MemoryObject, lf: _Lifted, block: BlockGeometry, block_ts: set[int],
                 seen_block: list[int]) -> None:
        if not seen_block:
            return
        self.memory.add_observation(obj, lf.points, lf.medians, max(seen_block), block.block_index)
        obj.note_observed(seen_block)
        self._block_points[obj.object_id] = lf.points

    def _untracked_occupants(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking) -> list[np.ndarray]:
        """3D points of the latest frame's occupant-class masks that got no id (they still take a seat)."""
        return self._untracked_points(block, masks, tracking, self.config.seats.occupant_classes)

    def _untracked_points(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking,
                          classes: Sequence[str]) -> list[np.ndarray]:
        """3D points of the latest frame's masks of these classes that got no id."""
        s = len(block.frames) - 1
        if s < block.num_keyframes:
            return []
        c = self.config
        out = []
        for m_idx, t_idx in enumerate(tracking.assignment[s]):
            m = masks[s][m_idx]
            if t_idx >= 0 or m.class_name not in classes:
                continue
            conf = block.depth_conf[s] if block.depth_conf is not None else None
            out.append(lift_mask(m.mask, block.depth[s], conf, block.intrinsics[s], block.T_world_camera_raw[s],
                                 c.min_depth_conf, c.max_points_per_frame_instance, m.bbox, c.lift_edge_jump_rel,
                                 c.lift_layer_mad_k, c.lift_layer_floor_m))
        return out

    def _block_rules(self, block: BlockGeometry) -> DecayRules:
        """The decay rules with this block's pose uncertainty: the configured floors plus how far the block's
        raw poses sit from the smoothed trajectory (jitter the tracker did not explain)."""
        s = block.num_keyframes
        raw, smooth = block.T_world_camera_raw[s:], block.T_world_camera_smoothed[s:]
        if len(raw) == 0:
            return self._decay
        dt = float(np.max(np.linalg.norm(raw[:, :3, 3] - smooth[:, :3, 3], axis=1)))
        dr = float(np.max(relative_rotation_angles_deg(raw[:, :3, :3], smooth[:, :3, :3])))
        return replace(self._decay, pose_sigma_m=self._decay.pose_sigma_m + dt,
                       pose_sigma_deg=self._decay.pose_sigma_deg + dr)

    def _note_seat_tops(self, views: list[FrameView], rules: DecayRules, now_ns: int,
                        untracked: Sequence[np.ndarray] = ()) -> None:
        """Remember, per seat, the last frame of the block that saw its top unoccluded (seat_top.py), with the
        block's depth tolerance (it grows with distance and the block's pose uncertainty). The seat surface
        is found in the points the seat was observed with in this block when it was (what the cameras show
        now, in this block's poses: a chair whose sitter just left has a history of legs and back only), else
        in the latest frame's untracked seat-class masks whose points centre inside its box grown by the
        re-identification radius (a chair coming back into view is first seen by those), else in its
        remembered points."""
        rule = self._seats
        if not rule.require_seen_top or not views:
            return
        up = self.world_up()
        tolerance = DepthTolerance(rules.depth_tolerance_m + rules.pose_sigma_m, rules.depth_tolerance_per_m)
        now_points = {self.memory.resolve(k): v for k, v in self._block_points.items()}
        newest_first = sorted(views, key=lambda v: -v.timestamp_ns)
        for obj in self.memory.live():
            if obj.class_name not in rule.seat_classes or obj.state == REMOVED or (
                    now_ns - obj.last_seen_ns > rule.max_age_s * 1e9):
                continue  # not seen recently: "unknown" whatever its top shows
            pts = now_points.get(obj.object_id)
            if pts is None:
                lo, hi = obj.box(self.config.box_quantile)
                grow = self._reid.chamfer_threshold_m
                near = [p for p in untracked if len(p) and np.all(np.abs(np.median(p, axis=0) - 0.5 * (lo + hi))
                                                                  <= 0.5 * (hi - lo) + grow)]
                pts = np.concatenate(near) if near else obj.points
            top = seat_top_samples(pts, up, rule)
            if top is None:
                continue
            for view in newest_first:
                if seat_top_seen_share(top[0], top[1], view.T_world_camera, view.intrinsics, view.depth,
                                       tolerance, rule) >= rule.top_visible_share:
                    obj.seat_top_seen_ns = max(obj.seat_top_seen_ns or view.timestamp_ns, view.timestamp_ns)
                    break

    def _views(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking) -> list[FrameView]:
        start = block.num_keyframes
        frames: Sequence[int] = range(start, len(block.frames))
        if self.config.visibility_frames == "last":
            frames = [len(block.frames) - 1]
        return [FrameView(block.frames[s].timestamp_ns, block.T_world_camera_raw[s], block.intrinsics[s],
                          block.depth[s], tracking.labels[s], [m.class_name for m in masks[s]]) for s in frames]

    def _instance_images(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking,
                         ids: dict[int, int]) -> list[np.ndarray | None]:
        out: list[np.ndarray | None] = []
        for s in range(block.num_keyframes, len(block.frames)):
            labels = tracking.labels[s]
            image = np.zeros(labels.shape, dtype=np.uint16)
            for m_idx, t_idx in enumerate(tracking.assignment[s]):
                oid = min(ids.get(int(t_idx), 0), 65535) if t_idx >= 0 else 0
                if oid:  # painted on the mask's box only: the label image already settled overlaps
                    y0, y1, x0, x1 = masks[s][m_idx].bbox
                    crop = image[y0:y1, x0:x1]
                    crop[labels[y0:y1, x0:x1] == m_idx + 1] = oid
            out.append(image)
        return out

    def _remember_frames(self, block: BlockGeometry, masks: _ListMasks, tracking: ListTracking, ids: dict[int, int]) -> None:
        """Keep only this list's frames: the next list's keyframes are among them (bounded memory)."""
        cache = {}
        for s, frame in enumerate(block.frames):
            frame_ids = [ids.get(int(t), 0) if t >= 0 else 0 for t in tracking.assignment[s]]
            cache[frame.timestamp_ns] = _CachedFrame(masks[s], frame_ids)
        self._cache = cache

    def _object_states(self, T_user: np.ndarray) -> list[ObjectState]:
        out = []
        for obj in self.memory.live():
            lo, hi = obj.box(self.config.box_quantile)
            dist = bearing = None
            if obj.state != REMOVED:
                dist, bearing = distance_and_bearing(T_user, obj.position)
            out.append(ObjectState(obj.object_id, obj.class_name, obj.state, float(obj.confidence),
                                   vec3(obj.position), vec3(lo), vec3(hi), int(obj.first_seen_ns), int(obj.last_seen_ns),
                                   dist, bearing))
        return out
