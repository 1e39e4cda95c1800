"""Pictures of a 3D terrain map: a top-down height image and a perspective view of its occupied
cells, each coloured by height, with the trajectory drawn on top.

The images are computed with numpy (a height per ground cell; a z-buffered point splat for the
perspective) and only framed by matplotlib, so a map of millions of cells draws in about a
second.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def height_image(centers: F64, cell: float) -> tuple[F64, tuple[float, float]]:
    """The highest occupied point per ``cell`` × ``cell`` column (NaN where none), rows going
    north, and the (x, y) of the image's lower-left corner (a multiple of ``cell``)."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    if not len(c):
        return np.full((1, 1), np.nan), (0.0, 0.0)
    cells = np.floor(c[:, :2] / cell).astype(np.int64)  # aligned with the octree's cells
    first = cells.min(axis=0)
    lo = first * cell
    ij = cells - first
    w, h = int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1
    flat = np.full(w * h, -np.inf)
    np.maximum.at(flat, ij[:, 1] * w + ij[:, 0], c[:, 2])
    img = flat.reshape(h, w)
    img[~np.isfinite(img)] = np.nan
    return img, (float(lo[0]), float(lo[1]))


def _camera(centers: F64, azimuth: float, elevation: float) -> tuple[F64, F64, float]:
    """A camera looking at the cloud's middle from ``azimuth``/``elevation`` (rad): its rotation
    (rows: right, up, forward), position and distance."""
    mid = 0.5 * (centers.min(axis=0) + centers.max(axis=0))
    span = float(np.linalg.norm(centers.max(axis=0) - centers.min(axis=0))) or 1.0
    fwd = -np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    dist = 1.1 * span
    return np.stack([right, up, fwd]), mid - dist * fwd, dist


def perspective_image(
    centers: F64,
    values: F64,
    cell: float,
    size: tuple[int, int] = (1200, 800),
    azimuth: float = math.radians(-60.0),
    elevation: float = math.radians(35.0),
) -> tuple[F64, F64]:
    """A pinhole view of the points: per pixel the ``values`` of the nearest point (NaN where
    none) and its depth. Each point covers the pixels a ``cell``-sized cube would (1 to 6)."""
    w, h = size
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    out, depth_img = np.full((h, w), np.nan), np.full((h, w), np.nan)
    if not len(c):
        return out, depth_img
    rot, eye, dist = _camera(c, azimuth, elevation)
    cam = (c - eye) @ rot.T
    ahead = cam[:, 2] > 1e-3
    cam, vals = cam[ahead], np.asarray(values, dtype=np.float64)[ahead]
    f = 0.9 * w / 2 / 0.55  # the whole cloud fits about 80 % of the width
    u = np.round(w / 2 + f * cam[:, 0] / cam[:, 2]).astype(np.int64)
    v = np.round(h / 2 - f * cam[:, 1] / cam[:, 2]).astype(np.int64)
    side = np.clip(np.ceil(f * cell / cam[:, 2]), 1, 6).astype(np.int64)
    pix_parts, who_parts = [], []
    for k in np.unique(side):  # at most six sizes: one vectorised splat each
        idx = np.flatnonzero(side == k)
        for du in range(int(k)):
            for dv in range(int(k)):
                uu, vv = u[idx] + du, v[idx] + dv
                ok = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
                pix_parts.append(vv[ok] * w + uu[ok])
                who_parts.append(idx[ok])
    pix, who = np.concatenate(pix_parts), np.concatenate(who_parts)
    key = np.lexsort((cam[who, 2], pix))  # per pixel, the nearest point first
    pix, who = pix[key], who[key]
    first = np.ones(len(pix), bool)
    first[1:] = pix[1:] != pix[:-1]
    out.reshape(-1)[pix[first]] = vals[who[first]]
    depth_img.reshape(-1)[pix[first]] = cam[who[first], 2]
    return out, depth_img


def plot_terrain_views(
    top_png: str | Path,
    perspective_png: str | Path,
    centers: F64,
    cell: float,
    trajectory_xyz: F64 | None = None,
    title: str = "",
    dpi: int = 110,
) -> tuple[Path, Path]:
    """Write the top-down height image and the perspective view of the occupied ``centers``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    traj = None if trajectory_xyz is None else np.asarray(trajectory_xyz).reshape(-1, 3)
    z_lo, z_hi = _height_range(c)
    img, (x0, y0) = height_image(c, cell)
    h, w = img.shape
    fig, ax = plt.subplots(figsize=(min(12.0, 4 + w / 80), min(10.0, 3 + h / 80)), dpi=dpi)
    try:
        ext = (x0, x0 + w * cell, y0, y0 + h * cell)
        shown = ax.imshow(img, origin="lower", extent=ext, cmap="viridis", vmin=z_lo, vmax=z_hi)
        if traj is not None and len(traj):
            ax.plot(traj[:, 0], traj[:, 1], "-", color="#d62728", lw=1.2, label="trajectory")
            ax.legend(loc="upper right")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.set_title(title or "terrain height (highest occupied cell)")
        fig.colorbar(shown, ax=ax, label="height (m)", shrink=0.8)
        fig.tight_layout()
        fig.savefig(top_png, facecolor="white")
    finally:
        plt.close(fig)
    path = np.empty((0, 3)) if traj is None else _dense(traj, cell / 2)
    pts = np.vstack([c, path])
    vals = np.concatenate([c[:, 2], np.full(len(path), np.inf)])
    view, depth = perspective_image(pts, vals, cell)
    rgb = _colour(view, depth, z_lo, z_hi)
    fig = plt.figure(figsize=(view.shape[1] / dpi, view.shape[0] / dpi), dpi=dpi)
    try:
        ax = fig.add_axes((0, 0, 1, 1))
        ax.imshow(rgb)
        ax.set_axis_off()
        fig.savefig(perspective_png, facecolor="white")
    finally:
        plt.close(fig)
    return Path(top_png), Path(perspective_png)


def _dense(path: F64, step: float) -> F64:
    """The polyline resampled every ``step`` m (a path drawn as a line, not dots)."""
    if len(path) < 2:
        return path
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    t = np.arange(0.0, s[-1], step)
    return np.column_stack([np.interp(t, s, path[:, k]) for k in range(3)])


def _height_range(c: F64) -> tuple[float, float]:
    """The colour scale: the 1st to 99th height percentile (a few stray cells do not flatten
    the rest)."""
    if not len(c):
        return 0.0, 1.0
    lo, hi = np.percentile(c[:, 2], [1.0, 99.0])
    return float(lo), float(max(hi, lo + 0.1))


def _colour(view: F64, depth: F64, z_lo: float, z_hi: float) -> F64:
    """Height colours (viridis) darkened with distance, the trajectory (``inf`` values) red,
    white background."""
    from matplotlib import colormaps

    rgb = np.ones((*view.shape, 3))
    drawn = ~np.isnan(view)
    path = drawn & np.isinf(view)
    cells = drawn & ~path
    t = np.clip((view[cells] - z_lo) / (z_hi - z_lo), 0.0, 1.0)
    d = depth[cells]
    near, far = float(d.min()) if len(d) else 0.0, float(d.max()) if len(d) else 1.0
    dim = 1.0 - 0.45 * (d - near) / max(far - near, 1e-9)
    rgb[cells] = colormaps["viridis"](t)[:, :3] * dim[:, None]
    rgb[path] = (0.84, 0.15, 0.16)
    return rgb
