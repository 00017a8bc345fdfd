"""Compare two replay outputs channel by channel, with tolerances (pure logic; the command prints)."""

from .compare import DiffReport, Tolerances, diff_files, diff_runs
from .run_data import RunData, load_run

__all__ = ["DiffReport", "RunData", "Tolerances", "diff_files", "diff_runs", "load_run"]
