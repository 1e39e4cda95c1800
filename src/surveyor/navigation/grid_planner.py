"""Global planning on a costmap: A* and Dijkstra, cost-aware as Nav2's NavFn / Smac 2D.

The search runs on the 8-connected cell graph. Entering a cell of cost ``c`` over a step of
length ``d`` (one cell or √2 cells) costs ``d · (1 + cost_weight · c / 252)``, so the path trades
length against closeness to obstacles the way the inflation layer's gradient asks. ``INSCRIBED``
and ``LETHAL`` cells are impassable (the robot's centre there would touch an obstacle);
``NO_INFORMATION`` cells are passable, charged as the highest passable cost (252), only with
``allow_unknown``. A diagonal step may not cut the corner of an impassable cell.

:func:`distance_field` runs the same Dijkstra backwards from a goal over the whole map: the
cost-to-go of every cell, the obstacle-aware heuristic of :mod:`surveyor.navigation.hybrid_astar`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.core.errors import SurveyorError
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap

SQRT2 = math.sqrt(2.0)
MAX_PASSABLE = INSCRIBED - 1  # 252: the cost that normalises the traversal penalty


class PlanFailure(StrEnum):
    """Why a planner found no path."""

    START_OFF_MAP = "start off the map"
    START_IN_COLLISION = "start in collision"
    GOAL_OFF_MAP = "goal off the map"
    GOAL_IN_COLLISION = "goal in collision"
    NO_PATH = "no path"


class PlanningError(SurveyorError):
    """A plan cannot be made; ``reason`` says which check failed, the message says where."""

    def __init__(self, reason: PlanFailure, detail: str = "") -> None:
        self.reason = reason
        self.detail = detail
        super().__init__(reason.value + (f": {detail}" if detail else ""))


class GridPlannerOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # "astar" (octile-distance heuristic, fewer expansions) or "dijkstra" (no heuristic, as
    # NavFn); both return a path of the same, minimal cost.
    algorithm: Literal["astar", "dijkstra"] = "astar"
    # How much a cell's cost lengthens a step through it: d · (1 + cost_weight · cost / 252).
    # 0 gives the shortest path; larger values keep the path away from obstacles.
    cost_weight: float = Field(default=1.0, ge=0.0)
    # NO_INFORMATION cells passable (charged as cost 252), as Nav2's allow_unknown.
    allow_unknown: bool = True
    # Shortcut the staircase of cell centres with straight segments whose cells stay below
    # INSCRIBED and whose cost is no higher than the cells they replace, then resample.
    smooth: bool = True


@dataclass(slots=True)
class GridPath:
    points: F64  # (N, 2) world points: start, cell centres (or a smoothed polyline), goal
    length: float  # m, along the polyline
    cost: float  # the cost-weighted length of the grid path the planner minimised (m)
    expansions: int  # cells taken from the open list


# ---- numba kernels -------------------------------------------------------------------------


@njit(cache=True)
def heap_push(keys, vals, n, key, val):  # type: ignore[no-untyped-def]
    """Push onto the binary min-heap ``keys[:n]``/``vals[:n]``, growing it when full."""
    if n == keys.shape[0]:
        keys = np.concatenate((keys, np.empty_like(keys)))
        vals = np.concatenate((vals, np.empty_like(vals)))
    i = n
    keys[i] = key
    vals[i] = val
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        vals[p], vals[i] = vals[i], vals[p]
        i = p
    return keys, vals, n + 1


@njit(cache=True)
def heap_pop(keys, vals, n):  # type: ignore[no-untyped-def]
    """Pop the smallest key; returns (key, val, new size)."""
    key, val = keys[0], vals[0]
    n -= 1
    keys[0], vals[0] = keys[n], vals[n]
    i = 0
    while True:
        a = 2 * i + 1
        if a >= n:
            break
        b = a + 1
        c = b if b < n and keys[b] < keys[a] else a
        if keys[i] <= keys[c]:
            break
        keys[c], keys[i] = keys[i], keys[c]
        vals[c], vals[i] = vals[i], vals[c]
        i = c
    return key, val, n


@njit(cache=True)
def _factor(c, allow_unknown):  # type: ignore[no-untyped-def]
    """Traversal factor index: -1 if impassable, else the cost charged (0..252)."""
    if c < INSCRIBED:
        return c
    if c == NO_INFORMATION and allow_unknown:
        return MAX_PASSABLE
    return -1


@njit(cache=True)
def _search(costs, allow_unknown, weight, source, target, use_heuristic, reverse):  # type: ignore[no-untyped-def]
    """8-connected Dijkstra / A* from cell ``source`` (flat index) to ``target`` (-1: the
    whole map). ``reverse``: edge u→v is charged at u's cost (cost-to-go towards source).
    Returns g (cell units, inf unreached), parent (flat, -1), expansions."""
    h, w = costs.shape
    flat = costs.ravel()
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.uint8)
    keys = np.empty(1024)
    vals = np.empty(1024, np.int64)
    size = 0
    tx, ty = (target % w, target // w) if target >= 0 else (0, 0)
    g[source] = 0.0
    keys, vals, size = heap_push(keys, vals, size, 0.0, source)
    dxs = (1, -1, 0, 0, 1, 1, -1, -1)
    dys = (0, 0, 1, -1, 1, -1, 1, -1)
    expansions = 0
    while size > 0:
        _, u, size = heap_pop(keys, vals, size)
        if closed[u]:
            continue
        closed[u] = 1
        expansions += 1
        if u == target:
            break
        ux, uy = u % w, u // w
        cu = _factor(flat[u], allow_unknown)
        for k in range(8):
            vx, vy = ux + dxs[k], uy + dys[k]
            if vx < 0 or vy < 0 or vx >= w or vy >= h:
                continue
            v = vy * w + vx
            if closed[v]:
                continue
            cv = _factor(flat[v], allow_unknown)
            if cv < 0:
                continue
            d = 1.0
            if k >= 4:  # diagonal: both side cells passable (no corner cutting)
                if (
                    _factor(flat[uy * w + vx], allow_unknown) < 0
                    or _factor(flat[vy * w + ux], allow_unknown) < 0
                ):
                    continue
                d = SQRT2
            c = cu if reverse else cv
            gv = g[u] + d * (1.0 + weight * c / MAX_PASSABLE)
            if gv < g[v]:
                g[v] = gv
                parent[v] = u
                f = gv
                if use_heuristic:
                    ax, ay = abs(vx - tx), abs(vy - ty)
                    f += max(ax, ay) + (SQRT2 - 1.0) * min(ax, ay)
                keys, vals, size = heap_push(keys, vals, size, f, v)
    return g, parent, expansions


@njit(cache=True)
def _trace(parent, target, w):  # type: ignore[no-untyped-def]
    """Cells (ix, iy) from the source to ``target`` along ``parent``."""
    m = 0
    u = target
    while u >= 0:
        m += 1
        u = parent[u]
    out = np.empty((m, 2), np.int64)
    u = target
    for i in range(m - 1, -1, -1):
        out[i, 0], out[i, 1] = u % w, u // w
        u = parent[u]
    return out


@njit(cache=True)
def segment_cost(costs, allow_unknown, weight, x0, y0, x1, y1):  # type: ignore[no-untyped-def]
    """Cost-weighted length (cell units) of the straight segment between two points in cell
    coordinates, walking every cell it crosses; inf if one is impassable or off the map."""
    h, w = costs.shape
    ix, iy = int(math.floor(x0)), int(math.floor(y0))
    ex, ey = int(math.floor(x1)), int(math.floor(y1))
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    tdx = abs(1.0 / dx) if dx != 0 else np.inf
    tdy = abs(1.0 / dy) if dy != 0 else np.inf
    tmx = ((ix + 1 - x0) / dx if dx > 0 else (x0 - ix) / -dx) if dx != 0 else np.inf
    tmy = ((iy + 1 - y0) / dy if dy > 0 else (y0 - iy) / -dy) if dy != 0 else np.inf
    t = 0.0
    total = 0.0
    while True:
        if ix < 0 or iy < 0 or ix >= w or iy >= h:
            return np.inf
        c = _factor(costs[iy, ix], allow_unknown)
        if c < 0:
            return np.inf
        t_next = min(tmx, tmy, 1.0)
        total += (t_next - t) * length * (1.0 + weight * c / MAX_PASSABLE)
        if (ix == ex and iy == ey) or t_next >= 1.0:
            return total
        if tmx < tmy:
            ix += sx
            tmx += tdx
        else:
            iy += sy
            tmy += tdy
        t = t_next


@njit(cache=True)
def _shortcut(costs, allow_unknown, weight, pts):  # type: ignore[no-untyped-def]
    """Indices of ``pts`` (cell coordinates) kept by greedy shortcutting: from each kept point,
    the farthest next point whose straight segment is passable and no costlier than the
    polyline it replaces."""
    n = pts.shape[0]
    along = np.zeros(n)  # cost-weighted length of the polyline up to each point
    for i in range(1, n):
        along[i] = along[i - 1] + segment_cost(
            costs, allow_unknown, weight, pts[i - 1, 0], pts[i - 1, 1], pts[i, 0], pts[i, 1]
        )
    keep = np.zeros(n, np.int64)
    m = 1
    i = 0
    while i < n - 1:
        j = i + 1
        while j + 1 < n:
            c = segment_cost(
                costs, allow_unknown, weight, pts[i, 0], pts[i, 1], pts[j + 1, 0], pts[j + 1, 1]
            )
            if c > along[j + 1] - along[i] + 1e-9:
                break
            j += 1
        keep[m] = j
        m += 1
        i = j
    return keep[:m]


# ---- Python API ----------------------------------------------------------------------------


def _endpoint_cell(costmap: Costmap, xy: F64, allow_unknown: bool, which: str) -> int:
    """Flat index of the cell under ``xy``; PlanningError if off the map or impassable."""
    cell = costmap.world_to_cell(np.asarray(xy, np.float64)[:2])
    start = which == "start"
    if not costmap.inside(cell)[0]:
        reason = PlanFailure.START_OFF_MAP if start else PlanFailure.GOAL_OFF_MAP
        raise PlanningError(reason, f"({xy[0]:.3f}, {xy[1]:.3f}) m")
    ix, iy = int(cell[0, 0]), int(cell[0, 1])
    c = int(costmap.costs[iy, ix])
    if c >= INSCRIBED and not (c == NO_INFORMATION and allow_unknown):
        what = {LETHAL: "inside an obstacle", INSCRIBED: "within the inscribed radius"}.get(
            c, "in unknown space"
        )
        reason = PlanFailure.START_IN_COLLISION if start else PlanFailure.GOAL_IN_COLLISION
        raise PlanningError(reason, f"({xy[0]:.3f}, {xy[1]:.3f}) m is {what} (cost {c})")
    return iy * costmap.shape[1] + ix


def resample_polyline(points: F64, spacing: float) -> F64:
    """``points`` (N, 2) with every segment split so consecutive points are ≤ ``spacing``."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    pieces = np.maximum(1, np.ceil(lengths / spacing - 1e-9)).astype(np.int64)
    owner = np.repeat(np.arange(len(seg)), pieces)
    first = np.cumsum(pieces) - pieces
    frac = (np.arange(int(pieces.sum())) - first[owner]) / pieces[owner]
    out = points[owner] + seg[owner] * frac[:, None]
    return np.vstack([out, points[-1:]])


def plan_grid(
    costmap: Costmap, start: F64, goal: F64, options: GridPlannerOptions | None = None
) -> GridPath:
    """A cost-aware path from ``start`` to ``goal`` (world x, y; extra entries such as a yaw are
    ignored). Raises :class:`PlanningError` (start/goal off the map or in collision, no path)."""
    opt = options or GridPlannerOptions()
    start = np.asarray(start, np.float64)
    goal = np.asarray(goal, np.float64)
    s = _endpoint_cell(costmap, start, opt.allow_unknown, "start")
    t = _endpoint_cell(costmap, goal, opt.allow_unknown, "goal")
    g, parent, expansions = _search(
        costmap.costs,
        opt.allow_unknown,
        opt.cost_weight,
        s,
        t,
        opt.algorithm == "astar",
        False,
    )
    if not np.isfinite(g[t]):
        raise PlanningError(
            PlanFailure.NO_PATH,
            f"goal ({goal[0]:.3f}, {goal[1]:.3f}) m unreachable from "
            f"({start[0]:.3f}, {start[1]:.3f}) m after {expansions} expansions",
        )
    cells = _trace(parent, t, costmap.shape[1])
    points = costmap.cell_to_world(cells)
    if len(points) == 1:  # start and goal share a cell: the straight step between them
        points = np.vstack([points, points])
    points[0], points[-1] = start[:2], goal[:2]
    if opt.smooth and len(points) > 2:
        res = costmap.resolution
        local = (points - np.asarray(costmap.origin)) / res
        keep = _shortcut(costmap.costs, opt.allow_unknown, opt.cost_weight, local)
        points = resample_polyline(points[keep], res)
    seg = np.diff(points, axis=0)
    length = float(np.hypot(seg[:, 0], seg[:, 1]).sum())
    return GridPath(points, length, float(g[t]) * costmap.resolution, int(expansions))


def distance_field(
    costmap: Costmap, goal: F64, cost_weight: float = 0.0, allow_unknown: bool = True
) -> F64:
    """Cost-to-go (m) from every cell's centre to ``goal`` over the 8-connected grid, with the
    planner's step costs (``cost_weight`` 0: the obstacle-aware shortest distance); inf where
    the goal cannot be reached. (H, W), indexed ``[iy, ix]`` as the costmap."""
    t = _endpoint_cell(costmap, np.asarray(goal, np.float64), allow_unknown, "goal")
    g, _, _ = _search(costmap.costs, allow_unknown, cost_weight, t, -1, False, True)
    return (g * costmap.resolution).reshape(costmap.shape)


def downsample_costmap(costmap: Costmap, factor: int) -> Costmap:
    """A coarser costmap whose cell holds the lowest cost of its ``factor × factor`` block
    (optimistic: a passage one fine cell wide stays open, so a distance over it never
    overestimates the fine one by more than a coarse cell or so)."""
    if factor <= 1:
        return costmap
    h, w = costmap.shape
    hc, wc = -(-h // factor), -(-w // factor)
    padded = np.full((hc * factor, wc * factor), NO_INFORMATION, np.uint8)
    padded[:h, :w] = costmap.costs
    # Cells past the map's edge pad the last blocks as NO_INFORMATION.
    blocks = padded.reshape(hc, factor, wc, factor).min(axis=(1, 3))
    return Costmap(blocks, costmap.resolution * factor, costmap.origin)
