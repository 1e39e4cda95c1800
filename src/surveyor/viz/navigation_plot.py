"""A navigation run in one PNG: obstacles, the last costmap, the plans, the driven path and
footprint snapshots, with axes in metres and a scale bar.

The costmap is drawn in costmap_2d's spirit: lethal black, inscribed dark grey, inflated cost as
lighter greys, unknown pale blue. Plans are thin (the first solid, replans faint), the driven path
a thick line, footprints outlines every few seconds. matplotlib is imported when drawn (Agg).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from surveyor.viz.map_overlay import _add_scale_bar, _frame_view

PATH_COLOUR = "#d62728"
PLAN_COLOUR = "#1f77b4"
FOOTPRINT_COLOUR = "#ff7f0e"
SNAPSHOT_EVERY_S = 2.0


def _costmap_image(cm: Costmap) -> F64:
    c = cm.costs.astype(np.float64)
    rgb = np.ones((*cm.costs.shape, 3))
    shade = 1.0 - 0.6 * np.clip(c / INSCRIBED, 0, 1)
    rgb[:] = shade[..., None]
    rgb[cm.costs == INSCRIBED] = 0.35
    rgb[cm.costs == LETHAL] = 0.0
    rgb[cm.costs == NO_INFORMATION] = (0.85, 0.9, 1.0)
    return rgb


def plot_navigation(
    segments: F64,
    circles: F64,
    costmap: Costmap,
    plans: Sequence[F64],
    truth: F64,
    footprint: F64,
    goals: Sequence[F64],
    out_path: str | Path,
    title: str = "",
) -> None:
    """``truth`` (N, 4) t, x, y, yaw; ``plans`` (K, ≥2) each; ``footprint`` (M, 2)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    h, w = costmap.shape
    r = costmap.resolution
    x0, y0 = costmap.origin
    extent = (x0, x0 + w * r, y0, y0 + h * r)
    aspect = (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9)
    fig, ax = plt.subplots(figsize=(8.0, float(np.clip(8.0 * aspect, 3.0, 12.0))), dpi=110)
    ax.imshow(_costmap_image(costmap), origin="lower", extent=extent, interpolation="nearest")
    for s in np.asarray(segments).reshape(-1, 4):
        ax.plot([s[0], s[2]], [s[1], s[3]], color="k", lw=0.8)
    for cx, cy, cr in np.asarray(circles).reshape(-1, 3):
        ax.add_patch(Circle((cx, cy), cr, fc="none", ec="k", lw=0.6))
    for i, p in enumerate(plans):
        ax.plot(p[:, 0], p[:, 1], color=PLAN_COLOUR, lw=0.8, alpha=0.9 if i == 0 else 0.25)
    if len(truth):
        ax.plot(truth[:, 1], truth[:, 2], color=PATH_COLOUR, lw=1.8, label="driven")
        t = truth[:, 0]
        picks = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, SNAPSHOT_EVERY_S)))
        for k in np.append(picks[picks < len(t)], len(t) - 1):
            corners = se2.transform_points(truth[k, 1:4], footprint)
            ax.add_patch(Polygon(corners, closed=True, fc="none", ec=FOOTPRINT_COLOUR, lw=0.7))
        ax.plot(*truth[0, 1:3], "o", color="g", ms=5, label="start")
    for g in goals:
        ax.plot(g[0], g[1], "*", color="m", ms=10)
    _frame_view(ax, np.array([extent[0], extent[2]]), np.array([extent[1], extent[3]]))
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    _add_scale_bar(ax, extent[1] - extent[0], extent[3] - extent[2])
    fig.tight_layout()
    fig.savefig(out_path)
    plt.close(fig)
