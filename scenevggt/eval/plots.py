"""Pictures for people who would rather look: trajectory vs GT (top view), error over time, and the
object-state timeline. matplotlib with the Agg backend (no display needed)."""

from __future__ import annotations

import os

import numpy as np

from data_schemas.outputs import STATE_COLORS

from .ate import AteResult


def _top_view_axes(positions: np.ndarray) -> tuple[int, int]:
    """The two axes with the largest spread (camera worlds have y down, so usually x and z)."""
    spread = np.ptp(positions, axis=0) if len(positions) else np.ones(3)
    a, b = sorted(np.argsort(spread)[-2:])
    return int(a), int(b)


def plot_evaluation(path: str | os.PathLike, ate: AteResult, object_timeline: list[tuple[int, list]] | None = None,
                    title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 3 if object_timeline else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 4 * rows), constrained_layout=True)
    ref, est = ate.reference.positions, ate.estimate.positions
    i, j = _top_view_axes(ref)
    names = "xyz"
    ax = axes[0]
    ax.plot(ref[:, i], ref[:, j], "-", color="0.3", label="ground truth")
    ax.plot(est[:, i], est[:, j], "-", color="tab:blue", label=f"estimate ({ate.alignment.kind})")
    ax.set_xlabel(f"{names[i]} [m]")
    ax.set_ylabel(f"{names[j]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()
    ax.set_title(title or f"trajectory (top view), ATE RMSE {ate.stats['rmse']:.4f} m")
    ax = axes[1]
    t = ate.reference.timestamps - ate.reference.timestamps[0]
    ax.plot(t, ate.errors, color="tab:red")
    ax.axhline(ate.stats["rmse"], color="0.5", linestyle="--", label="RMSE")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("translation error [m]")
    ax.legend()
    if object_timeline:
        ax = axes[2]
        t0 = object_timeline[0][0]
        ids = sorted({o.object_id for _, objs in object_timeline for o in objs})
        row = {oid: k for k, oid in enumerate(ids)}
        times = [t for t, _ in object_timeline]
        widths = np.diff(times + [times[-1] + (times[-1] - times[0]) / max(len(times) - 1, 1)]) / 1e9
        labels = {}
        for (t, objs), w in zip(object_timeline, widths):
            for o in objs:
                ax.barh(row[o.object_id], w, left=(t - t0) / 1e9, color=STATE_COLORS.get(o.state, (0.5,) * 4)[:3],
                        height=0.8)
                labels[o.object_id] = f"#{o.object_id} {o.class_name}"
        ax.set_yticks(range(len(ids)), [labels[i] for i in ids])
        ax.set_xlabel("time [s]")
        ax.set_title("object states (green RECENT, amber RETAINED, red REMOVED)")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
