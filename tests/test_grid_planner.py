"""A* / Dijkstra on a costmap: obstacle avoidance, cost awareness, typed failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.errors import SurveyorError
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from surveyor.navigation.grid_planner import (
    GridPlannerOptions,
    PlanFailure,
    PlanningError,
    distance_field,
    downsample_costmap,
    plan_grid,
)

RES = 0.1


def open_map() -> Costmap:
    return Costmap.empty(10.0, 10.0, RES, (0.0, 0.0))


def wall_with_gap() -> Costmap:
    """A wall across x = 5 m, open only for 4.0 < y < 4.6 m."""
    cm = open_map()
    cm.costs[:, 50:52] = LETHAL
    cm.costs[40:46, 50:52] = 0
    return cm


def passable(cm: Costmap, pts: np.ndarray) -> bool:
    return bool(np.all(cm.cost_at(pts) < INSCRIBED))


def test_open_space_path_is_the_straight_line() -> None:
    cm = open_map()
    start, goal = np.array([1.05, 2.0]), np.array([8.95, 6.0])
    p = plan_grid(cm, start, goal)
    assert np.allclose(p.points[0], start) and np.allclose(p.points[-1], goal)
    line = float(np.hypot(*(goal - start)))
    assert line <= p.length < line * 1.01
    # resampled at the resolution and on the line
    assert np.max(np.hypot(*np.diff(p.points, axis=0).T)) <= RES + 1e-9
    u = (goal - start) / line
    d = (p.points - start) @ np.array([-u[1], u[0]])
    assert np.max(np.abs(d)) < 2 * RES


def test_raw_path_is_cell_centres_and_octile_cost() -> None:
    cm = open_map()
    start, goal = np.array([1.05, 1.05]), np.array([7.05, 4.05])
    p = plan_grid(cm, start, goal, GridPlannerOptions(smooth=False, cost_weight=0.0))
    inner = p.points[1:-1]
    k = inner / RES - 0.5
    assert np.allclose(k, np.round(k))
    assert np.max(np.hypot(*np.diff(p.points, axis=0).T)) <= math.sqrt(2) * RES + 1e-9
    assert p.cost == pytest.approx((30 * math.sqrt(2) + 30) * RES)


def test_path_goes_through_the_gap_and_avoids_the_wall() -> None:
    cm = wall_with_gap()
    for smooth in (False, True):
        p = plan_grid(
            cm, np.array([1.0, 8.0]), np.array([9.0, 8.0]), GridPlannerOptions(smooth=smooth)
        )
        assert passable(cm, p.points)
        crossing = p.points[np.argmin(np.abs(p.points[:, 0] - 5.1))]
        assert 4.0 < crossing[1] < 4.6
        assert p.length > 2 * math.hypot(4.0, 3.4)  # no way through the wall


def test_diagonal_steps_do_not_cut_obstacle_corners() -> None:
    cm = open_map()
    cm.costs[:, 50] = LETHAL
    cm.costs[50, :] = LETHAL
    cm.costs[50, 50] = 0  # the only hole is the crossing cell, closed diagonally both ways
    cm.costs[49, 51] = cm.costs[51, 49] = LETHAL
    with pytest.raises(PlanningError) as e:
        plan_grid(cm, np.array([2.0, 2.0]), np.array([8.0, 8.0]))
    assert e.value.reason is PlanFailure.NO_PATH


def test_cost_weight_keeps_the_path_off_high_cost_cells() -> None:
    cm = open_map()
    cm.costs[30:70, 40:60] = 200  # an expensive patch on the straight line
    start, goal = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    direct = plan_grid(cm, start, goal, GridPlannerOptions(cost_weight=0.0))
    careful = plan_grid(cm, start, goal, GridPlannerOptions(cost_weight=5.0))
    assert direct.length < 8.1
    assert np.mean(cm.cost_at(careful.points) > 0) < 0.05
    assert careful.length > direct.length + 1.0


def test_dijkstra_and_astar_agree_on_cost() -> None:
    cm = wall_with_gap()
    cm.costs[60:80, 20:30] = 120
    a = plan_grid(cm, np.array([1.0, 8.0]), np.array([9.0, 2.0]), GridPlannerOptions(smooth=False))
    d = plan_grid(
        cm,
        np.array([1.0, 8.0]),
        np.array([9.0, 2.0]),
        GridPlannerOptions(algorithm="dijkstra", smooth=False),
    )
    assert a.cost == pytest.approx(d.cost)
    assert a.expansions < d.expansions


def test_failures_are_typed() -> None:
    cm = open_map()
    cm.costs[70:90, 70:90] = LETHAL
    cm.costs[20, 20] = INSCRIBED
    cases = [
        (np.array([8.0, 8.0]), np.array([1.0, 1.0]), PlanFailure.START_IN_COLLISION),
        (np.array([2.05, 2.05]), np.array([1.0, 1.0]), PlanFailure.START_IN_COLLISION),
        (np.array([-1.0, 1.0]), np.array([1.0, 1.0]), PlanFailure.START_OFF_MAP),
        (np.array([1.0, 1.0]), np.array([8.0, 8.0]), PlanFailure.GOAL_IN_COLLISION),
        (np.array([1.0, 1.0]), np.array([1.0, 12.0]), PlanFailure.GOAL_OFF_MAP),
    ]
    for start, goal, reason in cases:
        with pytest.raises(PlanningError) as e:
            plan_grid(cm, start, goal)
        assert e.value.reason is reason
        assert isinstance(e.value, SurveyorError)
    with pytest.raises(PlanningError, match="inside an obstacle"):
        plan_grid(cm, np.array([1.0, 1.0]), np.array([8.0, 8.0]))


def test_unreachable_goal_raises_no_path() -> None:
    cm = open_map()
    cm.costs[60:80, 60] = cm.costs[60:80, 79] = LETHAL
    cm.costs[60, 60:80] = cm.costs[79, 60:80] = LETHAL
    with pytest.raises(PlanningError) as e:
        plan_grid(cm, np.array([1.0, 1.0]), np.array([7.0, 7.0]))
    assert e.value.reason is PlanFailure.NO_PATH
    assert "unreachable" in str(e.value)


def test_unknown_space_only_with_allow_unknown() -> None:
    cm = open_map()
    cm.costs[:, 45:55] = NO_INFORMATION
    start, goal = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    p = plan_grid(cm, start, goal, GridPlannerOptions(allow_unknown=True))
    assert p.length == pytest.approx(8.0, rel=0.01)
    with pytest.raises(PlanningError) as e:
        plan_grid(cm, start, goal, GridPlannerOptions(allow_unknown=False))
    assert e.value.reason is PlanFailure.NO_PATH


def test_start_and_goal_in_one_cell() -> None:
    p = plan_grid(open_map(), np.array([7.5, 7.5]), np.array([7.5, 7.5625]))
    assert np.allclose(p.points, [[7.5, 7.5], [7.5, 7.5625]])
    assert p.length == pytest.approx(0.0625)


def test_distance_field() -> None:
    cm = wall_with_gap()
    goal = np.array([9.05, 8.05])
    f = distance_field(cm, goal)
    assert f.shape == cm.shape
    assert f[80, 90] == 0.0
    assert f[80, 80] == pytest.approx(1.0)  # ten cells straight
    assert f[70, 80] == pytest.approx(math.sqrt(2))  # ten diagonal steps
    assert np.isinf(f[50, 50])  # inside the wall
    # behind the wall: around through the gap, more than the straight line
    assert f[80, 10] > 2 * math.hypot(4.0, 3.5)
    # the planner's cost from there equals the field (same step costs, backwards)
    p = plan_grid(cm, np.array([1.05, 8.05]), goal, GridPlannerOptions(cost_weight=0.0))
    assert p.cost == pytest.approx(f[80, 10])


def test_distance_field_with_costs_matches_the_forward_search() -> None:
    cm = open_map()
    cm.costs[40:60, 30:50] = 150
    goal, start = np.array([9.05, 5.05]), np.array([1.05, 4.05])
    f = distance_field(cm, goal, cost_weight=2.0)
    p = plan_grid(cm, start, goal, GridPlannerOptions(cost_weight=2.0, smooth=False))
    assert f[40, 10] == pytest.approx(p.cost)


def test_downsample_keeps_one_cell_passages_open() -> None:
    cm = wall_with_gap()
    cm.costs[40:46, 50:52] = LETHAL
    cm.costs[43, 50:52] = 0  # one cell wide
    coarse = downsample_costmap(cm, 4)
    assert coarse.shape == (25, 25) and coarse.resolution == pytest.approx(0.4)
    f = distance_field(coarse, np.array([9.0, 8.0]))
    assert np.isfinite(f[20, 2])


@settings(max_examples=25, deadline=None)
@given(st.floats(0.5, 9.5), st.floats(0.5, 9.5), st.floats(0.5, 9.5), st.floats(0.5, 9.5))
def test_paths_in_open_space_are_near_optimal(x0: float, y0: float, x1: float, y1: float) -> None:
    cm = open_map()
    cm.costs[45:55, 45:55] = LETHAL
    start, goal = np.array([x0, y0]), np.array([x1, y1])
    if np.any(cm.cost_at(np.stack([start, goal])) > 0):
        return
    p = plan_grid(cm, start, goal)
    assert passable(cm, p.points)
    assert np.allclose(p.points[[0, -1]], [start, goal])
    assert p.length >= np.hypot(*(goal - start)) - 1e-9
    raw = plan_grid(cm, start, goal, GridPlannerOptions(smooth=False))
    assert p.length <= raw.length + 1e-9
