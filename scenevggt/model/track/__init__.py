"""Point tracking pieces of VGGT's track head: sampling, correlation pyramid, update transformer, tracker."""

from .tracker import Tracker

__all__ = ["Tracker"]
