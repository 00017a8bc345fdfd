"""Evaluation against ground truth: ATE / RPE (evo's algorithms, our numpy), reconstruction, objects.

Pure algorithms here (no printing); file I/O in `trajectory_io.py`, plots in `plots.py`, the CLI in
`scenevggt.commands.eval`.
"""

from .alignment import Alignment, umeyama
from .ate import AteResult, RpeResult, compute_ate, compute_rpe
from .association import associate_trajectories
from .trajectory import Trajectory

__all__ = ["Alignment", "AteResult", "RpeResult", "Trajectory", "associate_trajectories", "compute_ate",
           "compute_rpe", "umeyama"]
