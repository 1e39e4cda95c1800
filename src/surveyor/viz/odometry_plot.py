"""Odometry vs. GPS figure: trajectories over the GPS track (ENU) and error over time.

matplotlib is imported when a figure is drawn (not at import), with the Agg backend, so the
library and the CLI work on machines without a display.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from surveyor.core.arrays import F64


@dataclass(frozen=True, slots=True)
class PlotSeries:
    """One estimate: its whole path in ENU and its error at the GPS fixes."""

    path_xy: F64  # (N, 2) east/north, after the alignment used for the error
    error_stamps: F64  # (M,) s
    errors: F64  # (M,) m
    summary: str = ""  # e.g. "mean 2.5 m"


def plot_odometry(
    out: str | Path,
    gps_xy: F64,
    series: Mapping[str, PlotSeries],
    title: str = "",
    t0: float | None = None,
) -> Path:
    """Write a two-panel PNG: the paths over the GPS fixes, and each path's error over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    fig, (ax_map, ax_err) = plt.subplots(
        1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.1, 1.0]}
    )
    try:
        ax_map.scatter(gps_xy[:, 0], gps_xy[:, 1], s=4, c="0.6", label="GPS fixes", zorder=1)
        start = t0
        if start is None:
            stamps = [s.error_stamps[0] for s in series.values() if len(s.error_stamps)]
            start = min(stamps) if stamps else 0.0
        for name, s in series.items():
            label = f"{name} ({s.summary})" if s.summary else name
            ax_map.plot(s.path_xy[:, 0], s.path_xy[:, 1], lw=1.3, label=label, zorder=2)
            ax_err.plot(s.error_stamps - start, s.errors, lw=1.0, label=name)
        ax_map.set_aspect("equal", adjustable="datalim")
        ax_map.set_xlabel("east (m)")
        ax_map.set_ylabel("north (m)")
        ax_map.legend(fontsize=8, loc="best")
        ax_map.grid(alpha=0.3)
        ax_err.set_xlabel("time (s)")
        ax_err.set_ylabel("horizontal error vs. GPS (m)")
        ax_err.legend(fontsize=8, loc="upper left")
        ax_err.grid(alpha=0.3)
        if title:
            fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    finally:
        plt.close(fig)
    return out
