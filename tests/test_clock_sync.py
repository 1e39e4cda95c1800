"""Clock offsets to the reference sensor: first / receive / motion / auto, on synthetic, simulated
and real data (seed 000's 207,314,117 s IMU offset on intel.sort.bag)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.messages import Imu, LaserScan, Odometry
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.pipelines.log_source import prescan, prescan_log
from surveyor.sensors.clock_sync import (
    ClockSyncOptions,
    SampleCollector,
    TopicSamples,
    apply,
    estimate_clock_offsets,
    heading_signal,
)
from surveyor.sensors.sensor_pipeline import SensorOptions
from surveyor.sensors.yaw_rate_lag import YawSignal, estimate_lag
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world
from tests.conftest import need
from tests.sensor_logs import write_intel_imu_log


def _samples(topic: str, kind: str, stamps, receive=None, **kw) -> TopicSamples:
    s = np.asarray(stamps, dtype=np.float64)
    r = s if receive is None else np.asarray(receive, dtype=np.float64)
    return TopicSamples(topic, kind, s, r, **kw)


def _turning_heading(t: np.ndarray, seed: int = 0) -> np.ndarray:
    """A robot that keeps turning: smooth random yaw rate, integrated."""
    rng = np.random.default_rng(seed)
    knots = np.arange(t[0] - 2, t[-1] + 2, 0.7)
    rate = np.interp(t, knots, rng.uniform(-1.0, 1.0, len(knots)))
    return np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])


# --- first / receive ---------------------------------------------------------------------------


def test_first_takes_the_first_messages_as_simultaneous() -> None:
    t = 1000.0 + np.arange(0, 10, 0.1)
    samples = {
        "/scan": _samples("/scan", "LaserScan", t),
        "/imu": _samples("/imu", "Imu", t[3:] + 5000.0),
    }
    off = estimate_clock_offsets(samples, ClockSyncOptions(method="first"))
    assert off["/scan"].seconds == 0.0 and off["/scan"].method == "reference"
    assert off["/imu"].method == "first"
    assert off["/imu"].seconds == pytest.approx(1000.0 - (1000.3 + 5000.0))


def test_receive_uses_medians_and_its_confidence_reflects_jitter() -> None:
    rng = np.random.default_rng(1)
    true = 1000.0 + np.arange(0, 60, 0.01)
    samples = {
        "/scan": _samples("/scan", "LaserScan", true[::10], true[::10] + 0.02),
        # IMU clock 123.456 s ahead, delivered 1 ms +- 2 ms after sensing
        "/imu": _samples(
            "/imu", "Imu", true + 123.456, true + 0.001 + 0.002 * rng.standard_normal(len(true))
        ),
    }
    off = estimate_clock_offsets(samples, ClockSyncOptions(method="receive"))
    # the median latency difference (19 ms) is part of a receive estimate
    assert off["/imu"].seconds == pytest.approx(-123.456 - 0.019, abs=3e-4)
    assert 0.5 < off["/imu"].confidence < 1.0


def test_receive_times_copied_from_stamps_are_detected_as_uninformative() -> None:
    t = 1000.0 + np.arange(0, 10, 0.1)
    samples = {
        "/scan": _samples("/scan", "LaserScan", t),
        "/odom": _samples("/odom", "Odometry", t + 0.3),  # same clock, started later
        "/imu": _samples("/imu", "Imu", t + 9999.0),  # another clock
    }
    rec = estimate_clock_offsets(samples, ClockSyncOptions(method="receive"))
    assert rec["/imu"].confidence == 0.0 and rec["/imu"].seconds == 0.0
    auto = estimate_clock_offsets(samples, ClockSyncOptions(method="auto"))
    assert auto["/odom"].method == "same_clock" and auto["/odom"].seconds == 0.0
    assert auto["/imu"].method == "first"
    assert auto["/imu"].seconds == pytest.approx(-9999.0)


def test_a_sensor_that_started_earlier_on_the_same_clock_is_not_shifted() -> None:
    """CARMEN logs: odometry from 20.9 s before the first scan, receive = stamps. The spans
    overlap, so it is one clock; "first" would move the odometry by 20.9 s."""
    scan = 1000.0 + np.arange(0, 600, 0.2)
    odom = 1000.0 - 20.9 + np.arange(0, 620, 0.1)
    samples = {
        "/scan": _samples("/scan", "LaserScan", scan),
        "/odom": _samples("/odom", "Odometry", odom),
    }
    off = estimate_clock_offsets(samples)
    assert off["/odom"].method == "same_clock" and off["/odom"].seconds == 0.0
    assert estimate_clock_offsets(samples, ClockSyncOptions(method="first"))[
        "/odom"
    ].seconds == pytest.approx(20.9)


def test_fixed_offsets_and_method_none() -> None:
    t = np.arange(0, 10, 0.1) + 5.0
    samples = {"/scan": _samples("/scan", "LaserScan", t), "/imu": _samples("/imu", "Imu", t)}
    off = estimate_clock_offsets(samples, ClockSyncOptions(method="none", offsets={"/imu": 0.25}))
    assert off["/imu"].seconds == 0.25 and off["/imu"].method == "fixed"
    off = estimate_clock_offsets(samples, ClockSyncOptions(method="none"))
    assert off["/imu"].seconds == 0.0 and off["/imu"].method == "none"


def test_reference_defaults_to_the_laser_and_can_be_chosen() -> None:
    t = np.arange(0, 10, 0.1) + 5.0
    samples = {
        "/a_imu": _samples("/a_imu", "Imu", t + 1.0),
        "/scan": _samples("/scan", "LaserScan", t),
    }
    assert estimate_clock_offsets(samples)["/scan"].method == "reference"
    off = estimate_clock_offsets(samples, ClockSyncOptions(reference_topic="/a_imu"))
    assert off["/a_imu"].method == "reference"


def test_apply_shifts_stamps_but_not_static_transforms() -> None:
    from surveyor.core.messages import TransformStamped

    imu = Imu(10.0, "imu", np.zeros(3), np.zeros(3))
    apply("/imu", imu, {"/imu": -2.5})
    assert imu.stamp == 7.5
    tf = TransformStamped(10.0, "base_link", "laser", np.zeros(3), np.array([0, 0, 0, 1.0]), True)
    apply("/tf_static", tf, {"/tf_static": 3.0})
    assert tf.stamp == 10.0


# --- motion ------------------------------------------------------------------------------------


@settings(max_examples=15, deadline=None)
@given(lag=st.floats(-1.5, 1.5), seed=st.integers(0, 1000))
def test_motion_recovers_any_lag_within_the_search(lag: float, seed: int) -> None:
    t_odom = 100.0 + np.arange(0, 90, 0.02)
    t_imu = 100.0 + np.arange(0, 90, 0.01)
    rng = np.random.default_rng(seed)
    odom = YawSignal(t_odom, _turning_heading(t_odom, seed) + 0.002 * rng.standard_normal(4500))
    # The IMU senses the same motion; its stamps run `lag` s late.
    imu = YawSignal(t_imu + lag, _turning_heading(t_imu, seed))
    est = estimate_lag(odom, imu, ClockSyncOptions())
    assert est.ok, est.why
    assert est.lag == pytest.approx(-lag, abs=1e-3)
    assert est.correlation > 0.9


def test_motion_handles_a_reversed_imu_axis() -> None:
    t = 100.0 + np.arange(0, 60, 0.01)
    odom = YawSignal(t, _turning_heading(t))
    imu = YawSignal(t - 0.3, -_turning_heading(t))  # mounted upside down
    est = estimate_lag(odom, imu, ClockSyncOptions())
    assert est.ok and est.correlation < -0.9
    assert est.lag == pytest.approx(0.3, abs=1e-3)


def test_motion_refuses_when_the_robot_does_not_turn() -> None:
    rng = np.random.default_rng(3)
    t = 100.0 + np.arange(0, 60, 0.01)
    straight = YawSignal(t, 0.001 * rng.standard_normal(len(t)))
    est = estimate_lag(
        straight, YawSignal(t, 0.001 * rng.standard_normal(len(t))), ClockSyncOptions()
    )
    assert not est.ok and "turning" in est.why


def test_auto_falls_back_to_the_coarse_estimate_when_motion_fails() -> None:
    t = 100.0 + np.arange(0, 60, 0.02)
    still = np.zeros((len(t), 3))
    samples = {
        "/scan": _samples("/scan", "LaserScan", t[::5]),
        "/odom": _samples("/odom", "Odometry", t, yaw=np.zeros(len(t))),
        "/imu": _samples("/imu", "Imu", t + 50.0, gyro=still),
    }
    off = estimate_clock_offsets(samples)
    assert off["/imu"].method == "first"
    assert "not used" in off["/imu"].detail


def test_heading_signal_integrates_the_axis_that_moves() -> None:
    t = np.arange(0, 10, 0.01)
    gyro = np.zeros((len(t), 3))
    gyro[:, 1] = 0.5  # an IMU mounted on its side: yaw is about its y axis
    sig = heading_signal(_samples("/imu", "Imu", t, gyro=gyro))
    assert sig is not None
    assert sig.heading[-1] == pytest.approx(0.5 * t[-1], rel=1e-9)


def test_collector_skips_static_transforms_and_zero_stamps() -> None:
    from surveyor.core.messages import TransformStamped

    col = SampleCollector()
    q = np.array([0.0, 0.0, 0.0, 1.0])
    col.add("/tf_static", TransformStamped(5.0, "a", "b", np.zeros(3), q, True), 5.0)
    col.add("/odom", Odometry(0.0, "odom", "base_link", np.zeros(3), q), 5.0)
    col.add("/odom", Odometry(6.0, "odom", "base_link", np.zeros(3), q), 6.5)
    s = col.samples()
    assert list(s) == ["/odom"]
    assert s["/odom"].stamps.tolist() == [6.0] and s["/odom"].receive.tolist() == [6.5]
    assert s["/odom"].order is not None and s["/odom"].order.tolist() == [2]


# --- seed 000's case on intel.sort.bag ----------------------------------------------------------


@pytest.fixture(scope="module", params=["stamps", "latency"])
def intel_log(
    request: pytest.FixtureRequest, data_dir: Path, tmp_path_factory: pytest.TempPathFactory
):
    bag = need(data_dir / "slam2d" / "intel.sort.bag")
    path = tmp_path_factory.mktemp("intel") / f"intel_imu_{request.param}.mcap"
    return write_intel_imu_log(bag, path, receive=request.param)


def test_seed000_imu_207314117_s_ahead_is_synchronized_within_one_imu_period(intel_log) -> None:
    with open_log(intel_log.path) as reader:
        result = prescan_log(reader, SensorOptions())
    imu = result.offsets["/imu"]
    assert imu.method == "motion", imu.detail
    assert abs(imu.seconds - intel_log.true_imu_offset) < intel_log.imu_period
    # odometry and LiDAR share a clock in the intel log
    assert abs(result.offsets["/odom"].seconds) < intel_log.imu_period
    if result.samples["/imu"].receive[0] == result.samples["/imu"].stamps[0]:
        # a recorder that copies stamps puts the IMU at the end of the log: a single pass in
        # log order could not place it, so the pipeline must read topic by topic
        assert result.needs_merge and result.late["/imu"] == intel_log.imus


# --- the simulator's per-sensor clock offsets ----------------------------------------------------


OFFSETS = {"lidar": 0.02, "odometry": -0.15, "wheels": 0.05, "imu": 0.3137}


def test_auto_recovers_the_simulators_clock_offsets_within_5_ms(tmp_path: Path) -> None:
    cfg = SimConfig(duration=100.0)
    for k, v in OFFSETS.items():
        setattr(cfg.clock.offsets, k, v)
    path = tmp_path / "sim.mcap"
    with Ros2McapWriter(path) as w:
        simulate(get_world("office"), cfg, seed=4, sink=w)  # office: a route with many turns
    with open_log(path) as reader:
        off = prescan(reader, SensorOptions())
    lidar = OFFSETS["lidar"]
    expected = {
        "/scan": 0.0,
        "/imu": lidar - OFFSETS["imu"],
        "/odom": lidar - OFFSETS["odometry"],
        "/tf": lidar - OFFSETS["odometry"],
        "/wheel_ticks": lidar - OFFSETS["wheels"],
    }
    for topic, want in expected.items():
        assert off[topic].seconds == pytest.approx(want, abs=0.005), (topic, off[topic])
    assert off["/imu"].method == "motion"


def test_motion_on_real_imu_and_odometry_follows_a_known_shift(data_dir: Path) -> None:
    """husky_imu_odom_gps.bag: shifting the IMU stamps by 0.7 s moves the estimate by 0.7 s."""
    bag = need(data_dir / "fusion" / "husky_imu_odom_gps.bag")
    col = SampleCollector()
    with open_log(bag) as reader:
        for topic, msg in reader.messages(["/imu/data", "/husky_velocity_controller/odom"]):
            col.add(topic, msg, msg.stamp)
    s = col.samples()
    odom = heading_signal(s["/husky_velocity_controller/odom"])
    imu = heading_signal(s["/imu/data"])
    assert odom is not None and imu is not None
    base = estimate_lag(odom, imu, ClockSyncOptions())
    moved = estimate_lag(odom, imu.shifted(0.7), ClockSyncOptions())
    assert base.ok and moved.ok and base.correlation > 0.9
    assert moved.lag - base.lag == pytest.approx(-0.7, abs=1e-3)


def test_motion_rejects_yaw_rates_that_do_not_match(data_dir: Path) -> None:
    """jackal_imu_odom.bag: the skid-steer odometry's yaw rate is 2.6x the gyro's and matches it
    poorly (r 0.55, a flat peak); the halves check turns the motion estimate down."""
    bag = need(data_dir / "fusion" / "jackal_imu_odom.bag")
    with open_log(bag) as reader:
        off = prescan(reader, SensorOptions())
    odom = off["/jackal_velocity_controller/odom"]
    assert odom.method == "receive" and "not used" in odom.detail


def test_laserscan_only_log_gets_a_reference_and_nothing_else() -> None:
    col = SampleCollector()
    for i in range(20):
        scan = LaserScan(10.0 + 0.1 * i, "laser", 0.0, 0.1, np.ones(10, np.float32))
        col.add("/scan", scan, 10.0 + 0.1 * i)
    off = estimate_clock_offsets(col.samples())
    assert list(off) == ["/scan"] and off["/scan"].seconds == 0.0
