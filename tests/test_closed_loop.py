"""The closed-loop simulator: exact ray-circle casting, contact timing, drive limits, worlds."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from surveyor.core.errors import ConfigError
from surveyor.sim.closed_loop import ClosedLoopSim
from surveyor.sim.closed_loop_config import ClosedLoopRobot, hokuyo_ust10lx, jackal_robot
from surveyor.sim.config import LidarConfig, OdometryConfig, RobotConfig
from surveyor.sim.lidar import cast_rays
from surveyor.sim.lidar_circles import cast_rays_circles, ray_circle_distance, scan_circles
from surveyor.sim.obstacle_geometry import box_segments, occupancy_segments, polygon_hits
from surveyor.sim.obstacle_world import obstacle_world, world_from_builtin, world_from_occupancy
from surveyor.sim.worlds import get_world

NO_NOISE = LidarConfig(
    beams=360, range_noise=0.0, dropout_prob=0.0, max_range=10.0, offset=(0, 0, 0)
)
NO_SEGMENTS = np.zeros((0, 4))
NO_CIRCLES = np.zeros((0, 3))


# --- ray-circle kernel ------------------------------------------------------------------------


def test_ray_circle_analytic_cases():
    # chord at height 0.3 through a circle of radius 0.5 at x = 5: enters at 5 - 0.4
    assert ray_circle_distance(0, 0, 1, 0, 5, 0.3, 0.5) == pytest.approx(4.6, abs=1e-14)
    assert ray_circle_distance(0, 0, 1, 0, 5, 0.5, 0.5) == pytest.approx(5.0, abs=1e-7)  # tangent
    assert ray_circle_distance(0, 0, 1, 0, 5, 0.51, 0.5) == math.inf  # passes above
    assert ray_circle_distance(0, 0, -1, 0, 5, 0.0, 0.5) == math.inf  # behind
    assert ray_circle_distance(5, 0, 0, 1, 5, 0.0, 0.5) == pytest.approx(0.5)  # from the centre
    # far away and nearly tangent: the stable root keeps full precision
    d = 1e4
    t = ray_circle_distance(0, 0, 1, 0, d, 0.0, 1e-3)
    assert t == pytest.approx(d - 1e-3, rel=1e-15)


coord = st.floats(-20, 20, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(coord, coord, st.floats(-math.pi, math.pi), coord, coord, st.floats(0.01, 5))
def test_ray_circle_hits_lie_on_the_circle_and_misses_really_miss(ox, oy, a, cx, cy, r):
    # An origin on the circle itself is ambiguous (a hit at 0 or, tangent, a miss): left out.
    assume(abs(math.hypot(ox - cx, oy - cy) - r) > 1e-9 * (1 + r))
    dx, dy = math.cos(a), math.sin(a)
    t = ray_circle_distance(ox, oy, dx, dy, cx, cy, r)
    # closest approach of the (forward) ray to the centre
    u = max((cx - ox) * dx + (cy - oy) * dy, 0.0)
    closest = math.hypot(ox + u * dx - cx, oy + u * dy - cy)
    inside = math.hypot(ox - cx, oy - cy) < r
    if math.isinf(t):
        assert closest >= r * (1 - 1e-9) and not inside
        return
    assert t >= 0
    assert math.hypot(ox + t * dx - cx, oy + t * dy - cy) == pytest.approx(r, abs=1e-9 * (1 + r))
    # nothing of the circle is nearer along the ray: points just before t are outside (or, from
    # inside, all points before t are inside)
    s = t * (1 - 1e-6) - 1e-9
    if s > 0:
        before = math.hypot(ox + s * dx - cx, oy + s * dy - cy)
        assert (before < r) if inside else (before > r - 1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, st.floats(0.02, 2.0)), min_size=1, max_size=30),
    st.floats(-math.pi, math.pi),
    st.sampled_from([(360, 2 * math.pi), (1081, math.radians(270)), (31, 0.5)]),
)
def test_windowed_scan_equals_brute_force(circles, yaw, beams_fov):
    """Testing only the beams in each circle's angular window drops no hit."""
    c = np.array(circles, dtype=np.float64)
    beams, fov = beams_fov
    full = fov >= 2 * math.pi - 1e-9
    inc = fov / beams if full else fov / (beams - 1)
    a0 = yaw - fov / 2
    fast = scan_circles(0.3, -0.2, a0, inc, beams, c, 15.0)
    angles = a0 + inc * np.arange(beams)
    ref = cast_rays_circles(np.full(beams, 0.3), np.full(beams, -0.2), angles, c, 15.0)
    np.testing.assert_array_equal(np.isinf(fast), np.isinf(ref))
    np.testing.assert_allclose(fast[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=0, atol=1e-12)


def test_scan_of_a_single_circle_at_known_distance():
    cfg = LidarConfig(
        beams=720, range_noise=0.0, dropout_prob=0.0, max_range=10.0, offset=(0.2, 0, 0)
    )
    robot = ClosedLoopRobot(length=0.2, width=0.2)
    sim = ClosedLoopSim(NO_SEGMENTS, [[3.0, 0.0, 0.5]], robot, cfg, 0.05, start=(0.0, 0.0, 0.0))
    r = sim.scan()
    assert r.dtype == np.float32 and r.shape == (720,)
    ahead = np.argmin(np.abs(sim.beam_angles))
    assert r[ahead] == pytest.approx(3.0 - 0.5 - 0.2, abs=1e-6)  # from the laser, 0.2 m ahead
    hit = np.isfinite(r)
    # the circle subtends ±asin(0.5 / 2.8) seen from the laser; nothing else is there
    half = math.asin(0.5 / 2.8)
    assert np.all(np.abs(sim.beam_angles[hit]) <= half + 1e-9)
    assert hit.sum() == np.sum(np.abs(sim.beam_angles) < half)


def test_scan_noise_and_max_range():
    cfg = LidarConfig(
        beams=360, range_noise=0.05, dropout_prob=0.0, max_range=4.0, offset=(0, 0, 0)
    )
    sim = ClosedLoopSim(
        NO_SEGMENTS, [[3.0, 0.0, 0.5], [6.0, 3.0, 0.5]], ClosedLoopRobot(), cfg, 0.1
    )
    scans = np.array([sim.scan() for _ in range(200)])
    ahead = np.argmin(np.abs(sim.beam_angles))
    assert scans[:, ahead].mean() == pytest.approx(2.5, abs=0.01)
    assert scans[:, ahead].std() == pytest.approx(0.05, rel=0.2)
    assert np.isinf(scans[:, np.abs(sim.beam_angles - math.atan2(3, 6)) < 0.02]).all()  # > 4 m


def test_jackal_scan_of_a_barn_like_field_is_fast():
    rng = np.random.default_rng(3)
    c = np.column_stack([rng.uniform(-4.5, 0, 300), rng.uniform(0, 9.6, 300), np.full(300, 0.075)])
    c = c[np.hypot(c[:, 0] + 2, c[:, 1] - 3) > 0.6]
    sim = ClosedLoopSim(
        box_segments([[-2, 5, 0, 6, 12]]),
        c,
        jackal_robot(),
        hokuyo_ust10lx(),
        0.02,
        start=(-2, 3, 1.57),
    )
    sim.scan()  # compile
    t0 = time.perf_counter()
    for _ in range(50):
        r = sim.scan()
    per_scan = (time.perf_counter() - t0) / 50
    assert r.shape == (1081,) and np.isfinite(r).mean() > 0.9
    assert per_scan < 3e-3


# --- contact and drive limits -----------------------------------------------------------------


def test_driving_at_a_wall_collides_at_the_predicted_time():
    drive = RobotConfig(speed=1.0, max_accel=0.5)
    robot = ClosedLoopRobot(drive=drive, length=0.6, width=0.4, footprint_offset=0.1)
    wall = [[5.0, -2.0, 5.0, 2.0]]
    dt = 0.001
    sim = ClosedLoopSim(wall, NO_CIRCLES, robot, NO_NOISE, dt, start=(0.0, 0.0, 0.0))
    assert not sim.collided()
    # the front at 0.1 + 0.3 = 0.4 m ahead must cover 4.6 m: 1 m accelerating for 2 s, then 1 m/s
    predicted = 2.0 + (4.6 - 1.0) / 1.0
    while not sim.collided() and sim.time < 10:
        sim.step((2.0, 0.0))  # beyond the top speed: clipped to 1 m/s
    assert sim.collision_time == pytest.approx(predicted, abs=3 * dt)
    assert sim.velocity[0] == pytest.approx(1.0)
    assert sim.pose[0] + 0.4 == pytest.approx(5.0, abs=2e-3)


def test_circle_contact_at_a_corner_and_clear_pass():
    robot = ClosedLoopRobot(length=1.0, width=0.5)
    pose_corner = (0.0, 0.0, 0.0)
    # corner (0.5, 0.25): a circle of radius 0.1 centred 0.1 m diagonally away touches it
    near = 0.5 + 0.1 / math.sqrt(2), 0.25 + 0.1 / math.sqrt(2)
    touching = ClosedLoopSim(
        NO_SEGMENTS, [[*near, 0.1 + 1e-9]], robot, NO_NOISE, 0.1, start=pose_corner
    )
    clear = ClosedLoopSim(
        NO_SEGMENTS, [[*near, 0.1 - 1e-6]], robot, NO_NOISE, 0.1, start=pose_corner
    )
    assert touching.collided() and not clear.collided()


def test_polygon_hits_segment_fully_inside_and_crossing():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_hits(square, np.array([[0.2, 0.2, 0.4, 0.4]]), NO_CIRCLES)
    assert polygon_hits(square, np.array([[-1.0, 0.5, 2.0, 0.5]]), NO_CIRCLES)
    assert not polygon_hits(square, np.array([[1.1, -1.0, 1.1, 2.0]]), NO_CIRCLES)
    assert polygon_hits(square, NO_SEGMENTS, np.array([[0.5, 0.5, 0.01]]))  # circle inside


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(-1, 1)), min_size=1, max_size=60))
def test_ackermann_never_exceeds_its_steering_rate(commands):
    drive = RobotConfig(kind="ackermann", wheelbase=1.2, max_steering=0.5, max_steering_rate=0.8)
    dt = 0.05
    sim = ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, ClosedLoopRobot(drive=drive), NO_NOISE, dt)
    prev = sim.steering
    for cmd in commands:
        sim.step(cmd)
        assert abs(sim.steering - prev) <= 0.8 * dt + 1e-12
        assert abs(sim.steering) <= 0.5 + 1e-12
        v, w = sim.velocity
        assert w == pytest.approx(v * math.tan(sim.steering) / 1.2)
        prev = sim.steering


def test_diff_drive_limits_and_exact_circle():
    drive = RobotConfig(speed=1.0, max_accel=100.0, max_yaw_rate=1.0, max_yaw_accel=100.0)
    robot = ClosedLoopRobot(drive=drive, max_reverse_speed=0.2)
    sim = ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, robot, NO_NOISE, 0.01)
    sim.step((-5.0, 3.0))
    np.testing.assert_allclose(sim.velocity, [-0.2, 1.0])
    sim = ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, robot, NO_NOISE, 0.01)
    for _ in range(int(round(2 * math.pi / 0.01))):  # a full circle at 1 m/s, 1 rad/s
        sim.step((1.0, 1.0))
    np.testing.assert_allclose(sim.pose[:2], [0.0, 0.0], atol=0.02)
    np.testing.assert_allclose(sim.odom_pose, sim.pose)  # exact odometry without errors


def test_noisy_odometry_drifts_from_the_truth_deterministically():
    odo = OdometryConfig(wheel_scale_error=(0.002, 0.0), wheel_noise=0.02)
    robot = jackal_robot(odometry=odo)

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        sim = ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, robot, NO_NOISE, 0.02, seed, (1, 2, 0.5))
        for _ in range(500):
            sim.step((1.0, 0.2))
        return sim.pose, sim.odom_pose

    truth, odom = run(4)
    drift = np.hypot(*(odom[:2] - truth[:2]))
    # 10 m driven, 0.2 % scale error on one wheel: ~0.05 rad of heading, decimetres of drift
    assert 0.05 < drift < 0.6
    assert abs(odom[2] - truth[2]) < 0.1
    np.testing.assert_array_equal(run(4)[1], odom)
    assert not np.array_equal(run(5)[1], odom)  # the noise follows the seed
    np.testing.assert_array_equal(run(5)[0], truth)  # the truth does not


def test_bad_commands_and_dt_are_config_errors():
    sim = ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, ClosedLoopRobot(), NO_NOISE, 0.1)
    with pytest.raises(ConfigError):
        sim.step((1.0, math.nan))
    with pytest.raises(ConfigError):
        sim.step((1.0,))
    with pytest.raises(ConfigError):
        ClosedLoopSim(NO_SEGMENTS, NO_CIRCLES, ClosedLoopRobot(), NO_NOISE, 0.0)


# --- worlds -----------------------------------------------------------------------------------


def test_occupancy_walls_are_hit_at_the_right_range():
    res = 0.1
    grid = np.zeros((40, 60), dtype=np.float32)
    grid[10:30, 45] = 1.0  # a wall one cell thick, x ∈ [4.5, 4.6] relative to the origin
    grid[0:5, 0:5] = np.nan  # unknown cells are no walls
    origin = (-1.0, -2.0, 0.0)
    seg = occupancy_segments(grid, res, origin)
    assert len(seg) == 4  # the wall's outline, merged along its rows and columns
    world = world_from_occupancy(grid, res, origin)
    # from (0, 0) in the map: cell column 45 starts at x = -1 + 4.5 = 3.5
    sim = ClosedLoopSim.from_world(world, ClosedLoopRobot(), NO_NOISE, 0.1, start=(0.0, 0.0, 0.0))
    r = sim.true_ranges()
    ahead = np.argmin(np.abs(sim.beam_angles))
    assert r[ahead] == pytest.approx(3.5, abs=1e-12)
    # a beam at 10° meets the wall's face at 3.5 / cos(10°), within its span y ∈ [-1, 1]
    a = np.argmin(np.abs(sim.beam_angles - math.radians(10)))
    assert r[a] == pytest.approx(3.5 / math.cos(sim.beam_angles[a]), abs=1e-9)
    assert np.isinf(r[np.abs(sim.beam_angles) > math.atan2(1.0, 3.5) + 0.01]).all()


def test_occupancy_segments_rotated_origin_and_blocks():
    grid = np.zeros((3, 4))
    grid[1, 1:3] = 0.9  # a 2 × 1 block
    seg = occupancy_segments(grid, 0.5, (1.0, 1.0, math.pi / 2))
    assert len(seg) == 4
    ends = np.round(np.vstack([seg[:, :2], seg[:, 2:]]), 9)
    # rotated by 90°: local x → world +y, local y → world -x
    expect = {(0.5, 1.5), (0.5, 2.5), (0.0, 2.5), (0.0, 1.5)}
    assert {tuple(p) for p in ends} == expect


def test_boxes_and_builtin_worlds():
    world = obstacle_world(boxes=[[2.0, 0.0, math.pi / 4, 1.0, 1.0]])
    sim = ClosedLoopSim.from_world(world, ClosedLoopRobot(length=0.2, width=0.2), NO_NOISE, 0.1)
    r = sim.true_ranges()
    ahead = np.argmin(np.abs(sim.beam_angles))
    assert r[ahead] == pytest.approx(2.0 - math.sqrt(0.5), abs=1e-12)  # the diamond's corner
    office = world_from_builtin("office")
    np.testing.assert_array_equal(office.segments, get_world("office").segments)
    assert office.circles.shape == (0, 3)
    cfg = NO_NOISE.model_copy(update={"max_range": 60.0})
    start = get_world("office").start_pose
    sim = ClosedLoopSim.from_world(office, ClosedLoopRobot(), cfg, 0.1, start=start)
    assert not sim.collided()
    r = sim.true_ranges()
    assert np.isfinite(r).all()  # inside the building every beam meets a wall
    lp = sim.laser_pose
    ref = cast_rays(
        np.full(360, lp[0]), np.full(360, lp[1]), lp[2] + sim.beam_angles, office.segments, 60.0
    )
    np.testing.assert_allclose(r, ref, rtol=1e-14)
