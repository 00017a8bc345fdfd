"""Scoring the semantic outputs against a recording's ground truth (instance images, objects, seats).

Used by the end-to-end tests and `benchmarks/semantics_synthetic.py`. Output ids and GT ids are linked
through the pixels (`object_matching.link_by_pixels`): in each frame an output id is the GT object that
holds most of its pixels (at least `min_share` of them). That link, not positions, decides ID switches and which output object "is" a seat.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from data_schemas import camera
from data_schemas.records import ObjectState, SeatAnswer
from data_schemas.timeline import GROUND_TRUTH_TOPICS, read_timeline
from recorders.run_loop import announced, drive
from scenevggt.eval.free_seat_rates import FreeSeatRates
from scenevggt.eval.object_matching import IdLinks

__all__ = ["IdLinks", "SyntheticScorer", "score_pipeline_on_recording", "seat_block_counts"]


@dataclass
class SeatBlockCounts:
    """One block's free-seat answer against GT: agreement plus the two rates a user must tell apart."""

    agrees: bool
    free_called: int  # output seats called free, in view or remembered
    free_called_right: int  # ... that are a GT chair which is free (safety)
    free_gt: int  # GT-free chairs in view
    free_found: int  # ... that we call free (usefulness)
    chairs: int = 0  # GT chairs in view
    chairs_right: int = 0  # ... whose answer is right: our status is GT's, or GT-occupied and not answered


def seat_block_counts(ours: list[SeatAnswer], gt: list[SeatAnswer], visible_gt_chairs: set[int],
                      link: dict[int, int]) -> SeatBlockCounts:
    """The free-seat answer is right when the chairs in view that we call free are exactly the GT-free chairs
    in view, and every seat we call free, in view or remembered, is a GT chair that is free: never send
    anyone to an occupied seat, nor to a phantom one (an output seat linked to no GT chair, e.g. a chair
    that never was or an output id covering two objects).

    A GT-occupied chair in view that we do not answer for (too hidden to become an object) is not an
    error: the question is where to sit, and we do not send anyone there."""
    gt_status = {s.seat_id: s.status for s in gt}
    ours_by_gt: dict[int, str] = {}
    called = called_right = 0
    for s in ours:
        g = link.get(s.seat_id)
        if s.status == "free":
            called += 1
            called_right += g is not None and gt_status.get(g) == "free"
        if g is not None:
            ours_by_gt.setdefault(g, s.status)
    gt_free = {c for c in visible_gt_chairs if gt_status.get(c) == "free"}
    our_free = {c for c in visible_gt_chairs if ours_by_gt.get(c) == "free"}
    right = sum(1 for c in visible_gt_chairs if ours_by_gt.get(c) == gt_status.get(c)
                or (gt_status.get(c) == "occupied" and c not in ours_by_gt))
    return SeatBlockCounts(called == called_right and gt_free == our_free, called, called_right, len(gt_free),
                           len(gt_free & our_free), len(visible_gt_chairs), right)


def state_of(objects: list[ObjectState], object_id: int) -> str | None:
    for o in objects:
        if o.object_id == object_id:
            return o.state
    return None


@dataclass
class GroundTruthFrame:
    """What scoring needs of one recorded frame."""

    timestamp_ns: int
    instance_ids: np.ndarray  # GT instance image (colour resolution)
    T_world_camera: np.ndarray
    intrinsics: object  # CameraIntrinsics
    depth: np.ndarray  # colour resolution, for the "back in view" occlusion test
    objects: list[ObjectState]
    seats: list[SeatAnswer]


@dataclass
class BlockOutput:
    block_index: int
    frame_ts: list[int]  # the block's frames
    instance_ids: list[np.ndarray | None]
    objects: list[ObjectState]
    seats: list[SeatAnswer]
    events: list


@dataclass
class ChangeOutcome:
    """How one GT change (a removal or a move) was handled."""

    gt_object_id: int
    kind: str
    old_output_ids: set[int]
    back_in_view_block: int | None  # first block after the change that sees the old place
    removed_block: int | None  # first block (at or after the change) where an old output id is REMOVED
    new_output_ids: set[int] = field(default_factory=set)  # output ids linked to the object after the change
    new_alive_at_end: bool = False

    @property
    def removal_delay_blocks(self) -> int | None:
        if self.back_in_view_block is None or self.removed_block is None:
            return None
        return self.removed_block - self.back_in_view_block


@dataclass
class SyntheticScore(FreeSeatRates):
    id_switches: dict[int, set[int]]
    merges: dict[int, set[int]]
    changes: list[ChangeOutcome]
    seat_blocks: int
    seat_blocks_agreeing: int
    seat_blocks_failed: list[int] = field(default_factory=list)
    seat_free_called: int = 0
    seat_free_called_right: int = 0
    seat_free_gt: int = 0
    seat_free_found: int = 0
    false_removals: list[tuple[int, int, int]] = field(default_factory=list)  # (block, output id, GT id)
    gt_objects: int = 0  # GT objects of the scene that were ever in an instance image
    gt_objects_found: int = 0  # ... that some output id covered
    unlinked_outputs: int = 0  # output ids never linked to a GT object (false positives, or spread over several)
    seat_chairs: int = 0  # (block, GT chair in view) pairs ...
    seat_chairs_right: int = 0  # ... answered right (see seat_block_counts)

    @property
    def seat_agreement(self) -> float:
        return self.seat_blocks_agreeing / self.seat_blocks if self.seat_blocks else 0.0



def _in_view(p: np.ndarray, gt: GroundTruthFrame, margin_m: float = 0.15) -> bool:
    """At least 10 cm in front of the GT camera, in its image and not behind the GT surface by more than
    `margin_m`; a pixel without GT depth has nothing in front of the point."""
    seen = camera.project(np.asarray(p, np.float64)[None], gt.intrinsics, gt.T_world_camera, gt.depth,
                          camera.DepthTest.NOT_BEHIND, camera.DepthTolerance(margin_m), camera.InvalidDepth.VISIBLE,
                          min_depth=0.1)
    return bool(seen.visible[0])


def _old_place(event) -> np.ndarray | None:
    """Where the object was before the change: a move's from_position, else the event position."""
    place = event.from_position if event.from_position is not None else event.position
    return None if place is None else np.asarray(place, np.float64)


class SyntheticScorer:
    """Incremental scoring (bounded memory: each block's GT frames can be dropped after `add_block`).

    A chair counts as in view in a block when GT has it visible in the block's last frame and its seat
    (the GT seat position, the centre of the seat's top) projects into that frame unoccluded: whether a
    seat is free can only be seen when the seat is."""

    def __init__(self, gt_events: list, chair_class: str = "chair") -> None:
        self.events = list(gt_events)
        self.chair_class = chair_class
        self.links = IdLinks()
        self.frame_ts: list[int] = []
        self.back_in_view: dict[int, int | None] = {i: None for i in range(len(self.events))}
        self.removed_at: dict[int, int | None] = {i: None for i in range(len(self.events))}
        self.block_objects: list[list[ObjectState]] = []
        self.seat_checks: list[tuple[list[SeatAnswer], list[SeatAnswer], set[int]]] = []
        self.seat_blocks_checked: list[int] = []
        self.removal_events: list[tuple[int, int]] = []  # (block, output id) of every "removed" event
        self.gt_seen: set[int] = set()  # GT object ids ever in an instance image
        self.outputs_seen: set[int] = set()

    def add_block(self, out: BlockOutput, gt_frames: list[GroundTruthFrame]) -> None:
        for f, ids in zip(gt_frames, out.instance_ids):
            gt_ids = f.instance_ids
            if f.objects:  # a noisy segmenter's false-positive blobs carry ids that are no GT object
                known = np.array(sorted(o.object_id for o in f.objects), dtype=np.int64)
                present = np.flatnonzero(np.bincount(gt_ids.ravel()))
                if not np.isin(present[present > 0], known).all():
                    gt_ids = np.where(np.isin(gt_ids, known), gt_ids, 0)
                self.gt_seen.update(int(v) for v in np.flatnonzero(np.bincount(gt_ids.ravel())) if v > 0)
            if ids is not None:
                self.outputs_seen.update(int(v) for v in np.flatnonzero(np.bincount(ids.ravel())) if v > 0)
            self.links.add_frame(ids, gt_ids)
            self.frame_ts.append(f.timestamp_ns)
        for i, e in enumerate(self.events):
            place = _old_place(e)
            if (self.back_in_view[i] is None and place is not None and out.frame_ts[-1] >= e.timestamp_ns
                    and any(_in_view(place, f) for f in gt_frames if f.timestamp_ns >= e.timestamp_ns)):
                self.back_in_view[i] = out.block_index
        self.block_objects.append((out.block_index, out.frame_ts[-1], out.objects))
        self.removal_events += [(out.block_index, e.object_id) for e in out.events if e.kind == "removed"]
        last = gt_frames[-1]
        seat_at = {st.seat_id: st.position for st in last.seats}
        visible = {o.object_id for o in last.objects if o.class_name == self.chair_class and o.state == "RECENT"
                   and o.object_id in seat_at and _in_view(np.asarray(seat_at[o.object_id]), last)}
        if visible:
            self.seat_checks.append((out.seats, last.seats, visible))
            self.seat_blocks_checked.append(out.block_index)

    def score(self) -> SyntheticScore:
        links = self.links
        changed = {e.object_id for e in self.events}
        static = sorted({g for g in links.outputs_of if g not in changed})
        changes = []
        for i, e in enumerate(self.events):
            n_before = sum(1 for ts in self.frame_ts if ts < e.timestamp_ns)
            old_ids = links.output_for(e.object_id, range(0, n_before))
            removed = None
            for block_index, last_ts, objects in self.block_objects:
                if last_ts >= e.timestamp_ns and any(state_of(objects, o) == "REMOVED" for o in old_ids):
                    removed = block_index
                    break
            new_ids = (links.output_for(e.object_id, range(n_before, len(self.frame_ts)))
                       if e.kind == "moved" else set())
            final = self.block_objects[-1][2] if self.block_objects else []
            alive = any(state_of(final, o) not in (None, "REMOVED") for o in new_ids)
            changes.append(ChangeOutcome(e.object_id, e.kind, old_ids, self.back_in_view[i], removed, new_ids, alive))
        one_to_one = {o: next(iter(g)) for o, g in links.gts_of.items() if len(g) == 1}
        counts = [seat_block_counts(ours, gt, vis, one_to_one) for ours, gt, vis in self.seat_checks]
        failed = [b for b, c in zip(self.seat_blocks_checked, counts) if not c.agrees]
        # a "removed" event for an id whose only GT object never changed (a static chair, the table)
        false = [(b, o, next(iter(links.gts_of[o]))) for b, o in self.removal_events
                 if len(links.gts_of.get(o, ())) == 1 and next(iter(links.gts_of[o])) not in changed]
        return SyntheticScore(links.id_switches(static), links.merges(), changes, len(self.seat_checks),
                              sum(c.agrees for c in counts), failed, sum(c.free_called for c in counts),
                              sum(c.free_called_right for c in counts), sum(c.free_gt for c in counts),
                              sum(c.free_found for c in counts), false_removals=false,
                              gt_objects=len(self.gt_seen), gt_objects_found=len(self.gt_seen & set(links.outputs_of)),
                              unlinked_outputs=len(self.outputs_seen - set(links.gts_of)),
                              seat_chairs=sum(c.chairs for c in counts),
                              seat_chairs_right=sum(c.chairs_right for c in counts))


def score_pipeline_on_recording(path, pipeline, progress: bool = False) -> tuple[SyntheticScore, list[dict]]:
    """Feed a synthetic recording (FrameSource) through a Pipeline and score it; also returns each block's
    diagnostics. Memory stays bounded: GT frames are kept only until their block's result arrives."""
    from data_schemas.frames import FrameSource

    from scenevggt.geometry.sensor_depth import depth_at_colour

    gt = read_timeline(path, GROUND_TRUTH_TOPICS)
    objects, seats = gt.objects_by_time(), gt.seats_by_time()
    scorer = SyntheticScorer(gt.events)
    pending: dict[int, GroundTruthFrame] = {}
    diagnostics: list[dict] = []

    def consume(result) -> None:
        ts = [f.timestamp_ns for f in result.frames]
        out = BlockOutput(result.block_index, ts, [f.instance_ids for f in result.frames], result.objects,
                          result.seats, result.events)
        scorer.add_block(out, [pending.pop(t) for t in ts])
        diagnostics.append(dict(result.diagnostics))

    source = FrameSource(path, undistort=True)

    def kept(frames):
        """Each frame, its ground truth kept until its block's result arrives."""
        for frame in frames:
            pending[frame.timestamp_ns] = GroundTruthFrame(
                frame.timestamp_ns, frame.instance_ids, frame.gt_T_world_camera, frame.intrinsics,
                depth_at_colour(frame), objects.get(frame.timestamp_ns, []), seats.get(frame.timestamp_ns, []))
            yield frame

    with announced(pipeline, source) as frames:  # the backend tracks the next block meanwhile
        if progress:
            from converters.progress import progress_iter

            frames = progress_iter(frames, len(source), "pipeline")  # draws on a terminal only
        drive(pipeline, kept(frames), consume)
    return scorer.score(), diagnostics
