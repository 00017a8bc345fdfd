"""The store of objects: ids, aliases after merges, bounded size, and point updates."""

from __future__ import annotations

import numpy as np

from .memory_object import RECENT, REMOVED, MemoryObject
from .point_cap import capped_union, seeded_rng


class ObjectMemory:
    """Global objects by id. Ids are never reused; a merged id resolves to the object that absorbed it."""

    def __init__(self, *, seed: int, max_points: int, max_medians: int, max_objects: int) -> None:
        self.seed = seed
        self.max_points = max_points
        self.max_medians = max_medians
        self.max_objects = max_objects
        self.objects: dict[int, MemoryObject] = {}
        self.aliases: dict[int, int] = {}
        self.next_id = 1

    def resolve(self, object_id: int) -> int:
        """The live id for an id handed out earlier (follows merges); 0 stays 0."""
        seen = set()
        while object_id in self.aliases and object_id not in seen:
            seen.add(object_id)
            object_id = self.aliases[object_id]
        return object_id

    def get(self, object_id: int) -> MemoryObject | None:
        return self.objects.get(self.resolve(object_id))

    def create(self, class_name: str, points: np.ndarray, medians: np.ndarray, first_seen_ns: int,
               last_seen_ns: int, block_index: int) -> MemoryObject:
        oid = self.next_id
        self.next_id += 1
        obj = MemoryObject(oid, class_name, np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32),
                           first_seen_ns, last_seen_ns, block_index)
        self.objects[oid] = obj
        self.add_observation(obj, points, medians, last_seen_ns, block_index)
        self._enforce_cap()
        return obj

    def add_observation(self, obj: MemoryObject, points: np.ndarray, medians: np.ndarray, seen_ns: int,
                        block_index: int) -> None:
        """New points and per-frame medians; the point set stays capped (deterministic, seeded)."""
        rng = seeded_rng(self.seed, obj.object_id, block_index)
        obj.points = capped_union(obj.points, np.asarray(points, np.float32), self.max_points, rng)
        med = np.asarray(medians, np.float32).reshape(-1, 3)
        obj.medians = np.concatenate([obj.medians, med])[-self.max_medians:]
        obj.last_seen_ns = max(obj.last_seen_ns, int(seen_ns))
        obj.last_seen_block = block_index
        obj.state, obj.confidence, obj.removed_ns = RECENT, 1.0, None

    def merge(self, keep_id: int, drop_id: int, block_index: int) -> None:
        """`drop` was the same object as `keep`: its points join, its id becomes an alias of `keep`."""
        keep, drop = self.objects[keep_id], self.objects.pop(drop_id)
        rng = seeded_rng(self.seed, keep_id, block_index, drop_id)
        keep.points = capped_union(keep.points, drop.points, self.max_points, rng)
        keep.medians = np.concatenate([keep.medians, drop.medians])[-self.max_medians:]
        keep.first_seen_ns = min(keep.first_seen_ns, drop.first_seen_ns)
        keep.last_seen_ns = max(keep.last_seen_ns, drop.last_seen_ns)
        keep.note_observed(drop.observed_frames)
        keep.vote_class(drop.class_votes)
        if drop.seat_top_seen_ns is not None:
            keep.seat_top_seen_ns = max(keep.seat_top_seen_ns or drop.seat_top_seen_ns, drop.seat_top_seen_ns)
        if drop.last_seen_block > keep.last_seen_block:
            keep.last_seen_block = drop.last_seen_block
            keep.state, keep.confidence = drop.state, drop.confidence
        self.aliases[drop_id] = keep_id
        for k, v in list(self.aliases.items()):
            if v == drop_id:
                self.aliases[k] = keep_id

    def live(self) -> list[MemoryObject]:
        return [o for _, o in sorted(self.objects.items())]

    def total_points(self) -> int:
        return int(sum(len(o.points) for o in self.objects.values()))

    def _enforce_cap(self) -> None:
        """Forget REMOVED objects first (oldest removal first), then the longest-unseen ones."""
        while len(self.objects) > self.max_objects:
            removed = [o for o in self.objects.values() if o.state == REMOVED]
            pool = removed or list(self.objects.values())
            victim = min(pool, key=lambda o: (o.removed_ns if o.removed_ns is not None else o.last_seen_ns,
                                              o.object_id))
            del self.objects[victim.object_id]
            self.aliases = {k: v for k, v in self.aliases.items() if v != victim.object_id}
