"""The batch summary: one row per input (status, error, every metric) and the mean of each metric."""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .task import TaskResult


def metric_names(results: list[TaskResult]) -> list[str]:
    names: list[str] = []
    for r in results:
        names += [k for k in r.metrics if k not in names]
    return names


def summarize(results: list[TaskResult]) -> dict[str, Any]:
    names = metric_names(results)
    means: dict[str, float | None] = {}
    for name in names:
        values = [r.metrics[name] for r in results if r.ok and r.metrics.get(name) is not None]
        means[name] = sum(values) / len(values) if values else None
    ok = [r for r in results if r.ok]
    ran = [r for r in results if r.status == "ok"]  # skipped rows took no time
    return {"inputs": [asdict(r) for r in results], "metrics": names, "mean": means,
            "mean_wall_s": sum(r.wall_s for r in ran) / len(ran) if ran else None,
            "passed": len(ok), "failed": len(results) - len(ok)}


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Atomic: a temp file beside it, renamed."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, path)


def _cell(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if float(value).is_integer() and abs(value) < 1e9:
        return str(int(value))
    return f"{value:.4g}"


def format_table(summary: dict[str, Any]) -> str:
    """Fixed-width text: name, status, frames, wall time, every metric; a mean row; errors last."""
    names = summary["metrics"]
    header = ["input", "status", "frames", "wall_s", *names]
    rows = [[r["name"], r["status"], str(r["frames"]), f"{r['wall_s']:.1f}",
             *(_cell(r["metrics"].get(n)) for n in names)] for r in summary["inputs"]]
    mean_wall = summary["mean_wall_s"]
    rows.append(["mean", f"{summary['passed']}/{summary['passed'] + summary['failed']} ok", "",
                 "-" if mean_wall is None else f"{mean_wall:.1f}", *(_cell(summary["mean"][n]) for n in names)])
    widths = [max(len(row[k]) for row in [header, *rows]) for k in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in [header, *rows]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.insert(len(lines) - 1, lines[1])
    for r in summary["inputs"]:
        if r["error"]:
            lines.append(f"{r['name']}: {r['status']}: {r['error']}")
    return "\n".join(lines)
