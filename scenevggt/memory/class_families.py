"""Classes a real segmenter confuses with each other (chair <-> couch, backpack <-> handbag) form one family.

Why: an instance segmenter labels the same chair "couch" in a few frames. If tracking, re-identification
and the "seen by a same-class mask" test demanded the exact label, each such frame would found a phantom
couch at the chair's place (an ID switch, later a false removal) or count as a miss of the chair. So these
tests compare families, and an object's reported class is the one most of its observations voted for.
"""

from __future__ import annotations

Families = tuple[tuple[str, ...], ...]

#: chair <-> couch and backpack <-> handbag: the confusions COCO-trained segmenters make in rooms
CONFUSABLE: Families = (("chair", "couch"), ("backpack", "handbag"))


def family(class_name: str, families: Families = CONFUSABLE) -> str:
    """The family's name (its members joined by '|'), or the class itself when it is in none."""
    for members in families:
        if class_name in members:
            return "|".join(members)
    return class_name


def compatible(a: str, b: str, families: Families = CONFUSABLE) -> bool:
    """Same class, or two classes of one family."""
    return a == b or family(a, families) == family(b, families)


def majority(votes: dict[str, float], fallback: str) -> str:
    """The class with most votes; ties keep `fallback` if it is among the best, else the first by name."""
    if not votes:
        return fallback
    best = max(votes.values())
    top = sorted(c for c, v in votes.items() if v == best)
    return fallback if fallback in top else top[0]
