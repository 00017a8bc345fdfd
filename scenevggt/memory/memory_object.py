"""One object of the memory: what it is, where its points are, and what we believe about it now."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from data_schemas.records import RECENT, REMOVED, RETAINED, ObjectStateName

from .class_families import majority
from .robust_box import robust_box

__all__ = ["RECENT", "REMOVED", "RETAINED", "MemoryObject"]


@dataclass
class MemoryObject:
    object_id: int
    class_name: str
    points: np.ndarray  # float32 [P, 3] world, capped
    medians: np.ndarray  # float32 [M, 3] per-frame median points (bounded history) for re-identification
    first_seen_ns: int
    last_seen_ns: int
    last_seen_block: int
    state: ObjectStateName = RECENT
    confidence: float = 1.0
    removed_ns: int | None = None
    moved_to: int | None = None  # set once a "moved" event paired this (removed) object with a newcomer
    moved_from: int | None = None  # set on the newcomer of such a pair
    observed_frames: list[int] = field(default_factory=list)  # frame times it was observed (bounded, newest last)
    class_votes: dict[str, float] = field(default_factory=dict)  # summed mask scores per class it was seen as
    seat_top_seen_ns: int | None = None  # a seat: when its top was last seen unoccluded (semantics/seat_top.py)
    MAX_OBSERVED_FRAMES = 512

    def vote_class(self, votes: dict[str, float]) -> None:
        """Add observations' class votes; the object is what most of them say (a chair called "couch" in a few
        frames stays a chair; ties keep the current class)."""
        for name, v in votes.items():
            self.class_votes[name] = self.class_votes.get(name, 0.0) + float(v)
        self.class_name = majority(self.class_votes, self.class_name)

    def note_observed(self, timestamps: list[int]) -> None:
        """Remember when it was seen: two objects seen in the same frame are two objects (never merged)."""
        merged = sorted(set(self.observed_frames) | {int(t) for t in timestamps})
        self.observed_frames = merged[-self.MAX_OBSERVED_FRAMES:]

    def co_observed(self, other: "MemoryObject") -> bool:
        return not set(self.observed_frames).isdisjoint(other.observed_frames)

    def __setattr__(self, name: str, value: object) -> None:
        if name == "points":  # what is derived from the points is computed again (points are replaced, not edited)
            self.__dict__.pop("_derived", None)
        object.__setattr__(self, name, value)

    def _derive(self, key: object, compute: Callable[[], Any]) -> Any:
        """A value computed from the points once per point set: several steps of a block ask for each."""
        derived = self.__dict__.setdefault("_derived", {})
        if key not in derived:
            derived[key] = compute()
        return derived[key]

    @property
    def position(self) -> np.ndarray:
        """The paper's object location: the per-axis median over all of the object's points."""
        return self._derive("position", self._median).copy()

    def _median(self) -> np.ndarray:
        if len(self.points) == 0:
            return np.full(3, np.nan)
        return np.median(self.points, axis=0)

    def box(self, quantile: float) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box over the [q, 1-q] quantiles of the inlier points: bled-in background points and
        strays from a pose error do not inflate it."""
        lo, hi = self._derive(("box", float(quantile)), lambda: self._box(quantile))
        return lo.copy(), hi.copy()

    def _box(self, quantile: float) -> tuple[np.ndarray, np.ndarray]:
        if len(self.points) == 0:
            p = self._median()
            return p, p
        return robust_box(self.points, quantile)
