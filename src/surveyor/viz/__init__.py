"""Figures: maps and trajectories, odometry comparisons (matplotlib, imported lazily).

Trajectories over an occupancy map (PNG with legend and scale bar), localization on a known map
(estimate, ground truth, particle snapshots), odometry vs. GPS figures.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "OverlayPath": "map_overlay",
    "plot_map_overlay": "map_overlay",
    "plot_localization": "localization_plot",
    "PlotSeries": "odometry_plot",
    "plot_odometry": "odometry_plot",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
