"""Unmapped obstacles: seen by the LiDAR only, clear of the route and walls, drawn from the seed."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError
from surveyor.sim.config import SimConfig
from surveyor.sim.geometry import (
    min_distance_to_segments,
    polygon_segments,
    polyline_segments,
    segment_set_distance,
)
from surveyor.sim.obstacles import place_obstacles
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world


class ScanSink:
    def __init__(self) -> None:
        self.scans: list = []

    def write(self, topic, message, log_time=None) -> None:
        if topic == "/scan":
            self.scans.append(message)


def _run(world: str, seed: int = 1, **cfg: object) -> tuple[SimResult, np.ndarray]:
    sink = ScanSink()
    res = simulate(get_world(world), SimConfig.model_validate(cfg), seed=seed, sink=sink)
    return res, np.array([s.ranges for s in sink.scans])


def test_obstacles_shorten_beams_at_the_same_true_pose() -> None:
    # one box known to stand in view of the start, plus random ones
    extra = {"obstacles": [(2.0, 5.0, 0.6, 0.6, 0.4)], "random_obstacles": 10, "people": 3}
    base = {"duration": 30.0, "lidar": {"dropout_prob": 0.0}}
    plain, r0 = _run("office", **base)
    res, r1 = _run("office", **base, **extra)
    np.testing.assert_array_equal(res.scan_truth.se2(), plain.scan_truth.se2())
    placed = res.obstacles
    assert placed.placed == {"obstacles": 1, "random_obstacles": 10, "people": 3}
    assert res.warnings == []
    # the sensor noise is the same draw: ranges are equal except where an obstacle is hit
    shorter = r1 < r0 - 1e-4
    assert shorter.sum() > 200
    np.testing.assert_array_equal(r1[~shorter], r0[~shorter])
    # the shortened beams end on an obstacle side (within the range noise)
    offset = np.asarray(res.config.lidar.offset)
    ends = []
    for k in np.flatnonzero(shorter.any(axis=1))[::5]:
        laser = se2.compose(res.scan_truth.se2()[k], offset)
        a = laser[2] - np.pi + 2 * np.pi / 360 * np.flatnonzero(shorter[k])
        r = r1[k, shorter[k]].astype(np.float64)
        ends.append(laser[:2] + r[:, None] * np.column_stack([np.cos(a), np.sin(a)]))
    d = min_distance_to_segments(np.vstack(ends), placed.segments())
    assert np.percentile(d, 99) < 0.05


def test_the_world_definition_does_not_get_the_obstacles() -> None:
    world = get_world("office")
    walls = world.segments.copy()
    cfg = SimConfig.model_validate(
        {"duration": 1.0, "random_obstacles": 5, "obstacles": [(5, 6, 1, 1, 0)]}
    )
    res = simulate(world, cfg, seed=0)
    np.testing.assert_array_equal(world.segments, walls)
    assert len(res.obstacles.segments()) == 4 * 6


@pytest.mark.parametrize(
    ("world", "kind"), [("office", "diff_drive"), ("office", "ackermann"), ("loop", "diff_drive")]
)
def test_random_obstacles_keep_clear_of_route_walls_and_each_other(world: str, kind: str) -> None:
    cfg = SimConfig.model_validate({"random_obstacles": 15, "people": 5, "robot": {"kind": kind}})
    driven = get_world(world).for_robot(kind)
    placement = place_obstacles(driven, cfg, np.random.default_rng(7))
    assert placement.placed == {"obstacles": 0, "random_obstacles": 15, "people": 5}
    route = polyline_segments(driven.route, closed=True)
    polys = [o.polygon for o in placement.obstacles]
    for i, p in enumerate(polys):
        sides = polygon_segments(p)
        assert segment_set_distance(sides, route) >= 1.0
        assert segment_set_distance(sides, driven.segments) >= 0.3
        for q in polys[i + 1 :]:
            assert segment_set_distance(sides, polygon_segments(q)) >= 0.3
    if world == "loop":  # free places only: none inside the closed block the route circles
        centres = np.array([o.center for o in placement.obstacles])
        assert not (np.abs(centres) < 8.0).all(axis=1).any()
    boxes = [o for o in placement.obstacles if o.kind == "box"]
    sides = np.array([o.size for o in boxes])
    assert sides.min() >= 0.3 and sides.max() <= 0.8
    people = [o for o in placement.obstacles if o.kind == "person"]
    assert all(len(o.polygon) == 8 for o in people)
    diameters = [np.linalg.norm(o.polygon - o.center, axis=1) * 2 for o in people]
    np.testing.assert_allclose(diameters, 0.45)


def test_the_driven_path_never_touches_an_obstacle() -> None:
    cfg = {"random_obstacles": 12, "people": 4, "lidar": {"enabled": False}}
    res, _ = _run("office", seed=3, **cfg)
    assert res.min_obstacle_clearance > 0.6
    assert res.min_wall_clearance > 0.3
    assert res.warnings == []


def test_same_seed_same_obstacles_different_seed_different_ones() -> None:
    cfg = {"duration": 1.0, "random_obstacles": 6, "people": 2, "lidar": {"enabled": False}}
    a, _ = _run("loop", seed=3, **cfg)
    b, _ = _run("loop", seed=3, **cfg)
    c, _ = _run("loop", seed=4, **cfg)
    np.testing.assert_array_equal(a.obstacles.segments(), b.obstacles.segments())
    assert a.obstacles.segments().shape == c.obstacles.segments().shape
    assert not np.allclose(a.obstacles.segments(), c.obstacles.segments())


def test_configured_boxes_as_given_and_crowded_worlds_report_what_is_missing() -> None:
    cfg = {"duration": 1.0, "obstacles": [(30.0, 1.0, 0.4, 1.0, 0.5)], "people": 40}
    res, _ = _run("corridor", **{**cfg, "lidar": {"enabled": False}})
    first = res.obstacles.obstacles[0]
    assert (first.source, first.center, first.size, first.yaw) == (
        "config",
        (30.0, 1.0),
        (0.4, 1.0),
        0.5,
    )
    placed = res.obstacles.placed["people"]
    assert 0 < placed < 40  # the 3 m corridor leaves room at its ends only
    assert any(f"{40 - placed} of 40 people found no free place" in w for w in res.warnings)
    assert res.obstacles.summary() == f"obstacles placed: 1 of 1 obstacles, {placed} of 40 people"


def test_obstacle_config_is_checked() -> None:
    cfg = load_config(
        SimConfig, overrides=["random_obstacles=3", "obstacles=[[1, 2, 0.5, 0.5, 0]]"]
    )
    assert cfg.random_obstacles == 3 and cfg.obstacles == [(1.0, 2.0, 0.5, 0.5, 0.0)]
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["obstacles=[[1, 2, 0.0, 0.5, 0]]"])
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["people=-1"])
