"""Costmap layers: static thresholds, obstacle marking/clearing, inflation, the layered master."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import ndimage

from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from surveyor.navigation.footprint import rectangle_footprint
from surveyor.navigation.inflation import InflationOptions, inflate
from surveyor.navigation.layered_costmap import (
    LayeredCostmap,
    LayeredCostmapOptions,
    Observation,
)
from surveyor.navigation.obstacle_layer import (
    ObstacleLayer,
    ObstacleLayerOptions,
    shift_window,
)
from surveyor.navigation.static_layer import StaticLayerOptions, static_costmap


def _wall_scan(origin: np.ndarray, wall_x: float, n: int = 61) -> np.ndarray:
    """Returns of beams fanned ±0.5 rad from ``origin`` onto the wall ``x = wall_x``."""
    a = np.linspace(-0.5, 0.5, n)
    r = (wall_x - origin[0]) / np.cos(a)
    return origin + r[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)


# --- static layer ---------------------------------------------------------------------------


def test_static_thresholds() -> None:
    p = np.array([[np.nan, 0.0, 0.196, 0.2, 0.5, 0.649, 0.65, 1.0, -1.0]])
    got = static_costmap(p, 0.05, (1.0, 2.0, 0.0))
    u, f, x = NO_INFORMATION, FREE, LETHAL
    assert got.costs[0].tolist() == [u, f, f, u, u, u, x, x, u]
    assert got.origin == (1.0, 2.0) and got.resolution == 0.05
    untracked = static_costmap(p, 0.05, (0.0, 0.0), StaticLayerOptions(track_unknown=False))
    assert untracked.costs[0].tolist() == [f, f, f, f, f, f, x, x, f]
    scaled = static_costmap(p, 0.05, (0.0, 0.0), StaticLayerOptions(trinary=False))
    mid = scaled.costs[0, 3:6].astype(int)
    assert 0 < mid[0] < mid[1] < mid[2] < LETHAL
    assert mid[1] == math.floor(LETHAL * (0.5 - 0.196) / (0.65 - 0.196))


def test_static_refuses_what_a_costmap_cannot_hold() -> None:
    with pytest.raises(ConfigError):
        static_costmap(np.zeros((3, 3)), 0.05, (0.0, 0.0, 0.3))
    with pytest.raises(ConfigError):
        static_costmap(np.zeros(3), 0.05, (0.0, 0.0))
    with pytest.raises(ConfigError):
        static_costmap(np.zeros((3, 3)), 0.0, (0.0, 0.0))
    with pytest.raises(ValidationError):
        StaticLayerOptions(free_thresh=0.7, occupied_thresh=0.6)


# --- obstacle layer -------------------------------------------------------------------------


def test_a_wall_seen_then_gone_is_cleared() -> None:
    like = Costmap.empty(6.0, 6.0, 0.05, (-1.0, -3.0))
    layer = ObstacleLayer(like)
    o = np.array([0.0, 0.0])
    wall = _wall_scan(o, 2.02)
    layer.update(wall, o)
    assert np.all(layer.grid.cost_at(wall) == LETHAL)
    assert layer.grid.cost_at(np.array([[1.0, 0.0]]))[0] == FREE
    # the wall is gone: the same beams now return from x = 2.8 (inside the raytrace range)
    layer.update(_wall_scan(o, 2.8), o)
    assert np.all(layer.grid.cost_at(wall) == FREE)
    assert (layer.grid.costs == LETHAL).sum() == 0  # 2.8 m / cos: beyond obstacle_max_range
    # seen again, then the beams return nothing: cleared as well
    layer.update(wall, o)
    layer.update(wall, o, no_return=np.ones(len(wall), bool))
    assert np.all(layer.grid.cost_at(wall) == FREE)


def test_marking_and_clearing_ranges() -> None:
    like = Costmap.empty(10.0, 2.0, 0.05, (-1.0, -1.0))
    opts = ObstacleLayerOptions(obstacle_max_range=2.5, raytrace_max_range=3.0)
    layer = ObstacleLayer(like, opts)
    o = np.array([0.0, 0.0])
    layer.update(np.array([[2.0, 0.02], [2.7, 0.52]]), o)
    # the farther return marks nothing; its beam clears up to its cell, which stays unknown
    got = layer.grid.cost_at(np.array([[2.0, 0.02], [2.6, 0.5], [2.7, 0.52]]))
    assert got.tolist() == [LETHAL, FREE, NO_INFORMATION]
    # a beam without a return clears up to 3 m along its direction, whatever its end's distance
    layer.update(np.array([[0.5, 0.005]]), o, no_return=np.array([True]))
    along = np.array([1.0, 2.0, 2.95, 3.1, 4.0])[:, None] * [1.0, 0.01]
    u = NO_INFORMATION
    assert layer.grid.cost_at(along).tolist() == [FREE, FREE, FREE, u, u]
    # a return beyond the raytrace range clears only up to it
    layer.update(np.array([[5.0, -0.48]]), o)
    assert layer.grid.cost_at(np.array([[2.9, -0.28], [3.2, -0.31]])).tolist() == [FREE, u]
    assert layer.grid.cost_at(np.array([[5.0, -0.48]]))[0] == u


def test_raytrace_min_range_and_off_map_sensor() -> None:
    like = Costmap.empty(4.0, 1.0, 0.1, (0.0, 0.0))
    layer = ObstacleLayer(like, ObstacleLayerOptions(raytrace_min_range=1.0))
    layer.update(np.array([[2.55, 0.55]]), np.array([0.05, 0.55]))
    row = layer.grid.costs[5]
    assert row[:10].tolist() == [NO_INFORMATION] * 10  # within 1 m of the sensor: untouched
    assert np.all(row[11:25] == FREE) and row[25] == LETHAL
    # a sensor left of the map still clears the map's part of its beams
    layer.update(np.array([[3.05, 0.25]]), np.array([-2.0, 0.25]), no_return=np.array([True]))
    assert np.all(layer.grid.costs[2, :10] == FREE)


def test_rolling_window_keeps_obstacles_in_world_coordinates() -> None:
    cm = Costmap.empty(3.0, 3.0, 0.05, (-1.5, -1.5))
    cm.costs[:] = 7
    moved = shift_window(cm, (-1.5 + 0.52, -1.5 - 0.26), fill=NO_INFORMATION)
    assert moved.origin == pytest.approx((-1.5 + 0.5, -1.5 - 0.25))  # whole cells
    assert (moved.costs == 7).sum() == (60 - 10) * (60 - 5)
    assert np.all(moved.costs[:5] == NO_INFORMATION) and np.all(moved.costs[:, -10:] == 255)

    opts = LayeredCostmapOptions(rolling_window=True, width=3.0, height=3.0, inflate=False)
    lc = LayeredCostmap(opts)
    box = np.array([[1.0, 0.2], [1.0, 0.25], [1.0, 0.3]])
    master = lc.update(np.array([0.0, 0.0, 0.0]), [Observation(box, np.array([0.0, 0.0]))])
    assert np.all(master.cost_at(box) == LETHAL)
    master = lc.update(np.array([0.73, 0.41, 1.0]))
    assert master.origin == pytest.approx((0.75 - 1.5, 0.4 - 1.5))
    assert np.all(master.cost_at(box) == LETHAL)
    assert (master.costs == LETHAL).sum() == 3
    lc.update(np.array([5.0, 5.0, 0.0]))  # the obstacle left the window: forgotten
    assert (lc.update(np.array([0.0, 0.0, 0.0])).costs == LETHAL).sum() == 0


# --- inflation ------------------------------------------------------------------------------


def test_inflation_profile_matches_the_formula() -> None:
    cm = Costmap.empty(3.0, 3.0, 0.05, (0.0, 0.0))
    cm.costs[30, 30] = LETHAL
    opts = InflationOptions(inflation_radius=0.55, cost_scaling_factor=3.0)
    out = inflate(cm, 0.2, opts)
    assert out.costs[30, 30] == LETHAL
    for dx, dy in [(1, 0), (4, 0), (2, 3), (5, 0), (8, 2), (11, 0), (7, 8), (12, 0), (3, 11)]:
        d = math.hypot(dx, dy) * 0.05
        if d <= 0.2:
            want = INSCRIBED
        elif d <= 0.55:
            want = math.floor(252 * math.exp(-3.0 * (d - 0.2)))
        else:
            want = FREE
        assert out.costs[30 + dy, 30 + dx] == want, (dx, dy)
        assert out.costs[30 - dx, 30 - dy] == want
    assert out.costs[30, 35] == math.floor(252 * math.exp(-3.0 * 0.05))
    assert out.costs[30, 41] > FREE and out.costs[30, 42] == FREE


def test_inflation_keeps_higher_costs_and_unknown_as_asked() -> None:
    cm = Costmap.empty(2.0, 0.05, 0.05, (0.0, 0.0))
    cm.costs[0, 10] = LETHAL
    cm.costs[0, 12] = NO_INFORMATION  # 0.1 m: within the inscribed radius
    cm.costs[0, 16] = NO_INFORMATION  # 0.3 m: inflated, beyond the inscribed radius
    cm.costs[0, 18] = 250  # higher than inflation gives there
    for mode, near, far in [
        ("keep", NO_INFORMATION, NO_INFORMATION),
        ("inscribed", INSCRIBED, NO_INFORMATION),
        ("inflate", INSCRIBED, math.floor(252 * math.exp(-10.0 * 0.1))),
    ]:
        out = inflate(cm, 0.2, InflationOptions(unknown_cells=mode))
        assert out.costs[0, 12] == near and out.costs[0, 16] == far, mode
        assert out.costs[0, 18] == 250
    assert np.array_equal(inflate(Costmap.empty(1, 1, 0.1, (0, 0)), 0.2).costs, np.zeros((10, 10)))


@pytest.mark.parametrize("radius", [0.0, 0.05, 0.33, 1.0])
def test_inflation_distances_are_exact(radius: float) -> None:
    rng = np.random.default_rng(int(radius * 100))
    costs = np.zeros((61, 47), np.uint8)
    costs[rng.random(costs.shape) < 0.01] = LETHAL
    costs[rng.random(costs.shape) < 0.05] = NO_INFORMATION
    cm = Costmap(costs, 0.05, (0.0, 0.0))
    opts = InflationOptions(
        inflation_radius=radius, cost_scaling_factor=4.0, unknown_cells="inflate"
    )
    fast = inflate(cm, 0.12, opts)
    ref = inflate(cm, 0.12, opts.model_copy(update={"method": "scipy"}))
    assert np.array_equal(fast.costs, ref.costs)
    # and against the distances themselves
    d = ndimage.distance_transform_edt(costs != LETHAL) * 0.05
    band = (d > 0.12) & (d <= radius) & (costs != LETHAL)
    want = np.floor(252 * np.exp(-4.0 * (d[band] - 0.12)))
    assert np.array_equal(fast.costs[band], np.maximum(want, 0).astype(np.uint8))


# --- layered costmap ------------------------------------------------------------------------


def _room() -> Costmap:
    p = np.zeros((80, 100), np.float32)
    p[:, :3] = 1.0  # a wall along x = 0..0.15
    p[60:, 60:] = np.nan  # an unknown corner
    return static_costmap(p, 0.05, (0.0, 0.0))


def test_layered_combines_static_obstacles_and_inflation() -> None:
    fp = rectangle_footprint(0.4, 0.3)
    opts = LayeredCostmapOptions(
        footprint=[tuple(v) for v in fp],
        inflation=InflationOptions(inflation_radius=0.4, cost_scaling_factor=5.0),
    )
    lc = LayeredCostmap(opts, static=_room())
    assert lc.master.shape == (80, 100) and lc.inscribed_radius == pytest.approx(0.15)
    pose = np.array([2.5, 2.0, 0.0])
    o = pose[:2]
    box, corner = [3.5, 1.5], [4.0, 3.6]  # a box, and a return from inside the unknown corner
    master = lc.update(pose, [Observation(np.array([box, corner]), o)])
    assert master.cost_at(np.array([box, corner])).tolist() == [LETHAL, LETHAL]
    assert master.cost_at(np.array([[3.7, 3.28]]))[0] == FREE  # cleared on the way in
    assert master.cost_at(np.array([[4.5, 3.5]]))[0] == NO_INFORMATION
    assert master.cost_at(np.array([[0.2, 1.0], [3.6, 1.5]])).tolist() == [INSCRIBED] * 2
    # a beam through the wall's row does not clear the static wall
    lc.update(pose, [Observation(np.array([[0.05, 2.0]]), o)])
    assert lc.master.cost_at(np.array([[0.05, 2.0]]))[0] == LETHAL
    # the recovery forgets what the scans saw, not the map
    master = lc.clear(np.array([3.5, 1.5, 0.0]), 0.5)
    assert master.cost_at(np.array([box, corner])).tolist() == [FREE, LETHAL]
    assert master.cost_at(np.array([[0.05, 2.0]]))[0] == LETHAL
    master = lc.clear(np.array([3.5, 1.5, 0.0]), 0.5, outside=True)
    assert master.cost_at(np.array([corner, [3.7, 3.28]])).tolist() == [NO_INFORMATION] * 2


def test_layered_footprint_clearing_and_layer_names() -> None:
    opts = LayeredCostmapOptions(width=4.0, height=4.0, robot_radius=0.2, inflate=False)
    lc = LayeredCostmap(opts)
    o = np.array([0.0, 0.0])
    lc.update(np.array([0.0, 0.0, 0.0]), [Observation(np.array([[1.5, 1.5]]), o)])
    assert lc.master.cost_at(np.array([[1.5, 1.5]]))[0] == LETHAL
    master = lc.update(np.array([1.5, 1.5, 0.0]))  # the robot stands there now
    assert master.cost_at(np.array([[1.5, 1.5]]))[0] == FREE
    with pytest.raises(ConfigError):
        lc.update(np.zeros(3), [Observation(np.zeros((1, 2)), o, layer="sonar")])
    with pytest.raises(ConfigError):
        lc.update(np.array([0.0, np.nan, 0.0]))


def test_global_updates_recompute_only_what_they_change() -> None:
    opts = LayeredCostmapOptions(robot_radius=0.2, track_unknown=True)
    lc = LayeredCostmap(opts, static=_room())
    full = LayeredCostmap(opts, static=_room())
    rng = np.random.default_rng(5)
    for _ in range(12):
        pose = np.array([rng.uniform(0.5, 4.5), rng.uniform(0.5, 3.5), 0.0])
        a = rng.uniform(-np.pi, np.pi, 90)
        r = rng.uniform(0.3, 3.5, 90)
        ends = pose[:2] + r[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
        scan = [Observation(ends, pose[:2], no_return=r > 3.2)]
        before = lc.master.costs.copy()
        got = lc.update(pose, scan)
        full.update(pose, scan)
        assert np.array_equal(got.costs, full._combine().costs)
        assert not np.array_equal(got.costs, before)
