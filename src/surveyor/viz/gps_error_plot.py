"""``gps_error.png`` of ``surveyor eval gps``: the aligned trajectory over the GPS fixes, and the
horizontal error at each fix over time (mean and ±1σ band marked).

matplotlib is imported when the figure is drawn, with the Agg backend (no display needed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from surveyor.core.arrays import F64


def plot_gps_error(
    out: str | Path,
    gps_xy: F64,
    path_xy: F64,
    stamps: F64,
    errors: F64,
    title: str = "",
) -> Path:
    """Two panels: ``path_xy`` (east/north, aligned) over the fixes ``gps_xy``; ``errors`` (m)
    against ``stamps`` (s, shown from the first). Returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    fig, (ax_map, ax_err) = plt.subplots(
        1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.0, 1.2]}
    )
    try:
        ax_map.scatter(gps_xy[:, 0], gps_xy[:, 1], s=4, c="0.6", label="GPS fixes", zorder=1)
        ax_map.plot(path_xy[:, 0], path_xy[:, 1], lw=1.3, c="C0", label="trajectory", zorder=2)
        ax_map.set_aspect("equal", adjustable="datalim")
        ax_map.set_xlabel("east (m)")
        ax_map.set_ylabel("north (m)")
        ax_map.legend(fontsize=8, loc="best")
        ax_map.grid(alpha=0.3)
        t = stamps - stamps[0] if len(stamps) else stamps
        ax_err.plot(t, errors, lw=1.0, c="C0", label="horizontal error")
        if len(errors):
            mean, std = float(np.mean(errors)), float(np.std(errors))
            ax_err.axhline(mean, c="C1", lw=1.0, ls="--", label=f"mean {mean:.2f} m")
            ax_err.axhspan(max(mean - std, 0.0), mean + std, color="C1", alpha=0.12)
            ax_err.set_title(
                f"max {float(np.max(errors)):.2f} m, std {std:.2f} m, {len(errors)} fixes",
                fontsize=9,
            )
        ax_err.set_xlabel("time since the first matched fix (s)")
        ax_err.set_ylabel("horizontal error vs. GPS (m)")
        ax_err.set_ylim(bottom=0.0)
        ax_err.legend(fontsize=8, loc="upper left")
        ax_err.grid(alpha=0.3)
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    finally:
        plt.close(fig)
    return out
