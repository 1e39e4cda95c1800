"""Two maps over each other after alignment: one PNG in A's grid axes (metres), scale bar.

Cells known in either map are light grey (unknown in both: white); occupied cells of A only are
blue, of B (resampled into A's grid under the transform) only orange, occupied in both dark
grey. matplotlib is imported when the figure is drawn, with the Agg backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.io.map_files import OccupancyMap
from surveyor.viz.map_overlay import _add_scale_bar, _figure_size, _frame_view, _map_axes

A_COLOUR = (0.12, 0.47, 0.71)  # matplotlib blue
B_COLOUR = (1.0, 0.5, 0.05)  # matplotlib orange
BOTH_COLOUR = (0.35, 0.35, 0.35)
KNOWN_COLOUR = (0.9, 0.9, 0.9)


def overlay_image(
    a: NDArray[np.float32], b_in_a: NDArray[np.float32], threshold: float
) -> NDArray[np.float64]:
    """``(H, W, 3)`` RGB of the two grids on the same cells (row 0 = bottom)."""
    occ_a = np.nan_to_num(a, nan=0.0) > threshold
    occ_b = np.nan_to_num(b_in_a, nan=0.0) > threshold
    rgb = np.ones((*a.shape, 3))
    rgb[np.isfinite(a) | np.isfinite(b_in_a)] = KNOWN_COLOUR
    rgb[occ_a & ~occ_b] = A_COLOUR
    rgb[occ_b & ~occ_a] = B_COLOUR
    rgb[occ_a & occ_b] = BOTH_COLOUR
    return rgb


def plot_map_comparison(
    out: str | Path,
    a: OccupancyMap,
    b_in_a: NDArray[np.float32],
    labels: tuple[str, str] = ("A", "B aligned"),
    title: str = "",
    threshold: float = 0.65,
    dpi: int = 120,
    max_inches: float = 9.0,
) -> Path:
    """Write the overlay of ``a`` and ``b_in_a`` (B resampled on A's cells) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    out = Path(out)
    ox, oy, _ = a.origin
    w, h = a.width * a.resolution, a.height * a.resolution
    size = _figure_size(w, h, max_inches, bool(title))
    fig = plt.figure(figsize=size, dpi=dpi)
    try:
        ax = _map_axes(fig, size, bool(title))
        ax.imshow(
            overlay_image(a.grid, b_in_a, threshold),
            origin="lower",
            extent=(ox, ox + w, oy, oy + h),
            interpolation="nearest",
        )
        _frame_view(ax, np.array([ox, oy]), np.array([ox + w, oy + h]))
        _add_scale_bar(ax, w, h)
        handles = [
            Patch(color=A_COLOUR, label=f"{labels[0]} only"),
            Patch(color=B_COLOUR, label=f"{labels[1]} only"),
            Patch(color=BOTH_COLOUR, label="occupied in both"),
            Patch(color=KNOWN_COLOUR, label="known"),
        ]
        ax.legend(handles=handles, fontsize=7, loc="upper left")
        if title:
            ax.set_title(title, fontsize=9)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=dpi, facecolor="white")
    finally:
        plt.close(fig)
    return out
