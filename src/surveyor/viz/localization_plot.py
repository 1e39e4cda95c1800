"""Localization on a known map: one PNG of the estimate, the ground truth and particle snapshots.

The map is drawn as :mod:`surveyor.viz.map_overlay` draws it (map_server greys, the map's grid
axes in metres, equal aspect, scale bar), with its helpers. Over it: particle snapshots as small
dots (a global initialisation spreads them over the free space, later ones cluster on the
robot), the ground truth as a wide pale band and the estimate as a thin line on top, so an
estimate that tracks the truth stays visible inside it.

matplotlib is imported when a figure is drawn (not at import), with the Agg backend, so the
library and the CLI work on machines without a display.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from surveyor.core.arrays import F64
from surveyor.io.map_files import OccupancyMap
from surveyor.viz.map_overlay import (
    _add_scale_bar,
    _draw_map,
    _figure_size,
    _frame_view,
    _map_axes,
    _view_box,
    to_grid_frame,
)

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.axes import Axes

ESTIMATE_COLOUR = "#d62728"
TRUTH_COLOUR = "#1f77b4"
TRUTH_ALPHA = 0.45
# Distinct from both lines and from the map's greys; snapshots past the fifth reuse them.
PARTICLE_COLOURS = ("#ff7f0e", "#9467bd", "#2ca02c", "#e377c2", "#8c564b")
PARTICLE_ALPHA = 0.7  # overlapping dots read as density


def _xy(poses: F64, what: str) -> F64:
    """The ``(N, 2)`` positions of ``(N, 3)`` x y yaw poses (an ``(N, 2)`` array is accepted)."""
    p = np.asarray(poses, dtype=np.float64)
    if p.size == 0:
        return np.zeros((0, 2))
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"{what} must be (N, 3) x y yaw poses, got shape {p.shape}")
    return p[:, :2]


def plot_localization(
    occupancy: OccupancyMap,
    trajectory: F64,
    truth: F64 | None,
    particle_snapshots: Sequence[tuple[str, F64]],
    path: str | Path,
    title: str = "",
    dpi: int = 120,
    max_inches: float = 9.0,
) -> None:
    """Write the PNG: ``trajectory`` (estimated poses), ``truth`` if given, and each
    ``(label, (K, 3) particles)`` snapshot, e.g. ``("t = 0 s (global)", particles)``.

    All poses are in the map (world) frame. Starts are circles, ends squares.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    snapshots = list(particle_snapshots)
    origin = occupancy.origin
    est = to_grid_frame(_xy(trajectory, "trajectory"), origin)
    gt = None if truth is None else to_grid_frame(_xy(truth, "truth"), origin)
    clouds = [(lbl, to_grid_frame(_xy(p, f"particles {lbl!r}"), origin)) for lbl, p in snapshots]
    lo, hi = _view_box(occupancy, [est, *([] if gt is None else [gt]), *(c for _, c in clouds)])
    w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    size = _figure_size(w, h, max_inches, bool(title))
    fig = plt.figure(figsize=size, dpi=dpi)
    try:
        ax = _map_axes(fig, size, bool(title))
        _draw_map(ax, occupancy)
        _draw_particles(ax, clouds)
        if gt is not None:
            _draw_line(ax, gt, "ground truth", TRUTH_COLOUR, width=3.2, alpha=TRUTH_ALPHA)
        _draw_line(ax, est, "estimate", ESTIMATE_COLOUR, width=1.2, alpha=1.0)
        _frame_view(ax, lo, hi)
        _add_scale_bar(ax, w, h)
        ax.legend(
            fontsize=8,
            loc="upper left",
            markerscale=3,  # particle dots are too small to read in the legend
            title="○ start  □ end",
            title_fontsize=7,
        )
        if title:
            ax.set_title(title, fontsize=9)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi, facecolor="white")
    finally:
        plt.close(fig)


def _draw_particles(ax: Axes, clouds: Sequence[tuple[str, F64]]) -> None:
    for i, (label, xy) in enumerate(clouds):
        colour = PARTICLE_COLOURS[i % len(PARTICLE_COLOURS)]
        ax.scatter(
            xy[:, 0], xy[:, 1], s=3, c=colour, lw=0, alpha=PARTICLE_ALPHA, label=label, zorder=1
        )


def _draw_line(ax: Axes, xy: F64, label: str, colour: str, width: float, alpha: float) -> None:
    """A path with its first and last known positions marked (circle, square)."""
    ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=width, alpha=alpha, label=label, zorder=2)
    known = xy[np.all(np.isfinite(xy), axis=1)]
    if len(known):
        ax.plot(*known[0], "o", color=colour, ms=6, mec="k", mew=0.6, zorder=3)
        ax.plot(*known[-1], "s", color=colour, ms=6, mec="k", mew=0.6, zorder=3)
