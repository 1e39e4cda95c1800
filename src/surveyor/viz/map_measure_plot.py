"""The measurements of a map drawn over it: wall segments with their lengths, boxes with their
dimensions, room sizes, tape measures; axes in metres and a scale bar (``map_overlay``'s)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from surveyor.eval.map_measure import MapMeasurement, TapeMeasure
from surveyor.io.map_files import OccupancyMap
from surveyor.viz.map_overlay import (
    _add_scale_bar,
    _draw_map,
    _figure_size,
    _frame_view,
    _map_axes,
    _map_extent,
    to_grid_frame,
)

WALL, BOX, ROOM, TAPE = "#1f77b4", "#d62728", "#2ca02c", "#9467bd"


def plot_map_measure(
    out: str | Path,
    occ: OccupancyMap,
    m: MapMeasurement,
    tapes: Sequence[TapeMeasure] = (),
    title: str = "",
    label_walls_over: float = 1.0,
    dpi: int = 120,
    max_inches: float = 11.0,
) -> Path:
    """Write the annotated PNG; wall segments of ``label_walls_over`` m or more get a label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    x0, x1, y0, y1 = _map_extent(occ)
    w, h = x1 - x0, y1 - y0
    size = _figure_size(w, h, max_inches, bool(title))
    fig = plt.figure(figsize=size, dpi=dpi)
    g = lambda xy: to_grid_frame(np.asarray(xy, dtype=np.float64).reshape(-1, 2), occ.origin)  # noqa: E731
    try:
        ax = _map_axes(fig, size, bool(title))
        _draw_map(ax, occ)
        for s in m.segments:
            p = g([s.start, s.end])
            ax.plot(p[:, 0], p[:, 1], "-", color=WALL, lw=1.2, alpha=0.8, zorder=2)
            if s.length >= label_walls_over:
                mid = p.mean(axis=0)
                ax.annotate(f"{s.length:.2f}", mid, fontsize=5, color=WALL, zorder=4)
        for b in m.boxes:
            c, s_ = math.cos(b.yaw - occ.origin[2]), math.sin(b.yaw - occ.origin[2])
            half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * (b.width, b.depth) / 2
            centre = g(b.centre)[0]
            p = centre + half @ np.array([[c, s_], [-s_, c]])
            ax.plot(p[:, 0], p[:, 1], "-", color=BOX, lw=1.0, zorder=3)
            ax.annotate(f"{b.width:.2f}×{b.depth:.2f}", centre, fontsize=5, color=BOX, zorder=4)
        for r in m.rooms:
            ax.annotate(
                f"{r.length:.2f} × {r.width:.2f} m",
                g(r.centre)[0],
                fontsize=7,
                color=ROOM,
                ha="center",
                weight="bold",
                zorder=4,
            )
        for t in tapes:
            ends = [e for e in (t.hit_back, t.hit_ahead) if e is not None]
            if len(ends) == 2:
                p = g(ends)
                ax.plot(p[:, 0], p[:, 1], "-|", color=TAPE, lw=1.4, ms=6, zorder=5)
                label = f"{t.span:.3f} m"
                ax.annotate(label, p.mean(axis=0), fontsize=7, color=TAPE, zorder=6)
            ax.plot(*g(t.a)[0], "o", color=TAPE, ms=3, zorder=6)
        pad = 0.03 * max(w, h)
        _frame_view(ax, np.array([x0 - pad, y0 - pad]), np.array([x1 + pad, y1 + pad]))
        _add_scale_bar(ax, w, h)
        legend = [
            plt.Line2D([], [], color=WALL, label=f"walls ({len(m.segments)}), m"),
            plt.Line2D([], [], color=BOX, label=f"boxes ({len(m.boxes)}), width × depth m"),
            plt.Line2D([], [], color=ROOM, label=f"rooms ({len(m.rooms)})"),
        ]
        if tapes:
            legend.append(plt.Line2D([], [], color=TAPE, label="tape: free span"))
        ax.legend(handles=legend, fontsize=7, loc="upper left")
        if title:
            ax.set_title(title, fontsize=9)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi, facecolor="white")
    finally:
        plt.close(fig)
    return out
