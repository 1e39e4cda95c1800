"""Trajectories drawn over an occupancy map: one PNG with a legend and a scale bar in metres.

The map is shown as map_server shows it (occupied black, free white, unknown grey, in-between
probabilities as shades), in the map's own grid axes: with a zero origin yaw (every map
``surveyor map`` writes) these are the world x/y in metres; with a rotated origin the paths are
rotated into the grid frame so they stay on the walls they were mapped with.

matplotlib is imported when a figure is drawn (not at import), with the Agg backend, so the
library and the CLI work on machines without a display.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.io.map_files import OccupancyMap

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

UNKNOWN_SHADE = 205 / 255  # map_saver's unknown grey
# matplotlib's default cycle minus grey, which would vanish on the unknown cells
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


@dataclass(frozen=True, slots=True)
class OverlayPath:
    label: str
    xy: F64  # (N, 2) positions in the map (world) frame, metres
    colour: str | None = None  # default: the next of COLOURS


@dataclass(frozen=True, slots=True)
class OverlayFigure:
    """The written PNG and where world points land on it (for checks and annotations)."""

    path: Path
    width: int  # pixels
    height: int
    world_to_display: F64  # (3, 3) affine: grid-frame metres → matplotlib display pixels

    def pixels(self, xy_world: F64, origin: tuple[float, float, float]) -> NDArray[np.int64]:
        """``(N, 2)`` world points → ``(N, 2)`` integer ``(column, row)`` of the PNG."""
        g = to_grid_frame(np.asarray(xy_world, dtype=np.float64).reshape(-1, 2), origin)
        d = np.column_stack([g, np.ones(len(g))]) @ self.world_to_display.T
        col = np.floor(d[:, 0])
        row = np.floor(self.height - d[:, 1])  # display y runs up, image rows down
        return np.column_stack([col, row]).astype(np.int64)


def to_grid_frame(xy: F64, origin: tuple[float, float, float]) -> F64:
    """World points in the map's grid axes (metres from the world origin, rotated by -yaw)."""
    yaw = origin[2]
    if yaw == 0.0:
        return xy
    c, s = math.cos(yaw), math.sin(yaw)
    ox, oy = origin[0], origin[1]
    p = xy - (ox, oy)
    return np.column_stack([c * p[:, 0] + s * p[:, 1] + ox, -s * p[:, 0] + c * p[:, 1] + oy])


def map_shades(occ: OccupancyMap) -> F64:
    """Grey level in [0, 1] per cell, row 0 = bottom: ``1 - p``, unknown as map_saver's grey."""
    g = occ.grid.astype(np.float64)
    return np.where(np.isfinite(g), 1.0 - np.nan_to_num(g), UNKNOWN_SHADE)


def nice_length(span: float) -> float:
    """A 1/2/5 × 10^k length close to a fifth of ``span`` (the scale bar)."""
    if not span > 0:
        return 1.0
    target = span / 5.0
    k = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= target:
            return m * 10**k
    return 10.0**k


def _fmt_length(length: float) -> str:
    if length >= 1.0:
        return f"{length:g} m"
    return f"{length * 100:g} cm"


def plot_map_overlay(
    out: str | Path,
    occ: OccupancyMap,
    paths: Sequence[OverlayPath],
    title: str = "",
    dpi: int = 120,
    max_inches: float = 9.0,
    line_width: float = 1.4,
) -> OverlayFigure:
    """Write the map with ``paths`` drawn over it; starts are circles, ends squares."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    grid_paths = [to_grid_frame(np.asarray(p.xy, dtype=np.float64), occ.origin) for p in paths]
    lo, hi = _view_box(occ, grid_paths)
    w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    size = _figure_size(w, h, max_inches, bool(title))
    fig = plt.figure(figsize=size, dpi=dpi)
    try:
        ax = _map_axes(fig, size, bool(title))
        _draw_map(ax, occ)
        _draw_paths(ax, paths, grid_paths, line_width)
        _frame_view(ax, lo, hi)
        _add_scale_bar(ax, w, h)
        if paths:
            ax.legend(fontsize=8, loc="upper left", title="○ start  □ end", title_fontsize=7)
        if title:
            ax.set_title(title, fontsize=9)
        fig.canvas.draw()  # fixes the equal-aspect box before the transform is read
        affine = np.array(ax.transData.get_affine().get_matrix(), dtype=np.float64)
        width, height = fig.canvas.get_width_height()
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi, facecolor="white")  # same dpi: display pixels = PNG pixels
    finally:
        plt.close(fig)
    return OverlayFigure(out, int(width), int(height), affine)


def _map_extent(occ: OccupancyMap) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` the map's cells cover, in its grid axes (metres)."""
    ox, oy, _ = occ.origin
    return ox, ox + occ.width * occ.resolution, oy, oy + occ.height * occ.resolution


def _view_box(occ: OccupancyMap, grid_paths: Sequence[F64]) -> tuple[F64, F64]:
    """Lower-left and upper-right corners of the view: the map and every path (odometry often
    drifts off the map), padded by 3 %."""
    x0, x1, y0, y1 = _map_extent(occ)
    lo = np.array([x0, y0])
    hi = np.array([x1, y1])
    for g in grid_paths:
        ok = g[np.all(np.isfinite(g), axis=1)]
        if len(ok):
            lo, hi = np.minimum(lo, ok.min(axis=0)), np.maximum(hi, ok.max(axis=0))
    pad = 0.03 * float(max(hi - lo))
    return lo - pad, hi + pad


def _figure_size(w: float, h: float, max_inches: float, titled: bool) -> tuple[float, float]:
    """Inches for a ``w`` × ``h`` m view whose longer side gets ``max_inches`` (at least 3),
    plus the margins :func:`_map_axes` leaves for the tick labels and a title."""
    scale = max_inches / max(w, h)
    return (max(w * scale, 3.0) + 0.95, max(h * scale, 3.0) + (1.05 if titled else 0.75))


def _map_axes(fig: Figure, size: tuple[float, float], titled: bool) -> Axes:
    """The axes, placed with margins in inches so tick labels fit whatever the map's aspect."""
    left, right, bottom, top = 0.75, 0.2, 0.55, (0.5 if titled else 0.2)
    fw, fh = size
    ax = fig.add_axes((left / fw, bottom / fh, 1 - (left + right) / fw, 1 - (bottom + top) / fh))
    ax.set_facecolor((UNKNOWN_SHADE,) * 3)
    return ax


def _draw_map(ax: Axes, occ: OccupancyMap) -> None:
    ax.imshow(
        map_shades(occ),
        cmap="gray",
        vmin=0.0,
        vmax=1.0,
        origin="lower",  # grid row 0 is the bottom (min y)
        extent=_map_extent(occ),
        interpolation="nearest",
        zorder=0,
    )


def _draw_paths(
    ax: Axes, paths: Sequence[OverlayPath], grid_paths: Sequence[F64], line_width: float
) -> None:
    """Each path as a line with its start (circle) and end (square) marked."""
    for i, (p, g) in enumerate(zip(paths, grid_paths, strict=True)):
        colour = p.colour or COLOURS[i % len(COLOURS)]
        ax.plot(g[:, 0], g[:, 1], "-", color=colour, lw=line_width, label=p.label, zorder=2)
        if len(g):
            ax.plot(*g[0], "o", color=colour, ms=6, mec="k", mew=0.6, zorder=3)
            ax.plot(*g[-1], "s", color=colour, ms=6, mec="k", mew=0.6, zorder=3)


def _frame_view(ax: Axes, lo: F64, hi: F64) -> None:
    """Limits to the view box, equal scales on both axes, axis labels in metres."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)


def _add_scale_bar(ax: Axes, w: float, h: float) -> None:
    """A 1/2/5 × 10^k scale bar, lower right, about a fifth of the view's width ``w``."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    bar = nice_length(w)
    ax.add_artist(
        AnchoredSizeBar(
            ax.transData,
            bar,
            _fmt_length(bar),
            "lower right",
            pad=0.5,
            sep=4,
            color="k",
            frameon=True,
            size_vertical=max(h, w) / 250,
            fontproperties={"size": 8},
        )  # fmt: skip
    )
