"""Hybrid-A*: drivable paths (turning radius, sampling, headings), footprint clearance,
reverse only when allowed, typed failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surveyor.navigation.car_collision import footprint_cells
from surveyor.navigation.costmap import INSCRIBED, LETHAL, Costmap
from surveyor.navigation.grid_planner import PlanFailure, PlanningError
from surveyor.navigation.hybrid_astar import (
    HybridAStarOptions,
    HybridAStarPlanner,
    HybridPath,
    plan_hybrid,
)

RES = 0.1
OPT = HybridAStarOptions()  # car 4.5 × 1.8 m, rear axle 1 m from the back, R = 5 m


def open_map() -> Costmap:
    return Costmap.empty(40.0, 30.0, RES, (0.0, 0.0))


def wall_with_gap() -> Costmap:
    """A wall across x = 20 m, open for 12 < y < 16 m."""
    cm = open_map()
    cm.costs[:, 200:205] = LETHAL
    cm.costs[120:160, 200:205] = 0
    return cm


def rectangle_points(pose: np.ndarray, opt: HybridAStarOptions = OPT) -> np.ndarray:
    """Points 2 cm apart over the car's rectangle at ``pose``."""
    u = np.arange(-opt.rear_axle_offset, opt.length - opt.rear_axle_offset + 1e-9, 0.02)
    v = np.arange(-opt.width / 2, opt.width / 2 + 1e-9, 0.02)
    uu, vv = (a.ravel() for a in np.meshgrid(u, v))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * uu - s * vv, pose[1] + s * uu + c * vv])


def assert_drivable(p: HybridPath, start: np.ndarray, goal: np.ndarray, r: float) -> None:
    assert np.allclose(p.poses[0], start)
    assert np.hypot(*(p.poses[-1, :2] - goal[:2])) < 1e-6
    steps = np.hypot(*np.diff(p.poses[:, :2], axis=0).T)
    assert np.all(steps <= RES + 1e-9) and np.all(steps > 0)
    dyaw = np.abs(np.angle(np.exp(1j * np.diff(p.poses[:, 2]))))
    assert np.all(dyaw / steps <= 1 / r + 1e-3)
    assert len(p.directions) == len(p.poses) and set(np.unique(p.directions)) <= {-1, 1}
    assert p.length == pytest.approx(steps.sum(), rel=1e-3)


def test_open_space_straight_ahead() -> None:
    start, goal = np.array([5.0, 15.0, 0.0]), np.array([30.0, 15.0, 0.0])
    p = plan_hybrid(open_map(), start, goal)
    assert_drivable(p, start, goal, OPT.min_turning_radius)
    assert p.length == pytest.approx(25.0, rel=1e-6)
    assert np.all(p.directions == 1) and p.analytic


def test_turning_radius_and_goal_heading_around_a_wall() -> None:
    cm = wall_with_gap()
    start, goal = np.array([6.0, 5.0, 0.0]), np.array([32.0, 24.0, math.pi / 2])
    planner = HybridAStarPlanner(cm)
    p = planner.plan(start, goal)
    assert_drivable(p, start, goal, OPT.min_turning_radius)
    heading_error = abs(math.remainder(p.poses[-1, 2] - goal[2], 2 * math.pi))
    assert heading_error <= math.pi / OPT.heading_bins
    # through the gap, the whole rectangle clear of the wall at every pose
    crossing = p.poses[np.argmin(np.abs(p.poses[:, 0] - 20.25))]
    assert 12.0 < crossing[1] < 16.0
    for pose in p.poses[::3]:
        assert np.all(cm.cost_at(rectangle_points(pose)) < LETHAL)
    # optimal-ish: not much longer than the 2D shortest path around the wall's end
    assert p.length < 1.3 * (math.hypot(14.0, 9.0) + math.hypot(12.0, 10.0))


def test_reverse_only_when_allowed() -> None:
    cm = open_map()
    start, goal = np.array([20.0, 15.0, 0.0]), np.array([14.0, 15.0, 0.0])
    back = plan_hybrid(cm, start, goal, HybridAStarOptions(allow_reverse=True))
    assert_drivable(back, start, goal, OPT.min_turning_radius)
    assert np.all(back.directions == -1) and back.length == pytest.approx(6.0, rel=1e-6)
    fwd = plan_hybrid(cm, start, goal, HybridAStarOptions(allow_reverse=False))
    assert_drivable(fwd, start, goal, OPT.min_turning_radius)
    assert np.all(fwd.directions == 1)
    assert fwd.length > 6.0 + 2 * math.pi * OPT.min_turning_radius * 0.5


def test_reverse_manoeuvre_in_a_dead_end() -> None:
    """Facing a wall in a 7 m wide corridor with the goal behind facing the other way: the car
    cannot turn around forwards (2R = 10 m), so the plan must back up somewhere."""
    cm = open_map()
    cm.costs[:115, :] = LETHAL
    cm.costs[185:, :] = LETHAL
    cm.costs[:, 330:] = LETHAL
    start, goal = np.array([25.0, 15.0, 0.0]), np.array([10.0, 15.0, math.pi])
    opt = HybridAStarOptions(max_expansions=40_000)
    p = plan_hybrid(cm, start, goal, opt)
    assert_drivable(p, start, goal, opt.min_turning_radius)
    assert np.any(p.directions == -1) and np.any(p.directions == 1)
    for pose in p.poses[::3]:
        assert np.all(cm.cost_at(rectangle_points(pose)) < LETHAL)
    with pytest.raises(PlanningError) as e:
        plan_hybrid(cm, start, goal, opt.model_copy(update={"allow_reverse": False}))
    assert e.value.reason is PlanFailure.NO_PATH


def test_failures_are_typed() -> None:
    cm = wall_with_gap()
    cm.costs[240:280, 300:340] = LETHAL
    planner = HybridAStarPlanner(cm)
    free = np.array([5.0, 5.0, 0.0])
    cases = [
        (np.array([19.0, 5.0, 0.0]), free, PlanFailure.START_IN_COLLISION),  # nose in the wall
        (free, np.array([32.0, 26.0, 0.0]), PlanFailure.GOAL_IN_COLLISION),  # inside a block
        (free, np.array([45.0, 5.0, 0.0]), PlanFailure.GOAL_OFF_MAP),
        (np.array([-1.0, 5.0, 0.0]), free, PlanFailure.START_OFF_MAP),
        (free, np.array([38.5, 5.0, 0.0]), PlanFailure.GOAL_IN_COLLISION),  # past the edge
    ]
    for start, goal, reason in cases:
        with pytest.raises(PlanningError) as e:
            planner.plan(start, goal)
        assert e.value.reason is reason, (start, goal)
    with pytest.raises(PlanningError, match="inside an obstacle"):
        planner.plan(free, np.array([32.0, 26.0, 0.0]))


def test_unreachable_goal_raises_no_path() -> None:
    cm = open_map()
    cm.costs[50:250, 250:255] = LETHAL  # a closed box around the goal
    cm.costs[50:250, 375:380] = LETHAL
    cm.costs[50:55, 250:380] = LETHAL
    cm.costs[245:250, 250:380] = LETHAL
    with pytest.raises(PlanningError) as e:
        plan_hybrid(cm, np.array([5.0, 15.0, 0.0]), np.array([31.0, 15.0, 0.0]))
    assert e.value.reason is PlanFailure.NO_PATH


def test_collision_check_matches_the_rectangle() -> None:
    cm = open_map()
    cm.costs[150, 200] = LETHAL  # one obstacle cell at (20.05, 15.05)
    planner = HybridAStarPlanner(cm)
    rng = np.random.default_rng(0)
    poses = np.column_stack(
        [rng.uniform(15, 25, 600), rng.uniform(11, 19, 600), rng.uniform(-4, 4, 600)]
    )
    hits = [p for p in poses if np.any(cm.cost_at(rectangle_points(p)) >= LETHAL)]
    assert len(hits) > 30
    assert all(planner.collides(p) for p in hits)  # never misses an obstacle under the car
    # and is not far too cautious: free 0.3 m beyond the rectangle
    far = [p for p in poses if not np.any(cm.cost_at(rectangle_points(p, _grown(0.3))) >= LETHAL)]
    assert len(far) > 100 and not any(planner.collides(p) for p in far)


def _grown(m: float) -> HybridAStarOptions:
    return OPT.model_copy(
        update={"length": OPT.length + 2 * m, "width": OPT.width + 2 * m,
                "rear_axle_offset": OPT.rear_axle_offset + m}
    )  # fmt: skip


def test_footprint_cells_cover_every_heading() -> None:
    cells, starts, centres, disc = footprint_cells(4.5, 1.8, 1.0, 0.1, 288)
    counts = starts[:, -1]
    assert np.all(counts >= 45 * 18) and np.all(np.diff(starts, axis=1) >= 0)
    assert centres[0] < 0 < centres[-1] and disc < 1.8


def test_circle_footprint_uses_the_inscribed_cost() -> None:
    cm = wall_with_gap()
    cm.costs[:, 195:200] = INSCRIBED  # inflation in front of the wall
    cm.costs[120:160, 195:200] = 0
    opt = HybridAStarOptions(footprint="circle")
    start, goal = np.array([6.0, 14.0, 0.0]), np.array([34.0, 14.0, 0.0])
    p = plan_hybrid(cm, start, goal, opt)
    assert_drivable(p, start, goal, opt.min_turning_radius)
    assert np.all(cm.cost_at(p.poses[:, :2]) < INSCRIBED)
