"""The obstacle layer: obstacles marked from range scans and cleared along their beams (Nav2's).

Each update first *clears*: every beam frees the cells it passed through, from
``raytrace_min_range`` to its return or to ``raytrace_max_range``, whichever is nearer; the cell
of the return itself is not cleared. Beams without a return (``no_return``) clear their whole
length up to ``raytrace_max_range``. Then it *marks*: each return between
``obstacle_min_range`` and ``obstacle_max_range`` of the sensor makes its cell ``LETHAL``.
Clearing before marking keeps every obstacle seen in this scan, as Nav2 does. Beams are
clipped to the map (a sensor off the map still clears the part of its beams on the map) and
traced through every cell they cross (Amanatides & Woo). Nav2's Bresenham line between the
*cells* of the ends strays up to a cell from the beam: it frees cells no beam crossed and
misses some that one did, which leaves stale obstacles behind after a wall is gone.

The layer holds its own grid with the master costmap's geometry. Its cells no beam has seen
are ``NO_INFORMATION``: the layer has no opinion there, so the layered costmap keeps the static
map's cost (or its own default) — Nav2 gets the same effect by combining only the area each
update touched. On a rolling-window
(local) costmap, :meth:`ObstacleLayer.recentre` moves the window onto the robot by whole
cells, so the cells that stay inside keep their world position and their costs.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, model_validator

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, LETHAL, NO_INFORMATION, U8, Costmap
from surveyor.navigation.footprint import footprint_cells


class ObstacleLayerOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # returns farther than this from the sensor (m) mark nothing (too uncertain)
    obstacle_max_range: float = Field(2.5, gt=0.0, allow_inf_nan=False)
    # returns nearer than this (m) mark nothing (the robot's own body, sensor noise)
    obstacle_min_range: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    # beams clear free space up to this far from the sensor (m)
    raytrace_max_range: float = Field(3.0, gt=0.0, allow_inf_nan=False)
    # beams start clearing this far from the sensor (m)
    raytrace_min_range: float = Field(0.0, ge=0.0, allow_inf_nan=False)
    # whether this layer's scans mark obstacles / clear free space
    marking: bool = True
    clearing: bool = True

    @model_validator(mode="after")
    def _ordered(self) -> ObstacleLayerOptions:
        if self.obstacle_min_range > self.obstacle_max_range:
            raise ValueError("obstacle_min_range must not exceed obstacle_max_range")
        if self.raytrace_min_range > self.raytrace_max_range:
            raise ValueError("raytrace_min_range must not exceed raytrace_max_range")
        return self


@njit(cache=True)
def _clip_to_box(
    x0: float, y0: float, dx: float, dy: float, t0: float, t1: float, w: float, h: float
) -> tuple[float, float]:
    """Liang–Barsky: the part ``[t0, t1]`` of ``(x0, y0) + t·(dx, dy)`` inside ``[0, w) ×
    [0, h)``; empty when ``t0 > t1``."""
    inner = 1e-9
    for p, q in ((-dx, x0), (dx, w - inner - x0), (-dy, y0), (dy, h - inner - y0)):
        if p == 0.0:
            if q < 0.0:
                return 1.0, 0.0
        else:
            r = q / p
            if p < 0.0:
                t0 = max(t0, r)
            else:
                t1 = min(t1, r)
    return t0, t1


@njit(cache=True)
def _trace_clear(costs: U8, x0: float, y0: float, x1: float, y1: float, last: bool) -> None:
    """FREE every cell the segment (x0, y0)–(x1, y1) (cell units) crosses, in order; its end
    cell only when ``last`` (Amanatides & Woo's traversal)."""
    h, w = costs.shape
    ix, iy = int(np.floor(x0)), int(np.floor(y0))
    ex, ey = int(np.floor(x1)), int(np.floor(y1))
    dx, dy = x1 - x0, y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    # parameter t in [0, 1] at which the segment crosses the next column / row border
    t_x = ((ix + (sx > 0)) - x0) / dx if dx != 0.0 else np.inf
    t_y = ((iy + (sy > 0)) - y0) / dy if dy != 0.0 else np.inf
    step_x = abs(1.0 / dx) if dx != 0.0 else np.inf
    step_y = abs(1.0 / dy) if dy != 0.0 else np.inf
    nx, ny = abs(ex - ix), abs(ey - iy)  # borders to cross: the walk ends in the end cell
    for _ in range(nx + ny + 1):
        at_end = nx == 0 and ny == 0
        if at_end and not last:
            return
        if 0 <= ix < w and 0 <= iy < h:
            costs[iy, ix] = FREE
        if at_end:
            return
        if ny == 0 or (nx > 0 and t_x < t_y):
            ix += sx
            t_x += step_x
            nx -= 1
        else:
            iy += sy
            t_y += step_y
            ny -= 1


@njit(cache=True)
def _raytrace(
    costs: U8, ox: float, oy: float, ends: F64, no_return: np.ndarray, rmin: float, rmax: float
) -> None:
    """Clear the beams from ``(ox, oy)`` to ``ends`` ``(N, 2)``, all in cell units."""
    h, w = costs.shape
    for i in range(len(ends)):
        dx = ends[i, 0] - ox
        dy = ends[i, 1] - oy
        length = np.hypot(dx, dy)
        if length <= 0.0 or not np.isfinite(length):
            continue
        t0 = rmin / length
        t_far = rmax / length
        t1 = t_far if no_return[i] else min(1.0, t_far)
        hit_end = (not no_return[i]) and t_far >= 1.0  # the segment ends at the return
        c0, c1 = _clip_to_box(ox, oy, dx, dy, t0, t1, float(w), float(h))
        if c0 > c1:
            continue
        last = not (hit_end and c1 >= 1.0)  # the return's own cell stays
        _trace_clear(costs, ox + c0 * dx, oy + c0 * dy, ox + c1 * dx, oy + c1 * dy, last)


@njit(cache=True)
def _mark(
    costs: U8, ox: float, oy: float, ends: F64, no_return: np.ndarray, rmin: float, rmax: float
) -> None:
    h, w = costs.shape
    for i in range(len(ends)):
        if no_return[i]:
            continue
        r = np.hypot(ends[i, 0] - ox, ends[i, 1] - oy)
        if not (rmin <= r <= rmax):
            continue
        ix = int(np.floor(ends[i, 0]))
        iy = int(np.floor(ends[i, 1]))
        if 0 <= ix < w and 0 <= iy < h:
            costs[iy, ix] = LETHAL


def window_origin(centre: F64, shape: tuple[int, int], resolution: float) -> tuple[float, float]:
    """Origin of a window of ``shape`` (H, W) cells centred on ``centre`` (x, y)."""
    h, w = shape
    return (float(centre[0]) - 0.5 * w * resolution, float(centre[1]) - 0.5 * h * resolution)


def shift_window(costmap: Costmap, origin: tuple[float, float], fill: int) -> Costmap:
    """The costmap moved by whole cells so that its origin is the grid corner nearest
    ``origin``: cells that stay inside keep their costs at the same world place, the cells
    that enter get ``fill`` (Nav2's ``updateOrigin``)."""
    res = costmap.resolution
    sx = int(round((origin[0] - costmap.origin[0]) / res))
    sy = int(round((origin[1] - costmap.origin[1]) / res))
    if sx == 0 and sy == 0:
        return costmap.copy()
    h, w = costmap.shape
    out = np.full((h, w), fill, np.uint8)
    # new cell (ix, iy) is old cell (ix + sx, iy + sy)
    x0, x1 = max(0, -sx), min(w, w - sx)
    y0, y1 = max(0, -sy), min(h, h - sy)
    if x0 < x1 and y0 < y1:
        out[y0:y1, x0:x1] = costmap.costs[y0 + sy : y1 + sy, x0 + sx : x1 + sx]
    new_origin = (costmap.origin[0] + sx * res, costmap.origin[1] + sy * res)
    return Costmap(out, res, new_origin)


def disc_mask(costmap: Costmap, centre: F64, radius: float) -> np.ndarray:
    """``bool (H, W)``: cells whose centre lies within ``radius`` of ``centre`` (x, y)."""
    h, w = costmap.shape
    res = costmap.resolution
    xs = costmap.origin[0] + (np.arange(w) + 0.5) * res - float(centre[0])
    ys = costmap.origin[1] + (np.arange(h) + 0.5) * res - float(centre[1])
    return (ys[:, None] ** 2 + xs[None, :] ** 2) <= radius * radius


class ObstacleLayer:
    """Obstacles from scans on a grid with the geometry of ``like`` (its costs are not used)."""

    def __init__(self, like: Costmap, options: ObstacleLayerOptions | None = None) -> None:
        self.options = options or ObstacleLayerOptions()
        self.default = NO_INFORMATION  # not observed
        self.grid = Costmap(
            np.full(like.shape, self.default, np.uint8), like.resolution, like.origin
        )

    def update(self, endpoints: F64, origin: F64, no_return: np.ndarray | None = None) -> None:
        """One scan: beam ends ``(N, 2)`` and the sensor's position ``(2,)`` in the map frame;
        ``no_return`` ``bool (N,)`` marks the beams that saw nothing (their ends only give the
        direction)."""
        ends = np.asarray(endpoints, dtype=np.float64).reshape(-1, 2)
        o = np.asarray(origin, dtype=np.float64).reshape(-1)
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise ConfigError(f"the sensor origin must be a finite (x, y), got {origin}")
        if no_return is None:
            nr = np.zeros(len(ends), bool)
        else:
            nr = np.asarray(no_return, dtype=bool).reshape(-1)
            if nr.shape != (len(ends),):
                raise ConfigError(f"no_return must hold {len(ends)} flags, got {nr.shape}")
        keep = np.all(np.isfinite(ends), axis=1)
        ends, nr = ends[keep], nr[keep]
        g = self.grid
        res = g.resolution
        cells = np.ascontiguousarray((ends - np.asarray(g.origin)) / res)
        ox, oy = (o - np.asarray(g.origin)) / res
        opts = self.options
        if opts.clearing:
            rmin, rmax = opts.raytrace_min_range / res, opts.raytrace_max_range / res
            _raytrace(g.costs, ox, oy, cells, nr, rmin, rmax)
        if opts.marking:
            rmin, rmax = opts.obstacle_min_range / res, opts.obstacle_max_range / res
            _mark(g.costs, ox, oy, cells, nr, rmin, rmax)

    def recentre(self, centre: F64) -> None:
        """Move the window so that it is centred on ``centre`` (x, y)."""
        g = self.grid
        self.grid = shift_window(g, window_origin(centre, g.shape, g.resolution), self.default)

    def clear_footprint(self, pose: F64, footprint: F64) -> None:
        """Free the cells under the robot (it stands there, so nothing else does)."""
        cells = footprint_cells(self.grid, pose, footprint)
        cells = cells[self.grid.inside(cells)]
        self.grid.costs[cells[:, 1], cells[:, 0]] = FREE

    def reset(
        self, centre: F64 | None = None, radius: float = np.inf, outside: bool = False
    ) -> None:
        """Forget what was observed within ``radius`` of ``centre`` (or beyond it, with
        ``outside``); everything when no centre is given."""
        if centre is None:
            self.grid.costs[:] = self.default
            return
        mask = disc_mask(self.grid, centre, radius)
        self.grid.costs[~mask if outside else mask] = self.default
