"""Seat answers as a person wants to hear them: "free chair 2.3 m ahead, 20 deg left"."""

from __future__ import annotations

from data_schemas.records import SeatAnswer

from .ego import describe_direction

_ORDER = {"free": 0, "occupied": 1, "unknown": 2}


def describe_seat(seat: SeatAnswer, ahead_deg: float = 10.0) -> str:
    where = ""
    if seat.distance_m is not None and seat.bearing_deg is not None:
        where = f" {seat.distance_m:.1f} m {describe_direction(seat.bearing_deg, ahead_deg)}"
    if seat.status == "free":
        return f"free {seat.class_name}{where}"
    if seat.status == "occupied":
        return f"occupied {seat.class_name}{where}"
    return f"{seat.class_name}{where}, not seen recently (state unknown)"


def describe_seats(seats: list[SeatAnswer], ahead_deg: float = 10.0) -> list[str]:
    """Free seats first, then occupied, then unknown; nearest first within each."""
    ordered = sorted(seats, key=lambda s: (_ORDER.get(s.status, 3), s.distance_m if s.distance_m is not None
                                           else float("inf"), s.seat_id))
    return [describe_seat(s, ahead_deg) for s in ordered]
