"""Hybrid-A* for car-like robots (Dolgov, Thrun, Montemerlo & Diebel 2008), as Nav2's Smac
Hybrid-A* planner.

The search runs over continuous poses binned into a lattice of (x, y) cells and heading bins: a
pose reached again in an expanded bin is dropped, a cheaper one replaces the bin's pose. Each
expansion drives the motion primitives of the car (rear-axle reference): left arc, straight and
right arc at the minimum turning radius, forward and, when allowed, in reverse. An arc turns by
a whole number of heading bins and is at least √2 lattice cells long, so headings stay on the
bins and every step leaves its cell. Costs: length, × ``steer_penalty`` on arcs,
× ``steer_change_penalty`` when the arc flips side, × ``reverse_penalty`` in reverse,
+ ``switch_penalty`` per change of direction, × (1 + ``cost_weight`` · cost / 252) for the
costmap cost under the pose.

Heuristic: max(the Reeds-Shepp / Dubins length ignoring obstacles, within ``nonholonomic_window``
of the goal; the 2D cost-to-go with obstacles of :func:`grid_planner.distance_field` on a grid
coarsened to ``heuristic_resolution``). Every few expansions (more often near the goal) the
shortest Reeds-Shepp (or Dubins) path to the goal is tried and ends the search when free.

Collision (:mod:`surveyor.navigation.car_collision`): the footprint rectangle (``length`` ×
``width``, the rear axle ``rear_axle_offset`` from its back) collides when a cell under it has
cost ≥ ``collision_cost``; its cells relative to the pose's cell are precomputed per heading (4 ×
the heading bins), and a distance-to-obstacle transform skips the cells of every slab of the car
whose covering disc holds no obstacle. A ``circle`` footprint tests the centre cell against
INSCRIBED instead (the costmap's inflation carries the radius). Poses along a motion are tested
so far apart that two footprints in a row cover what the car sweeps between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.navigation.car_collision import (
    arc_free,
    clearance_transform,
    collides,
    footprint_cells,
    word_free,
)
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from surveyor.navigation.grid_planner import (
    MAX_PASSABLE,
    PlanFailure,
    PlanningError,
    distance_field,
    downsample_costmap,
    heap_pop,
    heap_push,
)
from surveyor.navigation.reeds_shepp import advance, sample_word, shortest


class HybridAStarOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    min_turning_radius: float = Field(default=5.0, gt=0.0)  # m, of the rear axle's path
    heading_bins: int = Field(default=72, ge=8)  # heading lattice (72: 5° bins)
    xy_resolution: float = Field(default=0.5, gt=0.0)  # m, the (x, y) lattice of the search
    allow_reverse: bool = True  # reverse primitives and Reeds-Shepp (else Dubins) expansions
    reverse_penalty: float = Field(default=2.0, ge=1.0)  # multiplies the length driven backwards
    switch_penalty: float = Field(default=2.0, ge=0.0)  # m added per change of direction (cusp)
    steer_penalty: float = Field(default=1.05, ge=1.0)  # multiplies the length of an arc
    # Multiplies the length of an arc that turns the other way than the previous arc.
    steer_change_penalty: float = Field(default=1.1, ge=1.0)
    cost_weight: float = Field(
        default=1.0, ge=0.0
    )  # step · (1 + w · cost / 252), as the 2D planner
    allow_unknown: bool = False  # NO_INFORMATION cells free for the footprint
    footprint: Literal["rectangle", "circle"] = "rectangle"
    length: float = Field(default=4.5, gt=0.0)  # m, footprint rectangle along the car
    width: float = Field(default=1.8, gt=0.0)  # m, across the car
    rear_axle_offset: float = Field(default=1.0, ge=0.0)  # m, from the rectangle's back
    collision_cost: int = Field(default=LETHAL, ge=1, le=NO_INFORMATION)  # rectangle threshold
    # The obstacle heuristic's grid (m); coarser is faster, a passage narrower than a cell may
    # look open (the heuristic stays optimistic).
    heuristic_resolution: float = Field(default=0.25, gt=0.0)
    nonholonomic_window: float = Field(default=30.0, ge=0.0)  # m from the goal: RS heuristic
    # An analytic expansion is tried every max(1, h / ratio) expansions (h in m).
    analytic_ratio: float = Field(default=3.5, gt=0.0)
    max_expansions: int = Field(default=200_000, ge=1)  # search budget


@dataclass(slots=True)
class HybridPath:
    poses: F64  # (N, 3) x, y, yaw, ≤ costmap resolution apart; first = start, last = goal
    directions: NDArray[np.int8]  # (N,) +1 forward / -1 reverse from each pose to the next
    length: float  # m driven (both directions)
    expansions: int  # poses taken from the open list
    analytic: bool  # the last stretch is the analytic Reeds-Shepp / Dubins expansion


# ---- search --------------------------------------------------------------------------------


@njit(cache=True)
def _grow(a):  # type: ignore[no-untyped-def]
    return np.concatenate((a, np.empty_like(a)))


@njit(cache=True)
def _heuristic(x, y, yaw, goal, field, fgeo, radius, reverse, window, bs, bl):  # type: ignore[no-untyped-def]
    """(max of the obstacle and the non-holonomic heuristic, the obstacle one); inf: the goal
    cannot be reached from the pose's cell."""
    fx = int(math.floor((x - fgeo[0]) / fgeo[2]))
    fy = int(math.floor((y - fgeo[1]) / fgeo[2]))
    if fx < 0 or fy < 0 or fx >= field.shape[1] or fy >= field.shape[0]:
        return np.inf, np.inf
    h2 = field[fy, fx]
    d = math.hypot(goal[0] - x, goal[1] - y)
    hn = d
    if d < window:
        hn = shortest(x, y, yaw, goal[0], goal[1], goal[2], radius, reverse, bs, bl)
    return max(h2, hn), h2


@njit(cache=True)
def _search(start, goal, prm, geo, fgeo, costs, clear, cells, starts, centres, field, lattice):  # type: ignore[no-untyped-def]
    """The Hybrid-A* loop. ``prm``: radius, step length, heading bin, reverse, reverse penalty,
    switch penalty, steer penalty, steer-change penalty, cost weight, allow unknown, window,
    analytic ratio, max expansions, collision test spacing. ``lattice``: origin x, y, cell, nx,
    ny, heading bins. Returns (status, last node, node arrays, analytic word, expansions)."""
    radius, step, hbin = prm[0], prm[1], prm[2]
    reverse, unk = prm[3] > 0, prm[9] > 0
    lox, loy, lres = lattice[0], lattice[1], lattice[2]
    lnx, lny, lnh = int(lattice[3]), int(lattice[4]), int(lattice[5])
    state_node = np.full(lnx * lny * lnh, -1, np.int32)
    closed = np.zeros(lnx * lny * lnh, np.uint8)
    cap = 1 << 14
    nx, ny, nw, ng = np.empty(cap), np.empty(cap), np.empty(cap), np.empty(cap)
    npar = np.empty(cap, np.int64)
    nsteer, ndir = np.empty(cap, np.int8), np.empty(cap, np.int8)
    nstate = np.empty(cap, np.int64)
    keys, vals = np.empty(cap), np.empty(cap, np.int64)
    bs, bl = np.zeros(5, np.int64), np.zeros(5)
    abs_, abl = np.zeros(5, np.int64), np.zeros(5)
    nx[0], ny[0], nw[0], ng[0], npar[0], nsteer[0], ndir[0] = (
        start[0],
        start[1],
        start[2],
        0.0,
        -1,
        0,
        1,
    )
    gx, gy = int(math.floor((goal[0] - lox) / lres)), int(math.floor((goal[1] - loy) / lres))
    gh = int(math.floor(goal[2] / hbin + 0.5)) % lnh
    goal_state = (gy * lnx + gx) * lnh + gh
    sx, sy = int(math.floor((start[0] - lox) / lres)), int(math.floor((start[1] - loy) / lres))
    s0 = (sy * lnx + sx) * lnh + int(math.floor(start[2] / hbin + 0.5)) % lnh
    nstate[0] = s0
    state_node[s0] = 0
    n_nodes = 1
    f0, _ = _heuristic(
        start[0], start[1], start[2], goal, field, fgeo, radius, reverse, prm[10], bs, bl
    )
    size = 0
    keys, vals, size = heap_push(keys, vals, size, f0, 0)
    expansions = 0
    since = 0
    while size > 0 and expansions < prm[12]:
        _, u, size = heap_pop(keys, vals, size)
        su = nstate[u]
        if closed[su] or state_node[su] != u:
            continue
        closed[su] = 1
        expansions += 1
        since += 1
        x, y, yaw = nx[u], ny[u], nw[u]
        _, h2 = _heuristic(x, y, yaw, goal, field, fgeo, radius, reverse, 0.0, bs, bl)
        at_goal = su == goal_state
        if at_goal or since >= max(1.0, h2 / prm[11]):
            since = 0
            ln = shortest(x, y, yaw, goal[0], goal[1], goal[2], radius, reverse, abs_, abl)
            if (not at_goal or ln <= 3.0 * step) and word_free(
                x,
                y,
                yaw,
                abs_,
                abl,
                radius,
                prm[13],
                geo,
                costs,
                clear,
                cells,
                starts,
                centres,
                unk,
            ):
                return (
                    0,
                    u,
                    nx[:n_nodes],
                    ny[:n_nodes],
                    nw[:n_nodes],
                    npar[:n_nodes],
                    nsteer[:n_nodes],
                    ndir[:n_nodes],
                    abs_,
                    abl,
                    expansions,
                )
            if at_goal:
                return (
                    1,
                    u,
                    nx[:n_nodes],
                    ny[:n_nodes],
                    nw[:n_nodes],
                    npar[:n_nodes],
                    nsteer[:n_nodes],
                    ndir[:n_nodes],
                    abs_,
                    abl,
                    expansions,
                )
        for d in (1, -1):
            if d < 0 and not reverse:
                continue
            for steer in (-1, 0, 1):
                cx, cy, cw = advance(x, y, yaw, steer, d * step, radius)
                ix, iy = int(math.floor((cx - lox) / lres)), int(math.floor((cy - loy) / lres))
                if ix < 0 or iy < 0 or ix >= lnx or iy >= lny:
                    continue
                sv = (iy * lnx + ix) * lnh + int(math.floor(cw / hbin + 0.5)) % lnh
                if closed[sv]:
                    continue
                cost = step
                if steer != 0:
                    cost *= prm[6]
                    if nsteer[u] == -steer:
                        cost *= prm[7]
                if d < 0:
                    cost *= prm[4]
                if u > 0 and d != ndir[u]:
                    cost += prm[5]
                hx = int(math.floor((cx - geo[0]) / geo[2]))
                hy = int(math.floor((cy - geo[1]) / geo[2]))
                c = costs[hy, hx] if 0 <= hx < costs.shape[1] and 0 <= hy < costs.shape[0] else 0
                cost *= 1.0 + prm[8] * min(int(c), MAX_PASSABLE) / MAX_PASSABLE
                gv = ng[u] + cost
                old = state_node[sv]
                if old >= 0 and ng[old] <= gv:
                    continue
                hv, _ = _heuristic(cx, cy, cw, goal, field, fgeo, radius, reverse, prm[10], bs, bl)
                if not np.isfinite(hv):
                    continue
                if not arc_free(
                    x,
                    y,
                    yaw,
                    steer,
                    d * step,
                    radius,
                    prm[13],
                    geo,
                    costs,
                    clear,
                    cells,
                    starts,
                    centres,
                    unk,
                ):
                    continue
                if n_nodes == nx.shape[0]:
                    nx, ny, nw, ng = _grow(nx), _grow(ny), _grow(nw), _grow(ng)
                    npar, nsteer, ndir, nstate = (
                        _grow(npar),
                        _grow(nsteer),
                        _grow(ndir),
                        _grow(nstate),
                    )
                v = n_nodes
                n_nodes += 1
                nx[v], ny[v], nw[v], ng[v] = cx, cy, cw, gv
                npar[v], nsteer[v], ndir[v], nstate[v] = u, steer, d, sv
                state_node[sv] = v
                keys, vals, size = heap_push(keys, vals, size, gv + hv, v)
    return (
        -1,
        -1,
        nx[:n_nodes],
        ny[:n_nodes],
        nw[:n_nodes],
        npar[:n_nodes],
        nsteer[:n_nodes],
        ndir[:n_nodes],
        abs_,
        abl,
        expansions,
    )


@njit(cache=True)
def _chain(last, npar, nsteer, ndir, step):  # type: ignore[no-untyped-def]
    """Steering signs and signed lengths of the primitives from the start node to ``last``."""
    m = 0
    u = last
    while npar[u] >= 0:
        m += 1
        u = npar[u]
    bs = np.empty(m, np.int64)
    bl = np.empty(m)
    u = last
    for i in range(m - 1, -1, -1):
        bs[i], bl[i] = nsteer[u], ndir[u] * step
        u = npar[u]
    return bs, bl


# ---- Python API ----------------------------------------------------------------------------


class HybridAStarPlanner:
    """Plans on one costmap; the distance-to-obstacle transform is computed once, the
    obstacle heuristic once per goal."""

    def __init__(self, costmap: Costmap, options: HybridAStarOptions | None = None) -> None:
        self.costmap = costmap
        self.options = opt = options or HybridAStarOptions()
        res = costmap.resolution
        radius = opt.min_turning_radius
        self.heading_bin = 2 * math.pi / opt.heading_bins
        turn = radius * self.heading_bin  # arc length of one heading bin
        self.step = turn * max(1, math.ceil(math.sqrt(2) * opt.xy_resolution / turn - 1e-9))
        circle = opt.footprint == "circle"
        cells, starts, centres, disc = footprint_cells(
            opt.length, opt.width, opt.rear_axle_offset, res, 4 * opt.heading_bins
        )
        if circle:
            self.clearance = np.zeros((1, 1), np.float32)
            self.check_step = res
        else:
            self.clearance = clearance_transform(
                costmap.costs, opt.collision_cost, opt.allow_unknown
            )
            # Two footprints a step apart cover what the car sweeps between them except slivers
            # at the corners, ρ·(step/R)²/8 thick for a corner ρ from the turning centre:
            # keep those within a quarter cell (the padding holds more), and the step within
            # half the footprint's width.
            rho = radius + math.hypot(
                max(opt.rear_axle_offset, opt.length - opt.rear_axle_offset), opt.width / 2
            )
            self.check_step = min(
                0.5 * min(opt.length, opt.width), radius * math.sqrt(2 * res / rho)
            )
        self.cells, self.starts, self.centres = cells, starts, centres
        self.heuristic_grid = self._heuristic_grid()
        self.geo = np.array(
            [
                costmap.origin[0],
                costmap.origin[1],
                res,
                disc,
                float(opt.collision_cost),
                1.0 if circle else 0.0,
            ]
        )

    def collides(self, pose: F64) -> bool:
        """Whether the footprint at ``pose`` (x, y, yaw) meets a blocked or off-map cell."""
        p = np.asarray(pose, np.float64)
        return bool(
            collides(
                p[0],
                p[1],
                p[2],
                self.geo,
                self.costmap.costs,
                self.clearance,
                self.cells,
                self.starts,
                self.centres,
                self.options.allow_unknown,
            )
        )

    def _check_endpoint(self, pose: F64, which: str) -> None:
        start = which == "start"
        where = f"({pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f})"
        if not self.costmap.inside(self.costmap.world_to_cell(pose[:2]))[0]:
            reason = PlanFailure.START_OFF_MAP if start else PlanFailure.GOAL_OFF_MAP
            raise PlanningError(reason, where)
        if self.collides(pose):
            c = int(self.costmap.cost_at(pose[:2])[0])
            what = "inside an obstacle" if c == LETHAL else "the footprint meets an obstacle"
            reason = PlanFailure.START_IN_COLLISION if start else PlanFailure.GOAL_IN_COLLISION
            raise PlanningError(reason, f"{where}: {what}")

    def _heuristic_grid(self) -> Costmap:
        """The coarse costmap of the obstacle heuristic: where the pose (the rear axle) may be.
        With the rectangle, a cell is blocked when nearer a blocked cell than the axle's
        distance to the footprint's nearest side; INSCRIBED is no obstacle for it."""
        opt, cm = self.options, self.costmap
        costs = cm.costs.copy()
        if opt.footprint == "rectangle":
            unknown = costs == NO_INFORMATION
            costs[(costs >= INSCRIBED) & ~unknown] = MAX_PASSABLE
            r_in = min(opt.width / 2, opt.rear_axle_offset, opt.length - opt.rear_axle_offset)
            # the transform's octile distance is ≥ the Euclidean one: blocks only true misses
            near = self.clearance * cm.resolution < r_in - cm.resolution * math.sqrt(2)
            costs[near & (~unknown | (not opt.allow_unknown))] = LETHAL
        factor = max(1, round(opt.heuristic_resolution / cm.resolution))
        return downsample_costmap(Costmap(costs, cm.resolution, cm.origin), factor)

    def obstacle_heuristic(self, goal: F64) -> F64:
        """The 2D cost-to-go (m) to ``goal`` on the coarse grid ``self.heuristic_grid``."""
        opt = self.options
        return distance_field(self.heuristic_grid, goal[:2], opt.cost_weight, opt.allow_unknown)

    def plan(self, start: F64, goal: F64) -> HybridPath:
        """A drivable path from ``start`` to ``goal`` (x, y, yaw). Raises :class:`PlanningError`:
        start/goal off the map or in collision, goal unreachable or not found in the budget."""
        opt, cm = self.options, self.costmap
        start = np.asarray(start, np.float64).copy()
        goal = np.asarray(goal, np.float64).copy()
        start[2], goal[2] = _wrap(start[2]), _wrap(goal[2])
        self._check_endpoint(start, "start")
        self._check_endpoint(goal, "goal")
        field, coarse = self.obstacle_heuristic(goal), self.heuristic_grid
        fgeo = np.array([coarse.origin[0], coarse.origin[1], coarse.resolution])
        sc = coarse.world_to_cell(start[:2])[0]
        if not np.isfinite(field[sc[1], sc[0]]):
            raise PlanningError(PlanFailure.NO_PATH, "the goal cannot be reached from the start")
        h, w = cm.shape
        lattice = np.array(
            [
                cm.origin[0],
                cm.origin[1],
                opt.xy_resolution,
                math.ceil(w * cm.resolution / opt.xy_resolution),
                math.ceil(h * cm.resolution / opt.xy_resolution),
                opt.heading_bins,
            ]
        )
        prm = np.array(
            [
                opt.min_turning_radius,
                self.step,
                self.heading_bin,
                float(opt.allow_reverse),
                opt.reverse_penalty,
                opt.switch_penalty,
                opt.steer_penalty,
                opt.steer_change_penalty,
                opt.cost_weight,
                float(opt.allow_unknown),
                opt.nonholonomic_window,
                opt.analytic_ratio,
                float(opt.max_expansions),
                self.check_step,
            ]
        )
        out = _search(
            start, goal, prm, self.geo, fgeo, cm.costs, self.clearance,
            self.cells, self.starts, self.centres, field.astype(np.float64), lattice,
        )  # fmt: skip
        status, last, _, _, _, npar, nsteer, ndir, abs_, abl, expansions = out
        if status < 0:
            raise PlanningError(
                PlanFailure.NO_PATH, f"no drivable path found in {expansions} expansions"
            )
        bs, bl = _chain(last, npar, nsteer, ndir, self.step)
        if status == 0:
            used = abl != 0
            bs, bl = np.concatenate([bs, abs_[used]]), np.concatenate([bl, abl[used]])
        poses, dirs = sample_word(
            start[0], start[1], start[2], bs, bl, opt.min_turning_radius, cm.resolution
        )
        poses[:, 2] = _wrap(poses[:, 2])
        return HybridPath(poses, dirs, float(np.abs(bl).sum()), int(expansions), status == 0)


def _wrap(a):  # type: ignore[no-untyped-def]
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def plan_hybrid(
    costmap: Costmap, start: F64, goal: F64, options: HybridAStarOptions | None = None
) -> HybridPath:
    """One Hybrid-A* plan (see :class:`HybridAStarPlanner` to plan repeatedly on one map)."""
    return HybridAStarPlanner(costmap, options).plan(start, goal)
