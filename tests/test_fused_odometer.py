"""Streaming wheel + IMU fusion (``FusedOdometer``): accuracy, equality with the batch path,
disorder, virtual IMUs, counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.core.config import load_config
from surveyor.core.messages import Imu, LaserScan, Message, Odometry, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.io.log_reader import open_log
from surveyor.odometry.fused_odometer import (
    OTHER_IMU_FRAME,
    OTHER_WHEEL_TYPE,
    UNSUPPORTED,
    FusedOdometer,
)
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import ODOM_BACKWARDS, VIRTUAL_IMU
from surveyor.odometry.fusion_run import fuse_messages
from surveyor.odometry.fusion_topics import FusionTopics
from surveyor.odometry.wheel_params import WheelParams
from surveyor.pipelines.odometry_job import fuse_log
from tests.conftest import need
from tests.test_ekf import SimRun, fuse_sim, heading_errors, position_errors, simulated_run


def stream(fo: FusedOdometer, msgs: list[Message]) -> list[Odometry]:
    out: list[Odometry] = []
    for m in msgs:
        out.extend(fo.add_all(m))
    out.extend(fo.flush())
    return out


def trajectory(odoms: list[Odometry]) -> Trajectory:
    return Trajectory.from_se2(
        np.array([o.stamp for o in odoms]), np.array([o.pose2d for o in odoms])
    )


def assert_same_poses(a: Trajectory, b: Trajectory, atol: float = 1e-9) -> None:
    np.testing.assert_array_equal(a.stamps, b.stamps)
    pa, pb = a.se2(), b.se2()
    np.testing.assert_allclose(pa[:, :2], pb[:, :2], atol=atol)
    np.testing.assert_allclose(se2.wrap_angle(pa[:, 2] - pb[:, 2]), 0.0, atol=atol)


def sim_messages(run: SimRun, topics: tuple[str, ...] = ("/odom", "/imu")) -> list[Message]:
    return [m for t, m in run.messages if t in topics]


_STREAMED: dict[int, tuple[FusedOdometer, list[Odometry]]] = {}


def streamed(run: SimRun) -> tuple[FusedOdometer, list[Odometry]]:
    """A run's /odom + /imu through a default FusedOdometer (cached: several tests use it)."""
    if id(run) not in _STREAMED:
        fo = FusedOdometer(load_config(FusionConfig))
        _STREAMED[id(run)] = fo, stream(fo, sim_messages(run))
    return _STREAMED[id(run)]


def reference(run: SimRun) -> Trajectory:
    return trajectory(streamed(run)[1])


def rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e * e)))


def test_streamed_heading_beats_wheel_odometry_on_a_simulated_run() -> None:
    run = simulated_run()
    fo, odoms = streamed(run)
    fused = trajectory(odoms)
    wheel = trajectory([m for m in sim_messages(run) if isinstance(m, Odometry)])
    assert len(fused) == len(wheel) == run.sim.counts["/odom"]
    h_fused, h_wheel = heading_errors(run, fused), heading_errors(run, wheel)
    # the sim's wheels drift ~0.004 rad/s in heading, its gyro bias is 0.001 rad/s
    assert rms(h_wheel) > 0.03
    assert rms(h_fused) < 0.3 * rms(h_wheel), (rms(h_fused), rms(h_wheel))
    assert abs(h_fused[-1]) < 0.3 * abs(h_wheel[-1])
    assert position_errors(run, fused).max() < 0.5 * position_errors(run, wheel).max()
    assert fo.used == {"wheel": run.sim.counts["/odom"], "imu": run.sim.counts["/imu"]}
    assert 0.0 < fo.gyro_bias < 0.002  # the sim's 0.001 rad/s, from quiet straight stretches
    assert fo.skipped == {}


def test_streamed_poses_are_the_batch_fused_trajectory() -> None:
    run = simulated_run()
    odoms = streamed(run)[1]
    batch = fuse_sim(run).fused  # fuse_messages, GPS topic included but not fused
    assert_same_poses(trajectory(odoms), batch)
    last = odoms[-1]
    assert (last.frame_id, last.child_frame_id) == ("odom", "base_link")
    v_true = np.linalg.norm(np.diff(run.sim.motion.pose[:, :2], axis=0), axis=1).sum() / 60.0
    speeds = np.array([o.linear_velocity[0] for o in odoms])
    assert abs(speeds.mean() - v_true) < 0.05 * v_true  # twist: the filter's v
    assert np.all(np.isfinite([o.angular_velocity[2] for o in odoms]))


def test_wheel_ticks_use_the_given_wheel_params() -> None:
    run = simulated_run()
    msgs = sim_messages(run, ("/wheel_ticks", "/imu"))
    cfg = load_config(FusionConfig)
    nominal = WheelParams.for_sim(run.sim.config.robot, run.sim.config.odometry)
    got = trajectory(stream(FusedOdometer(cfg, nominal), msgs))
    topics = FusionTopics("/wheel_ticks", "WheelState", "/imu", None, None)
    batch = fuse_messages(run.messages, topics, cfg.model_copy(update={"wheels": nominal})).fused
    assert_same_poses(got, batch)
    assert position_errors(run, got).max() < 1.0
    # wheels twice as large: twice the distance; the heading still follows the gyro
    big = nominal.model_copy(update={"wheel_radius": 2 * nominal.wheel_radius})
    wrong = trajectory(stream(FusedOdometer(cfg, big), msgs))
    assert wrong.path_length() == pytest.approx(2 * got.path_length(), rel=0.02)
    assert rms(heading_errors(run, wrong)) < 0.05


def test_small_disorder_is_resorted_and_late_wheel_messages_are_counted() -> None:
    run = simulated_run()
    msgs = sim_messages(run)
    ref = reference(run)
    shuffled = list(msgs)
    swaps = 0
    for i in range(0, len(shuffled) - 1, 7):  # receive order ≠ stamp order, 20 ms at most
        a, b = shuffled[i], shuffled[i + 1]
        if a.stamp != b.stamp and abs(a.stamp - b.stamp) < 0.02:
            shuffled[i], shuffled[i + 1] = b, a
            swaps += 1
    assert swaps > 500
    got = trajectory(stream(FusedOdometer(), shuffled))
    np.testing.assert_array_equal(got.se2(), ref.se2())
    # an odometry message 1 s late (beyond the 0.1 s window) cannot be fused: skipped, counted
    late = list(msgs)
    k = next(i for i, m in enumerate(late) if isinstance(m, Odometry) and i > 2000)
    late.insert(k + 200, late.pop(k))
    fo = FusedOdometer()
    got = trajectory(stream(fo, late))
    assert fo.skipped == {ODOM_BACKWARDS: 1}
    assert len(got) == len(ref) - 1
    assert np.abs(got.se2()[-1, :2] - ref.se2()[-1, :2]).max() < 0.05


def test_virtual_imus_are_ignored_and_gate_rejections_counted() -> None:
    run = simulated_run()
    msgs = sim_messages(run)
    ref = reference(run)
    # virtual IMUs (gravity only) with rates that would bend the heading if they were fused
    spiked = list(msgs)
    for i in range(3000, 3400, 4):
        spiked.insert(
            i,
            Imu(
                spiked[i].stamp, "imu", np.array([0.0, 0.0, 2.0]), np.array([0, 0, 9.8]), None, True
            ),
        )
    fo = FusedOdometer()
    got = stream(fo, spiked)
    assert fo.skipped == {VIRTUAL_IMU: 100}
    np.testing.assert_array_equal(trajectory(got).se2(), ref.se2())
    # a real gyro spike is gated out (and counted) instead of turning the robot; ungated it
    # turns it by 0.03 rad at once
    k = next(i for i, m in enumerate(msgs) if isinstance(m, Imu) and i > 3000)
    m = msgs[k]
    assert isinstance(m, Imu)
    spiked = list(msgs)
    spiked[k] = Imu(m.stamp, m.frame_id, m.angular_velocity + [0, 0, 3.0], m.linear_acceleration)
    turn = {}
    for gate in (True, False):
        fo = FusedOdometer(load_config(FusionConfig, None, [f"gate.enabled={gate}"]))
        got = trajectory(stream(fo, spiked))
        i = int(np.searchsorted(got.stamps, m.stamp, side="right"))  # the next wheel stamp
        turn[gate] = abs(float(se2.wrap_angle(got.se2()[i, 2] - ref.se2()[i, 2])))
        assert fo.gate_rejections["imu_yaw_rate"] == int(gate)
        assert fo.gate_stats["imu_yaw_rate"]["rejected"] == int(gate)
        assert set(fo.gate_rejections) >= {"wheel", "imu_yaw_rate"}
    assert turn[True] < 1e-3 and turn[False] > 0.02, turn


def test_other_inputs_are_skipped_and_counted() -> None:
    run = simulated_run()
    msgs = sim_messages(run, ("/odom", "/imu", "/wheel_ticks"))
    t = msgs[100].stamp
    msgs[100:100] = [
        Imu(t, "other_imu", np.zeros(3), np.array([0, 0, 9.8])),
        LaserScan(t, "laser", -1.0, 0.01, np.ones(200, dtype=np.float32)),
        Odometry(float("nan"), "odom", "base_link", np.zeros(3), np.array([0, 0, 0, 1.0])),
    ]
    fo = FusedOdometer()
    out = stream(fo, msgs)
    assert len(out) == run.sim.counts["/odom"]  # the first wheel topic is the one fused
    assert fo.skipped == {
        OTHER_WHEEL_TYPE: run.sim.counts["/wheel_ticks"],
        OTHER_IMU_FRAME: 1,
        UNSUPPORTED: 1,
        "non-finite header stamp": 1,
    }
    assert not FusedOdometer().initialized
    assert fo.initialized and fo.imu_up_axis is not None
    assert np.allclose(fo.pose, out[-1].pose2d)
    ws = WheelState(t, speed=1.0)
    assert FusedOdometer().add(ws) is None  # the first wheel state only starts the odometer


def test_husky_bag_streamed_equals_batch(data_dir: Path) -> None:
    bag = need(data_dir / "fusion" / "husky_imu_odom_gps.bag")
    cfg = load_config(FusionConfig)
    batch = fuse_log(bag, cfg)
    assert batch.topics.imu is not None
    fo = FusedOdometer(cfg)
    with open_log(bag) as log:
        msgs = [m for _, m in log.messages([batch.topics.odom, batch.topics.imu])]
    got = trajectory(stream(fo, msgs))
    # The batch also re-sorts the GPS messages, which only changes when items leave the
    # window, never their order on this log: the same stamps and poses.
    assert_same_poses(got, batch.fused)
    assert fo.gate_rejections == batch.report()["gate_rejections"]["odom"]
    assert fo.gyro_bias == batch.info["rest_gyro_bias"]["rad_s"]
