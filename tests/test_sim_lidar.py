"""Ray casting: analytic ranges in a square room, hypothesis checks of ray-segment hits."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.sim.config import SimConfig
from surveyor.sim.lidar import cast_rays, ray_segment_distance
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import World, polygon

coord = st.floats(-50, 50, allow_nan=False)


def _square_room(half: float = 5.0) -> World:
    seg = np.array(polygon([(-half, -half), (half, -half), (half, half), (-half, half)]))
    return World("square", seg, np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]), closed=False)


def _quiet_lidar(**extra: object) -> SimConfig:
    lidar = {"range_noise": 0.0, "dropout_prob": 0.0, "offset": (0.0, 0.0, 0.0)} | extra
    return SimConfig.model_validate({"lidar": lidar, "duration": 0.05})


def _first_scan(world: World, cfg: SimConfig):
    scans = []

    class Sink:
        def write(self, topic, message, log_time=None):
            if topic == "/scan":
                scans.append(message)

    simulate(world, cfg, seed=0, sink=Sink())
    return scans[0]


def test_square_room_ranges_are_analytic() -> None:
    scan = _first_scan(_square_room(5.0), _quiet_lidar(beams=360))
    a = scan.angles
    expected = 5.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    assert len(scan.ranges) == 360
    assert scan.angle_min == -math.pi and math.isclose(scan.angle_increment, 2 * math.pi / 360)
    np.testing.assert_allclose(scan.ranges, expected, rtol=1e-6)


def test_sensor_offset_and_partial_fov() -> None:
    cfg = _quiet_lidar(beams=181, fov=math.pi, offset=(1.0, 0.5, math.pi / 2))
    scan = _first_scan(_square_room(5.0), cfg)
    # the laser sits at (1, 0.5) facing +y; beam angles span [-pi/2, pi/2] in its frame
    assert math.isclose(scan.angles[-1], math.pi / 2, abs_tol=1e-9)
    world_a = scan.angles + math.pi / 2
    ox, oy = 1.0, 0.5
    c, s = np.cos(world_a), np.sin(world_a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (5 - ox) / c, np.where(c < 0, (-5 - ox) / c, np.inf))
        ty = np.where(s > 0, (5 - oy) / s, np.where(s < 0, (-5 - oy) / s, np.inf))
    np.testing.assert_allclose(scan.ranges, np.minimum(tx, ty), rtol=1e-6)


def test_max_range_and_no_return_values() -> None:
    room = _square_room(5.0)
    scan = _first_scan(room, _quiet_lidar(max_range=5.5))
    a = scan.angles
    true = 5.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    far = true > 5.5
    assert far.any() and (~far).any()
    assert np.isinf(scan.ranges[far]).all()
    assert np.isnan(
        _first_scan(room, _quiet_lidar(max_range=5.5, no_return_value="nan")).ranges[far]
    ).all()
    mr = _first_scan(room, _quiet_lidar(max_range=5.5, no_return_value="max_range"))
    np.testing.assert_array_equal(mr.ranges[far], np.float32(5.5))
    assert not mr.valid_mask()[far].any()


def test_dropouts_and_noise_statistics() -> None:
    cfg = SimConfig.model_validate(
        {
            "lidar": {"beams": 2000, "range_noise": 0.05, "dropout_prob": 0.1, "offset": (0, 0, 0)},
            "duration": 0.05,
        }
    )
    scan = _first_scan(_square_room(5.0), cfg)
    a = scan.angles
    true = 5.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    dropped = np.isnan(scan.ranges)
    assert 0.06 < dropped.mean() < 0.14
    err = scan.ranges[~dropped] - true[~dropped]
    assert abs(err.mean()) < 0.01
    assert 0.04 < err.std() < 0.06


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord, coord, coord, st.floats(0.02, 0.98))
def test_ray_towards_a_point_of_a_segment_hits_it_there(x1, y1, x2, y2, ox, oy, u) -> None:
    px, py = x1 + u * (x2 - x1), y1 + u * (y2 - y1)
    dist = math.hypot(px - ox, py - oy)
    seg_len = math.hypot(x2 - x1, y2 - y1)
    if dist < 1e-3 or seg_len < 1e-3:
        return
    dx, dy = (px - ox) / dist, (py - oy) / dist
    # skip near-grazing rays, where the hit is ill-conditioned
    if abs(dx * (y2 - y1) - dy * (x2 - x1)) / seg_len < 1e-3:
        return
    t = ray_segment_distance(ox, oy, dx, dy, x1, y1, x2, y2)
    assert math.isclose(t, dist, rel_tol=1e-6, abs_tol=1e-6)
    assert math.isinf(ray_segment_distance(ox, oy, -dx, -dy, x1, y1, x2, y2))


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord, coord, coord, st.floats(-math.pi, math.pi))
def test_any_reported_hit_lies_on_segment_and_ray(x1, y1, x2, y2, ox, oy, ang) -> None:
    dx, dy = math.cos(ang), math.sin(ang)
    t = ray_segment_distance(ox, oy, dx, dy, x1, y1, x2, y2)
    if math.isinf(t):
        return
    hx, hy = ox + t * dx, oy + t * dy
    assert t >= 0
    ex, ey = x2 - x1, y2 - y1
    seg_len2 = ex * ex + ey * ey
    u = ((hx - x1) * ex + (hy - y1) * ey) / seg_len2
    assert -1e-6 <= u <= 1 + 1e-6
    off_line = abs((hx - x1) * ey - (hy - y1) * ex) / math.sqrt(seg_len2)
    assert off_line < 1e-6 * (1 + t + math.sqrt(seg_len2))


def test_cast_rays_matches_numpy_reference() -> None:
    rng = np.random.default_rng(4)
    seg = rng.uniform(-10, 10, (40, 4))
    ox, oy = rng.uniform(-10, 10, (2, 500))
    ang = rng.uniform(-np.pi, np.pi, 500)
    got = cast_rays(ox, oy, ang, seg, 12.0)
    d = np.stack([np.cos(ang), np.sin(ang)], 1)[:, None, :]
    p1 = seg[None, :, :2]
    e = seg[None, :, 2:] - p1
    q = p1 - np.stack([ox, oy], 1)[:, None, :]
    den = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    t = (q[..., 0] * e[..., 1] - q[..., 1] * e[..., 0]) / den
    u = (q[..., 0] * d[..., 1] - q[..., 1] * d[..., 0]) / den
    t = np.where((t >= 0) & (u >= 0) & (u <= 1), t, np.inf).min(axis=1)
    want = np.where(t <= 12.0, t, np.inf)
    np.testing.assert_allclose(got, want, rtol=1e-9)
    assert np.isfinite(want).sum() > 100


def _wall_distance(world: World, pts: np.ndarray) -> np.ndarray:
    a = world.segments[:, :2]
    ab = world.segments[:, 2:] - a
    u = np.clip(((pts[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
    return np.linalg.norm(a + u[..., None] * ab - pts[:, None], axis=-1).min(1)


def test_scan_points_land_on_walls_when_placed_with_ground_truth() -> None:
    from surveyor.sim.worlds import get_world

    world = get_world("office")
    scans = []

    class Sink:
        def write(self, topic, message, log_time=None):
            if topic == "/scan":
                scans.append(message)

    cfg = SimConfig.model_validate({"duration": 20.0, "lidar": {"dropout_prob": 0.0}})
    res = simulate(world, cfg, seed=2, sink=Sink())
    offset = np.asarray(cfg.lidar.offset)
    for scan, pose in zip(scans[::20], res.scan_truth.se2()[::20], strict=True):
        pts = se2.transform_points(se2.compose(pose, offset), scan.to_points())
        assert np.percentile(_wall_distance(world, pts), 99) < 5 * cfg.lidar.range_noise


def test_motion_distortion_needs_per_beam_poses() -> None:
    from surveyor.sim.worlds import get_world

    world = get_world("loop")
    scans = []

    class Sink:
        def write(self, topic, message, log_time=None):
            if topic == "/scan":
                scans.append(message)

    cfg = SimConfig.model_validate(
        {
            "duration": 12.0,
            "robot": {"speed": 2.0},
            "lidar": {"dropout_prob": 0.0, "range_noise": 0.0, "motion_distortion": True},
        }
    )
    res = simulate(world, cfg, seed=0, sink=Sink())
    scan = scans[-10]
    t_true = res.scan_truth.stamps[-10] - cfg.clock.start_time
    ok = scan.valid_mask()
    beam_t = t_true + np.arange(len(scan.ranges)) * scan.time_increment
    laser = se2.compose(res.motion.pose_at(beam_t), np.asarray(cfg.lidar.offset))[ok]
    r = scan.ranges[ok].astype(np.float64)
    a = laser[:, 2] + scan.angles[ok]
    per_beam = laser[:, :2] + r[:, None] * np.stack([np.cos(a), np.sin(a)], 1)
    one_pose = se2.transform_points(
        se2.compose(res.scan_truth.se2()[-10], np.asarray(cfg.lidar.offset)), scan.to_points()
    )
    assert scan.time_increment > 0
    assert _wall_distance(world, per_beam).max() < 1e-4
    assert np.percentile(_wall_distance(world, one_pose), 90) > 0.02
