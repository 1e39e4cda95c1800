"""``Rep105Fusion``: the odom filter (wheels, IMU) never sees absolute inputs, so its pose is
continuous; the global filter starts at and follows absolute poses / GPS; and
``map → odom`` is what takes the odom pose to the global one."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import WheelSample
from surveyor.odometry.gps_enu import EnuFix
from surveyor.odometry.rep105_fusion import Rep105Fusion

DT = 0.1  # s between wheel samples
V, W = 1.0, 0.1  # m/s, rad/s: a wide left curve
MAP_FROM_ODOM = np.array([2.0, -1.0, 0.3])
# Before wheel sample k: an absolute pose / an ENU fix to fuse, or None.
PoseSource = Callable[[int, WheelSample], "np.ndarray | None"]
FixSource = Callable[[int, WheelSample], "EnuFix | None"]


def _drive(n: int = 200, v: float = V, w: float = W) -> list[WheelSample]:
    """Wheel samples of a constant-twist drive, their poses exact (odom frame)."""
    out, p = [], np.zeros(3)
    for k in range(n):
        out.append(WheelSample(k * DT, p.copy(), v, w))
        p = se2.compose(p, _arc(v * DT, w * DT))
    return out


def _arc(ds: float, dth: float) -> np.ndarray:
    chord = ds * float(np.sinc(dth / (2 * np.pi)))
    return np.array([chord * math.cos(dth / 2), chord * math.sin(dth / 2), dth])


def _fusion(global_filter: bool = True) -> Rep105Fusion:
    return Rep105Fusion(FusionConfig(), use_imu_rate=False, global_filter=global_filter)


def _angle(a: float) -> float:
    return abs(float(se2.wrap_angle(a)))


def _run(
    f: Rep105Fusion,
    samples: list[WheelSample],
    absolute: PoseSource | None = None,
    gps: FixSource | None = None,
) -> tuple[np.ndarray, list[np.ndarray | None]]:
    """Feed the samples; before sample k, ``absolute(k, s)`` / ``gps(k, s)`` may return an
    absolute pose / an ENU fix to fuse. The odom and global poses after each sample."""
    odom: list[np.ndarray] = []
    glob: list[np.ndarray | None] = []
    for k, s in enumerate(samples):
        if absolute is not None and (p := absolute(k, s)) is not None:
            f.pose(s.stamp, p)
        if gps is not None and (fix := gps(k, s)) is not None:
            f.gps(fix)
        f.wheel(s)
        odom.append(f.odom.pose)
        glob.append(f.global_.pose if f.global_ready and f.global_ is not None else None)
    return np.array(odom), glob


def _every_second(offset: np.ndarray, start: int = 0) -> PoseSource:
    """Absolute poses ``offset ∘ wheel pose`` once a second from sample ``start`` on."""
    return lambda k, s: se2.compose(offset, s.pose) if k >= start and k % 10 == 0 else None


# --- the odom filter ---------------------------------------------------------------------------


def test_odom_filter_follows_the_wheels() -> None:
    samples = _drive()
    odom, _ = _run(_fusion(), samples)
    truth = np.array([s.pose for s in samples])
    assert np.abs(odom[:, :2] - truth[:, :2]).max() < 0.01
    assert max(_angle(a) for a in odom[:, 2] - truth[:, 2]) < 1e-3


def test_odom_pose_never_jumps_when_absolute_poses_or_gps_arrive() -> None:
    samples = _drive()
    plain, _ = _run(_fusion(), samples)
    # absolute poses 2 m and 0.3 rad away from odom, then GPS fixes 10 m away: the global
    # filter takes them, the odom filter must not move at all
    f = _fusion()
    jumps = np.array([2.0, -1.0, 0.3])

    def gps(k: int, s: WheelSample) -> EnuFix:
        return EnuFix(s.stamp, np.array([*(s.pose[:2] + 10.0), 0.0]), None)

    odom, glob = _run(f, samples, _every_second(jumps, start=50), gps)
    assert f.global_ready and glob[50] is not None  # the global filter did take them
    np.testing.assert_array_equal(odom, plain)
    steps = np.linalg.norm(np.diff(odom[:, :2], axis=0), axis=1)
    assert steps.max() < 1.05 * V * DT  # continuous: no step longer than the wheels drove


# --- the global filter -------------------------------------------------------------------------


def test_no_global_filter_before_an_absolute_input() -> None:
    f = _fusion()
    _run(f, _drive(50))
    assert not f.global_ready and f.map_to_odom() is None
    assert f.filters() == [f.odom]


def test_without_a_global_filter_absolute_inputs_are_ignored() -> None:
    f = _fusion(global_filter=False)
    odom, glob = _run(f, _drive(100), _every_second(MAP_FROM_ODOM))
    assert f.global_ is None and not f.global_ready and f.map_to_odom() is None
    assert all(g is None for g in glob)
    np.testing.assert_array_equal(odom, _run(_fusion(), _drive(100))[0])


def test_absolute_inputs_wait_for_the_next_wheel_sample() -> None:
    f = _fusion()
    samples = _drive(20)
    _run(f, samples)
    f.pose(samples[-1].stamp, se2.compose(MAP_FROM_ODOM, f.odom.pose))
    assert not f.global_ready  # queued, in stamp order, until a wheel sample comes
    f.finish()  # the end of the log fuses what waits
    assert f.global_ready
    np.testing.assert_allclose(f.map_to_odom(), MAP_FROM_ODOM, atol=1e-9)


def test_global_filter_starts_at_the_first_absolute_pose() -> None:
    samples = _drive()
    odom, glob = _run(_fusion(), samples, _every_second(MAP_FROM_ODOM, start=50))
    assert all(g is None for g in glob[:50])
    np.testing.assert_allclose(glob[50], se2.compose(MAP_FROM_ODOM, samples[50].pose), atol=1e-9)
    # and stays on the absolute poses, which agree with the odometry
    for k in range(50, len(samples)):
        want = se2.compose(MAP_FROM_ODOM, odom[k])
        assert np.hypot(*(glob[k][:2] - want[:2])) < 0.02
        assert _angle(glob[k][2] - want[2]) < 0.005


def test_global_filter_moves_toward_a_shifted_absolute_pose() -> None:
    samples = _drive(120)
    f = _fusion()
    _run(f, samples[:100], _every_second(MAP_FROM_ODOM))
    assert f.global_ is not None
    before = f.global_.pose
    odom_before = f.odom.pose
    s = samples[100]
    target = se2.compose(MAP_FROM_ODOM, s.pose) + np.array([0.3, 0.0, 0.0])  # 0.3 m east
    f.pose(s.stamp, target)
    f.wheel(s)
    expect = se2.compose(MAP_FROM_ODOM, f.odom.pose)  # where it would be without the shift
    after = f.global_.pose
    moved = after[:2] - expect[:2]
    assert 0.05 < moved[0] < 0.3  # toward the shifted pose, not past it
    assert abs(moved[1]) < 0.05
    assert np.hypot(*(after[:2] - target[:2])) < np.hypot(*(before[:2] - target[:2]))
    # the odom filter only drove on
    np.testing.assert_allclose(
        f.odom.pose, se2.compose(odom_before, _arc(V * DT, W * DT)), atol=2e-3
    )


def test_map_to_odom_follows_absolute_poses_that_move() -> None:
    """The localization corrects the odometry's drift: poses offset by a new transform pull
    map → odom over to it, and the odom pose stays continuous meanwhile."""
    samples = _drive(400)
    moved = se2.compose(MAP_FROM_ODOM, [0.25, -0.15, 0.05])

    def poses(k: int, s: WheelSample) -> np.ndarray | None:
        if k % 5:
            return None
        return se2.compose(MAP_FROM_ODOM if k < 150 else moved, s.pose)

    f = _fusion()
    odom, _ = _run(f, samples, poses)
    m2o = f.map_to_odom()
    assert m2o is not None
    assert np.hypot(*(m2o[:2] - moved[:2])) < 0.02 and _angle(m2o[2] - moved[2]) < 0.005
    assert np.linalg.norm(np.diff(odom[:, :2], axis=0), axis=1).max() < 1.05 * V * DT


def test_gps_starts_the_global_filter_once_the_track_spreads() -> None:
    samples = _drive(200)
    f = _fusion()
    init = f.cfg.gps.init_distance

    def gps(k: int, s: WheelSample) -> EnuFix | None:
        if k % 10:
            return None
        return EnuFix(
            s.stamp,
            np.array([*se2.transform_points(MAP_FROM_ODOM, s.pose[None, :2])[0], 0.0]),
            None,
        )

    _, glob = _run(f, samples, gps=gps)
    first = next(k for k, g in enumerate(glob) if g is not None)
    # A fix every second; the one at 0 s comes before the first wheel sample (nothing to fuse
    # it into). On this 10 m radius curve the fix at 6 s is 4.95 m from the one at 1 s, the
    # one at 7 s 5.91 m: that one starts the filter.
    chord = [2 * V / W * math.sin(W * (t - 1.0) / 2) for t in (6.0, 7.0)]
    assert chord[0] < init <= chord[1]
    assert first == 70
    m2o = f.map_to_odom()
    assert m2o is not None
    # GPS gives no heading: the fit of the track does (fixes without noise here)
    assert np.hypot(*(m2o[:2] - MAP_FROM_ODOM[:2])) < 0.05
    assert _angle(m2o[2] - MAP_FROM_ODOM[2]) < 0.01


# --- map → odom --------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-50, 50),
    y=st.floats(-50, 50),
    yaw=st.floats(-math.pi, math.pi),
    v=st.floats(0.0, 2.0),
    w=st.floats(-0.5, 0.5),
    stop=st.integers(30, 150),
)
def test_global_is_map_to_odom_composed_with_odom(
    x: float, y: float, yaw: float, v: float, w: float, stop: int
) -> None:
    # A twist inside the rest band (noise.zero_speed_threshold / zero_yaw_rate_threshold)
    # is a parked robot by design: the odom filter holds still and map → odom takes up the
    # turn. The property is about a robot that moves.
    rest = FusionConfig().noise
    assume(abs(v) >= rest.zero_speed_threshold or abs(w) >= rest.zero_yaw_rate_threshold)
    offset = np.array([x, y, yaw])
    f = _fusion()
    _run(f, _drive(stop, v, w), _every_second(offset))
    m2o = f.map_to_odom()
    assert m2o is not None and f.global_ is not None
    assert f.global_.time == f.odom.time  # map_to_odom brought the global filter to odom time
    glob = f.global_.pose
    composed = se2.compose(m2o, f.odom.pose)
    np.testing.assert_allclose(composed[:2], glob[:2], atol=1e-9)
    assert _angle(composed[2] - glob[2]) < 1e-9
    # absolute poses consistent with the odometry: map → odom is their offset
    # (within the absolute poses' own heading noise, 0.05 rad: a robot turning slowly in place
    # gives the heading little to converge on in 30 steps)
    assert np.hypot(*(m2o[:2] - offset[:2])) < 0.05 and _angle(m2o[2] - offset[2]) < 0.05


def test_map_to_odom_is_taken_at_the_odom_filters_time() -> None:
    f = _fusion()
    samples = _drive(60)
    _run(f, samples, _every_second(MAP_FROM_ODOM))
    assert f.global_ is not None
    f.odom.predict(samples[-1].stamp + 0.5)  # the odom filter alone moved on 0.5 m
    m2o = f.map_to_odom()
    assert m2o is not None and f.global_.time == f.odom.time
    assert np.hypot(*(m2o[:2] - MAP_FROM_ODOM[:2])) < 0.02
    assert _angle(m2o[2] - MAP_FROM_ODOM[2]) < 0.005


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_both_filter_kinds_keep_the_odom_filter_continuous(kind: str) -> None:
    cfg = FusionConfig.model_validate({"filter": {"kind": kind}})
    samples = _drive(200)
    plain, _ = _run(Rep105Fusion(cfg, False, True), samples)
    f = Rep105Fusion(cfg, False, True)
    odom, glob = _run(f, samples, _every_second(MAP_FROM_ODOM, start=20))
    np.testing.assert_array_equal(odom, plain)
    # The global filter sits on the absolute poses (the UKF's odom filter drifts from the
    # wheels: 0.15 m after this 20 m curve, measured; map -> odom takes that up).
    want = se2.compose(MAP_FROM_ODOM, samples[-1].pose)
    assert np.hypot(*(glob[-1][:2] - want[:2])) < 0.01
    m2o = f.map_to_odom()
    assert m2o is not None and f.global_ is not None
    np.testing.assert_allclose(se2.compose(m2o, f.odom.pose)[:2], f.global_.pose[:2], atol=1e-9)
