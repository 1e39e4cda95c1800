"""Planar EKF: models, gating, and fusion against the simulator's ground truth."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2, se3
from surveyor.core.config import load_config
from surveyor.core.messages import Imu, Message, NavSatFix, Odometry, PoseStamped
from surveyor.core.trajectory import Trajectory
from surveyor.odometry.ekf import (
    PlanarEKF,
    StateLayout,
    make_filter,
    propagate,
    propagate_jacobian,
)
from surveyor.odometry.fusion_config import FilterOptions, FusionConfig
from surveyor.odometry.fusion_run import FusionResult, fuse_messages
from surveyor.odometry.fusion_topics import FusionTopics
from surveyor.odometry.gating import ChiSquaredGate, chi2_threshold, mahalanobis2
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world

# ------------------------------------------------------------------------------------ gating


def test_chi2_thresholds_are_the_textbook_quantiles() -> None:
    assert chi2_threshold(0.95, 1) == pytest.approx(3.841, abs=1e-3)
    assert chi2_threshold(0.999, 2) == pytest.approx(13.816, abs=1e-3)
    assert chi2_threshold(0.99, 3) == pytest.approx(11.345, abs=1e-3)
    with pytest.raises(ValueError):
        chi2_threshold(1.0, 2)


def test_mahalanobis_and_gate_counts_per_kind() -> None:
    s = np.diag([4.0, 1.0])
    assert mahalanobis2(np.array([2.0, 1.0]), s) == pytest.approx(2.0)
    assert mahalanobis2(np.array([1.0]), np.array([[-1.0]])) == math.inf  # not PD: reject
    gate = ChiSquaredGate(0.99)
    assert gate.test("gps", 1.0, 2)
    assert not gate.test("gps", 50.0, 2)
    assert gate.test("pose", 50.0, 2) is False
    assert gate.stats.as_dict()["gps"] == {"accepted": 1, "rejected": 1, "forced": 0}
    assert gate.stats.rejected["pose"] == 1
    off = ChiSquaredGate(0.99, enabled=False)
    assert off.test("gps", 1e9, 2)


def test_gate_lets_one_through_after_a_streak() -> None:
    gate = ChiSquaredGate(0.99, max_consecutive_rejections=3)
    results = [gate.test("gps", 100.0, 2) for _ in range(5)]
    assert results == [False, False, False, True, False]
    assert gate.stats.forced["gps"] == 1


def test_gate_only_gates_the_listed_kinds() -> None:
    gate = ChiSquaredGate(0.99, kinds=frozenset({"gps"}))
    assert gate.test("wheel", 1e6, 2)
    assert not gate.test("gps", 1e6, 2)


# ------------------------------------------------------------------------------ motion model


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-math.pi, math.pi),
    st.floats(-2, 2),
    st.floats(-1.5, 1.5),
    st.floats(-1, 1),
    st.floats(0.001, 0.2),
)
def test_jacobian_matches_finite_differences(
    x: float, y: float, th: float, v: float, w: float, a: float, dt: float
) -> None:
    layout = StateLayout(accel=True, gyro_bias=True)
    state = np.array([x, y, th, v, w, a, 0.01])
    jac = propagate_jacobian(state, dt, layout)
    num = np.zeros_like(jac)
    h = 1e-6
    for i in range(layout.n):
        d = np.zeros(layout.n)
        d[i] = h
        hi = propagate(state[None] + d, dt, layout)[0]
        lo = propagate(state[None] - d, dt, layout)[0]
        diff = hi - lo
        diff[2] = se2.wrap_angle(diff[2])
        num[:, i] = diff / (2 * h)
    np.testing.assert_allclose(jac, num, atol=1e-6)


def test_constant_turn_closes_a_circle() -> None:
    f = PlanarEKF()
    f.initialize(0.0, [1.0, 2.0, 0.3], velocity=(1.0, 0.5))
    f.predict(2 * math.pi / 0.5)
    assert np.linalg.norm(f.pose[:2] - [1.0, 2.0]) < 0.01
    assert abs(se2.wrap_angle(f.pose[2] - 0.3)) < 1e-9
    p = f.p
    assert np.allclose(p, p.T) and np.linalg.eigvalsh(p).min() > 0


def test_twist_and_pose_delta_updates_agree() -> None:
    a, b = PlanarEKF(), PlanarEKF()
    for f in (a, b):
        f.initialize(0.0, [0.0, 0.0, 0.0], velocity=(0.0, 0.0))
    v, w, dt = 0.8, 0.4, 0.1
    delta = np.array([v / w * math.sin(w * dt), v / w * (1 - math.cos(w * dt)), w * dt])
    for k in range(1, 30):
        a.update_twist(k * dt, v, w, [0.05, 0.05])
        b.update_pose_delta(k * dt, delta, dt, [0.05, 0.05])
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    assert a.x[3] == pytest.approx(v, abs=1e-3) and a.x[4] == pytest.approx(w, abs=1e-3)


def test_orientation_yaw_is_relative_to_its_first_reading() -> None:
    f = PlanarEKF()
    f.initialize(0.0, [0.0, 0.0, 1.0], velocity=(0.0, 0.0))
    assert f.update_yaw(0.0, -2.0, 0.01)  # sets the offset, no correction
    assert f.pose[2] == pytest.approx(1.0)
    for k in range(1, 20):
        f.update_yaw(0.05 * k, -2.0 + 0.1, 0.01)  # the IMU says: turned by +0.1 rad
    assert f.pose[2] == pytest.approx(1.1, abs=0.01)


def test_absolute_pose_pulls_the_estimate_and_a_wild_one_is_rejected() -> None:
    f = PlanarEKF()
    f.initialize(0.0, [0.0, 0.0, 0.0], np.diag([1.0, 1.0, 0.1]), velocity=(0.0, 0.0))
    cov = np.diag([0.01, 0.01, 0.001])
    assert f.update_pose(0.1, [0.5, -0.5, 0.2], cov)
    assert np.allclose(f.pose, [0.5, -0.5, 0.2], atol=0.02)
    assert not f.update_pose(0.2, [30.0, 0.0, 0.2], cov)
    assert f.gate.stats.rejected["pose"] == 1
    assert np.allclose(f.pose[:2], [0.5, -0.5], atol=0.05)


def test_gps_jumps_of_20m_are_rejected_and_normal_fixes_accepted() -> None:
    rng = np.random.default_rng(3)
    f = make_filter(FilterOptions(kind="ekf"))
    f.initialize(0.0, [0.0, 0.0, 0.0], np.diag([1.0, 1.0, 0.01]), velocity=(1.0, 0.1))
    dt, n = 0.02, 6000  # 120 s of a circle of radius 10 m, GPS at 5 Hz
    jumps = 0
    for k in range(1, n + 1):
        t = k * dt
        f.update_twist(t, 1.0 + 0.02 * rng.standard_normal(), None, 0.05)
        f.update_yaw_rate(t, 0.1 + 0.005 * rng.standard_normal(), 0.01)
        if k % 10 == 0:
            th = 0.1 * t
            truth = np.array([10 * math.sin(th), 10 * (1 - math.cos(th))])
            z = truth + 0.5 * rng.standard_normal(2)
            if (k // 10) % 25 == 0:
                ang = rng.uniform(0, 2 * math.pi)
                z = z + 20.0 * np.array([math.cos(ang), math.sin(ang)])
                jumps += 1
            f.update_position(t, z, 0.5)
    stats = f.gate.stats
    assert jumps == 24
    assert stats.rejected["gps"] >= jumps
    normal = n // 10 - jumps
    assert stats.accepted["gps"] >= 0.98 * normal  # the 0.999 gate keeps honest fixes
    assert stats.rejected["gps"] <= jumps + 0.02 * normal
    th = 0.1 * n * dt
    truth = np.array([10 * math.sin(th), 10 * (1 - math.cos(th))])
    assert np.linalg.norm(f.pose[:2] - truth) < 1.0


# ------------------------------------------------------------------------ simulated fusion


class _Sink:
    def __init__(self) -> None:
        self.messages: list[tuple[str, Message]] = []

    def write(self, topic: str, message: object, log_time: float | None = None) -> None:
        if not isinstance(message, list):  # tf lists are not used here
            self.messages.append((topic, message))  # type: ignore[arg-type]


@dataclass(frozen=True)
class SimRun:
    sim: SimResult
    messages: tuple[tuple[str, Message], ...]


@lru_cache(maxsize=4)
def simulated_run(kind: str = "diff_drive", duration: float = 60.0, gps: bool = True) -> SimRun:
    """A lidar-free simulated drive (shared by the EKF and UKF tests of one session)."""
    cfg = load_config(
        SimConfig,
        None,
        [
            "lidar.enabled=false",
            f"robot.kind={kind}",
            f"duration={duration}",
            f"gps.enabled={str(gps).lower()}",
        ],
    )
    sink = _Sink()
    res = simulate(get_world("loop"), cfg, seed=4, sink=sink)
    return SimRun(res, tuple(sink.messages))


def sim_topics(run: SimRun) -> FusionTopics:
    gps = "/gps/fix" if run.sim.config.gps.enabled else None
    return FusionTopics("/odom", "Odometry", "/imu", gps, None)


_FUSED: dict[tuple[int, tuple[str, ...]], FusionResult] = {}


def fuse_sim(run: SimRun, *overrides: str) -> FusionResult:
    """Fuse a simulated run (results cached: the EKF and UKF tests share them)."""
    key = (id(run), overrides)
    if key not in _FUSED:
        cfg = load_config(FusionConfig, None, list(overrides))
        _FUSED[key] = fuse_messages(run.messages, sim_topics(run), cfg)
    return _FUSED[key]


def truth_in_odom(run: SimRun, stamps: np.ndarray) -> np.ndarray:
    """Ground-truth base_link poses at ``stamps`` in the odom frame (odom starts at truth 0)."""
    res = run.sim
    start = res.motion.pose[0]
    t = stamps - res.config.clock.start_time
    return se2.compose(se2.inverse(start), res.motion.pose_at(t))


def heading_errors(run: SimRun, traj: Trajectory) -> np.ndarray:
    gt = truth_in_odom(run, traj.stamps)
    return se2.wrap_angle(traj.se2()[:, 2] - gt[:, 2])


def position_errors(run: SimRun, traj: Trajectory) -> np.ndarray:
    gt = truth_in_odom(run, traj.stamps)
    return np.linalg.norm(traj.se2()[:, :2] - gt[:, :2], axis=1)


def test_ekf_with_imu_beats_wheel_only_on_heading_drift() -> None:
    run = simulated_run()
    r = fuse_sim(run)
    wheel = heading_errors(run, r.wheel)
    fused = heading_errors(run, r.fused)
    rms = lambda e: float(np.sqrt(np.mean(e * e)))  # noqa: E731
    # the sim's wheels drift ~0.004 rad/s in heading, its gyro bias is 0.001 rad/s
    assert rms(wheel) > 0.03
    assert rms(fused) < 0.3 * rms(wheel), (rms(fused), rms(wheel))
    assert abs(fused[-1]) < 0.3 * abs(wheel[-1])
    assert position_errors(run, r.fused).max() < 0.5 * position_errors(run, r.wheel).max()
    rep = r.report()
    assert rep["messages_used"]["/odom"] == run.sim.counts["/odom"]
    assert rep["messages_used"]["/imu"] == run.sim.counts["/imu"]
    assert sum(rep["gate_rejections"]["odom"].values()) <= 0.001 * run.sim.counts["/imu"]


def test_imu_off_falls_back_to_wheel_yaw_rate() -> None:
    run = simulated_run()
    r = fuse_sim(run, "fuse.imu_yaw_rate=false")
    # without the gyro the filter can only follow the wheels
    wheel = heading_errors(run, r.wheel)
    fused = heading_errors(run, r.fused)
    assert abs(fused[-1] - wheel[-1]) < 0.05
    assert r.info["wheel_yaw_rates_fused"] == len(r.wheel) - 1


def test_global_filter_rejects_injected_gps_jumps() -> None:
    run = simulated_run()
    origin = run.sim.config.gps.origin
    msgs: list[tuple[str, Message]] = []
    jumps = 0
    k = 0
    for topic, m in run.messages:
        if topic == "/gps/fix" and isinstance(m, NavSatFix):
            k += 1
            if k > 50 and k % 10 == 0:  # after the global filter started
                e, n, u = pymap3d.geodetic2enu(m.latitude, m.longitude, m.altitude, *origin)
                lat, lon, alt = pymap3d.enu2geodetic(e + 20.0, n, u, *origin)
                m = NavSatFix(m.stamp, m.frame_id, lat, lon, alt, m.status, m.covariance)
                jumps += 1
        msgs.append((topic, m))
    # ENU about the sim's own origin, so that map = ENU = the sim's map frame (heading 0)
    cfg = load_config(FusionConfig, None, ["fuse.gps=true", f"gps.origin={list(origin)}"])
    r = fuse_messages(msgs, sim_topics(run), cfg)
    gate = r.gate["global"]["gps"]
    assert jumps >= 20
    assert gate["rejected"] >= jumps
    assert gate["rejected"] <= jumps + 0.02 * gate["accepted"]
    assert gate["forced"] == 0
    assert r.fused_global is not None and len(r.fused_global) > 0.9 * len(r.fused)
    gt = run.sim.motion.pose_at(r.fused_global.stamps - run.sim.config.clock.start_time)
    err = np.linalg.norm(r.fused_global.se2()[:, :2] - gt[:, :2], axis=1)
    assert np.median(err) < 0.5 and err[-1] < 1.0


def test_absolute_poses_drive_the_global_filter_and_a_wrong_one_is_rejected() -> None:
    run = simulated_run()
    rng = np.random.default_rng(1)
    t0 = run.sim.config.clock.start_time
    msgs: list[tuple[str, Message]] = []
    next_pose, wrong = 0.0, 0
    for topic, m in run.messages:
        msgs.append((topic, m))
        stamp = getattr(m, "stamp", None)
        if topic == "/odom" and stamp is not None and stamp - t0 >= next_pose:
            # a localization result every 2 s: the true map pose with 5 cm noise
            p = run.sim.motion.pose_at(np.array([stamp - t0]))[0]
            p[:2] += 0.05 * rng.standard_normal(2)
            if next_pose in (20.0, 40.0):  # AMCL jumping to a wrong place
                p[:2] += 10.0
                wrong += 1
            q = se3.yaw_to_quat(p[2])
            msgs.append(("/amcl_pose", PoseStamped(stamp, "map", np.array([*p[:2], 0.0]), q)))
            next_pose += 2.0
    topics = FusionTopics("/odom", "Odometry", "/imu", None, "/amcl_pose")
    r = fuse_messages(msgs, topics, load_config(FusionConfig))
    gate = r.gate["global"]["pose"]
    assert gate["rejected"] == wrong == 2 and gate["accepted"] >= 25
    assert r.fused_global is not None and len(r.fused_global) == len(r.fused) - 1  # from pose 1
    gt = run.sim.motion.pose_at(r.fused_global.stamps - t0)  # map frame
    err = np.linalg.norm(r.fused_global.se2()[:, :2] - gt[:, :2], axis=1)
    assert err.max() < 0.3
    mto = r.info["map_to_odom"]  # map → odom = the sim's start pose (odom starts at zero)
    np.testing.assert_allclose(mto[:2], run.sim.motion.pose[0, :2], atol=0.3)


def test_bad_records_are_skipped_and_counted() -> None:
    run = simulated_run()
    msgs = list(run.messages)
    nan3 = np.full(3, np.nan)
    bad_odom = Odometry(msgs[-1][1].stamp, "odom", "base_link", nan3, np.array([0, 0, 0, 1.0]))
    bad_imu = Imu(msgs[-1][1].stamp, "imu", nan3, np.array([0, 0, 9.8]))
    virtual = Imu(msgs[600][1].stamp, "imu", np.zeros(3), np.array([0, 0, 9.8]))
    virtual.virtual = True  # a virtual IMU's zero "rates" must not be fused
    msgs[500:500] = [("/odom", bad_odom), ("/imu", bad_imu), ("/imu", bad_imu)]
    msgs[700:700] = [("/imu", virtual)]
    r = fuse_messages(msgs, sim_topics(run), load_config(FusionConfig))
    assert r.skipped == {
        "odometry with non-finite values": 1,
        "imu with non-finite values": 2,
        "virtual imu (no measured rates)": 1,
    }
    assert np.all(np.isfinite(r.fused.positions))
    assert r.used["/odom"] == run.sim.counts["/odom"]


def test_pose_only_odometry_with_irregular_stamps_is_followed() -> None:
    """Odometry that fills only the pose (converted CARMEN logs): fused as interval deltas."""
    rng = np.random.default_rng(5)
    dt = rng.uniform(0.06, 0.33, 2000)  # aces-like jitter
    t = 100.0 + np.concatenate([[0.0], np.cumsum(dt)])
    w = 0.4 * np.sin(0.05 * (t - t[0]))  # turning left and right
    th = np.concatenate([[0.0], np.cumsum(w[1:] * dt)])
    v = 0.5
    xy = np.zeros((len(t), 2))
    mid = th[:-1] + 0.5 * np.diff(th)
    xy[1:, 0] = np.cumsum(v * dt * np.cos(mid))
    xy[1:, 1] = np.cumsum(v * dt * np.sin(mid))
    msgs: list[tuple[str, Message]] = []
    for i in range(len(t)):
        pos = np.array([xy[i, 0], xy[i, 1], 0.0])
        msgs.append(("/odom", Odometry(t[i], "odom", "base_link", pos, se3.yaw_to_quat(th[i]))))
    topics = FusionTopics("/odom", "Odometry", None, None, None)
    r = fuse_messages(msgs, topics, load_config(FusionConfig))
    assert r.gate["odom"]["wheel_delta"]["accepted"] == len(t) - 1
    gap = np.linalg.norm(r.fused.se2()[:, :2] - r.wheel.se2()[:, :2], axis=1)
    assert r.wheel.path_length() > 180
    assert gap.max() < 0.05, gap.max()
    r2 = fuse_messages(
        msgs, topics, load_config(FusionConfig, None, ["input.wheel_timing=instant"])
    )
    gap2 = np.linalg.norm(r2.fused.se2()[:, :2] - r2.wheel.se2()[:, :2], axis=1)
    assert gap2.max() > 10 * gap.max()  # why interval timing exists
