"""The two free-seat rates a user must tell apart, in one place for every scorer that counts them.

Precision is safety (of the seats we call free, how many are a free chair: a phantom or occupied one sends a
person to sit where they cannot); recall is usefulness (of the free chairs in view, how many we find).
"""

from __future__ import annotations


class FreeSeatRates:
    """Mixin for a dataclass with `seat_free_called`, `seat_free_called_right`, `seat_free_gt`, `seat_free_found`."""

    seat_free_called: int
    seat_free_called_right: int
    seat_free_gt: int
    seat_free_found: int

    @property
    def seat_free_precision(self) -> float | None:
        """Safety: of the seats called free, the share that are a free ground-truth chair (None: none called)."""
        return self.seat_free_called_right / self.seat_free_called if self.seat_free_called else None

    @property
    def seat_free_recall(self) -> float | None:
        """Usefulness: of the free ground-truth chairs in view, the share called free (None: none in view)."""
        return self.seat_free_found / self.seat_free_gt if self.seat_free_gt else None
