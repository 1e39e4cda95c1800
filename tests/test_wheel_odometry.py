"""Planar integrators and wheel odometry from WheelState streams, against the simulator's truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.core.errors import ConfigError
from surveyor.core.messages import Odometry, WheelState
from surveyor.odometry.planar_integration import integrate, integrate_step
from surveyor.odometry.wheel_odometry import (
    NO_READING,
    OTHER_KIND,
    OUT_OF_ORDER,
    WheelOdometer,
    integrate_wheel_states,
)
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world
from tests.conftest import need

# ------------------------------------------------------------------------------- integrators


def _arc_closed_form(pose0: np.ndarray, s: np.ndarray, kappa: float) -> np.ndarray:
    x, y, th = pose0
    t = th + kappa * s
    if kappa == 0.0:
        return np.column_stack([x + s * math.cos(th), y + s * math.sin(th), t])
    r = 1.0 / kappa
    return np.column_stack(
        [x + r * (np.sin(t) - math.sin(th)), y - r * (np.cos(t) - math.cos(th)), t]
    )


@settings(max_examples=60)
@given(
    st.floats(-3.0, 3.0),
    st.floats(-math.pi, math.pi),
    st.sampled_from([0.0, 0.01, -0.3, 1.0, -2.0, 5.0]),
    st.lists(st.floats(-2.0, 2.0), min_size=1, max_size=40),
)
def test_exact_integration_of_constant_curvature_arcs_is_exact(
    x0: float, th0: float, kappa: float, steps: list[float]
) -> None:
    ds = np.array(steps)
    pose0 = np.array([x0, -1.0, th0])
    out = integrate(pose0, ds, kappa * ds, "exact")
    ref = _arc_closed_form(pose0, np.concatenate([[0.0], np.cumsum(ds)]), kappa)
    assert np.abs(out[:, :2] - ref[:, :2]).max() < 1e-9
    assert np.abs(se2.wrap_angle(out[:, 2] - ref[:, 2])).max() < 1e-9


def test_euler_and_rk2_converge_to_exact_at_their_orders() -> None:
    length, kappa = 4.0, 0.8  # most of a circle

    def err(method: str, n: int) -> float:
        ds = np.full(n, length / n)
        out = integrate([0.0, 0.0, 0.3], ds, kappa * ds, method)  # type: ignore[arg-type]
        ref = _arc_closed_form(np.array([0.0, 0.0, 0.3]), np.array([length]), kappa)[0]
        return float(np.linalg.norm(out[-1, :2] - ref[:2]))

    e10, e100 = err("euler", 10), err("euler", 100)
    r10, r100 = err("rk2", 10), err("rk2", 100)
    assert err("exact", 10) < 1e-12
    assert r10 < e10 and r100 < e100
    assert 0.07 < e100 / e10 < 0.13  # first order: 10x the steps, a tenth of the error
    assert 0.007 < r100 / r10 < 0.013  # second order: a hundredth


def test_straight_steps_and_tiny_turns_do_not_blow_up() -> None:
    ds = np.array([1.0, 1.0, 2.0])
    for m in ("euler", "rk2", "exact"):
        out = integrate([1.0, 2.0, math.pi / 2], ds, np.zeros(3), m)  # type: ignore[arg-type]
        expect = np.array([[1, 2], [1, 3], [1, 4], [1, 6]], dtype=float)
        assert np.abs(out[:, :2] - expect).max() < 1e-12
        tiny = integrate([0.0, 0.0, 0.0], ds, np.full(3, 1e-300), m)  # type: ignore[arg-type]
        assert np.all(np.isfinite(tiny))
        assert tiny[-1, 0] == pytest.approx(4.0)


def test_integrate_wraps_heading_and_checks_its_input() -> None:
    out = integrate([0.0, 0.0, 3.0], [0.0, 0.0], [0.1, 0.2])
    assert out[1:, 2] == pytest.approx(se2.wrap_angle([3.1, 3.3]))
    assert integrate([1.0, 2.0, 3.0], [], []).tolist() == [[1.0, 2.0, 3.0]]
    with pytest.raises(ConfigError, match="unknown integrator"):
        integrate([0, 0, 0], [1.0], [0.0], "rk4")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="differ"):
        integrate([0, 0, 0], [1.0, 2.0], [0.0])


@pytest.mark.parametrize("method", ["euler", "rk2", "exact"])
def test_streaming_step_matches_the_batch(method: str) -> None:
    rng = np.random.default_rng(0)
    ds, dth = rng.normal(0.1, 0.05, 200), rng.normal(0.0, 0.1, 200)
    batch = integrate([0.0, 0.0, 0.0], ds, dth, method)  # type: ignore[arg-type]
    pose = np.zeros(3)
    for i in range(200):
        pose = integrate_step(pose, ds[i], dth[i], method)  # type: ignore[arg-type]
        assert pose[:2] == pytest.approx(batch[i + 1, :2], abs=1e-9)
        assert abs(se2.wrap_angle(pose[2] - batch[i + 1, 2])) < 1e-9


# ------------------------------------------------------------------------------ wheel states


def test_kinds_of_wheel_state_and_skipped_messages() -> None:
    p = WheelParams(wheel_radius=1.0 / (2 * math.pi), ticks_per_rev=100)  # 1 cm per tick
    states = [
        WheelState(0.0, left_ticks=0, right_ticks=0),
        WheelState(0.1),  # no reading
        WheelState(0.2, left_ticks=100, right_ticks=100),
        WheelState(0.25, speed=1.0),  # another kind
        WheelState(0.15, left_ticks=150, right_ticks=150),  # back in time
        WheelState(0.3, left_ticks=200, right_ticks=200),
    ]
    stamps, poses = integrate_wheel_states(states, p)
    assert stamps.tolist() == [0.0, 0.2, 0.3]
    assert poses[:, 0].tolist() == pytest.approx([0.0, 1.0, 2.0])
    odo = WheelOdometer(p)
    out = [odo.update(s) for s in states]
    assert out[0] is None and out[1] is None and out[3] is None and out[4] is None
    assert isinstance(out[2], Odometry) and isinstance(out[5], Odometry)
    assert out[5].pose2d == pytest.approx(poses[2])
    assert odo.dropped == {NO_READING: 1, OTHER_KIND: 1, OUT_OF_ORDER: 1}
    assert integrate_wheel_states([], p)[1].shape == (0, 3)


def test_speed_only_drives_straight_and_odometry_carries_the_twist() -> None:
    states = [WheelState(t, speed=2.0) for t in np.arange(0.0, 1.01, 0.1)]
    stamps, poses = integrate_wheel_states(states, WheelParams(), pose0=[1.0, 0.0, math.pi / 2])
    assert poses[-1] == pytest.approx([1.0, 2.0, math.pi / 2])
    odo = WheelOdometer(WheelParams(), pose0=[1.0, 0.0, math.pi / 2])
    msgs = [m for m in map(odo.update, states) if m is not None]
    assert len(msgs) == len(states) - 1
    last = msgs[-1]
    assert (last.frame_id, last.child_frame_id) == ("odom", "base_link")
    assert last.stamp == stamps[-1]
    assert last.position == pytest.approx([1.0, 2.0, 0.0])
    assert last.linear_velocity == pytest.approx([2.0, 0.0, 0.0])
    assert last.angular_velocity == pytest.approx([0.0, 0.0, 0.0])


def test_ticks_odometry_reports_velocity_over_the_last_interval() -> None:
    p = WheelParams()
    m = p.metres_per_tick
    states = [
        WheelState(0.0, left_ticks=0, right_ticks=0),
        WheelState(0.5, left_ticks=-500, right_ticks=500),  # turning in place
    ]
    odo = WheelOdometer(p)
    assert odo.update(states[0]) is None
    out = odo.update(states[1])
    assert out is not None
    assert out.position == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    w = 1000 * m / p.track_width / 0.5
    assert out.angular_velocity[2] == pytest.approx(w)
    assert out.pose2d[2] == pytest.approx(se2.wrap_angle(w * 0.5))


# --------------------------------------------------------------------------------- simulator


class WheelSink:
    def __init__(self) -> None:
        self.states: list[WheelState] = []

    def write(self, topic: str, message: object, log_time: float | None = None) -> None:
        if isinstance(message, WheelState):
            self.states.append(message)


NOISE_FREE = {
    "wheel_scale_error": [0.0, 0.0],
    "wheel_bias": [0.0, 0.0],
    "wheel_noise": 0.0,
    "speed_scale_error": 0.0,
    "speed_noise": 0.0,
    "steering_bias": 0.0,
    "steering_noise": 0.0,
}


def _run(kind: str, world: str, noise_free: bool, rate: float = 50.0) -> tuple[SimResult, list]:
    odometry: dict[str, object] = {"rate": rate}
    if noise_free:
        odometry |= NOISE_FREE
    cfg = SimConfig.model_validate(
        {
            "robot": {"kind": kind},
            "lidar": {"enabled": False},
            "imu": {"enabled": False},
            "odometry": odometry,
            "duration": 60.0,
        }
    )
    sink = WheelSink()
    return simulate(get_world(world), cfg, seed=2, sink=sink), sink.states


def _errors(res: SimResult, stamps: np.ndarray, poses: np.ndarray) -> tuple[float, float, float]:
    """Largest position (m), heading (rad) and RMS position error of odometry anchored at the
    true start."""
    est = se2.compose(res.motion.pose[0], poses)
    truth = res.motion.pose_at(stamps - res.config.clock.start_time)
    pos = np.linalg.norm(est[:, :2] - truth[:, :2], axis=1)
    head = np.abs(se2.wrap_angle(est[:, 2] - truth[:, 2])).max()
    return float(pos.max()), float(head), float(np.sqrt(np.mean(pos**2)))


@pytest.fixture(scope="module")
def diff_run() -> tuple[SimResult, list]:
    return _run("diff_drive", "office", noise_free=True)


@pytest.fixture(scope="module")
def ackermann_run() -> tuple[SimResult, list]:
    return _run("ackermann", "loop", noise_free=True)


def test_noise_free_ticks_follow_the_diff_drive_ground_truth(diff_run) -> None:
    res, states = diff_run
    assert len(states) == 3001 and res.path_length > 40.0
    stamps, poses = integrate_wheel_states(
        states, WheelParams.for_sim(res.config.robot, res.config.odometry)
    )
    pos, head, _ = _errors(res, stamps, poses)
    # the only errors left: encoder quantisation (0.3 mm per tick) and 4 truth steps per sample
    assert pos < 0.005 and head < 0.002


def test_exact_beats_euler_on_diff_drive_arcs_with_a_coarse_step(diff_run) -> None:
    res, states = diff_run
    coarse = states[::10]  # 5 Hz: cumulative ticks decimate without losing travel
    p = WheelParams.for_sim(res.config.robot, res.config.odometry)
    err = {m: _errors(res, *integrate_wheel_states(coarse, p, m))[0] for m in ("euler", "exact")}
    assert err["exact"] < 0.05
    assert err["euler"] > 4 * err["exact"]


def test_noise_free_speed_and_steering_follow_the_ackermann_ground_truth(ackermann_run) -> None:
    res, states = ackermann_run
    assert all(s.steering is not None for s in states) and res.path_length > 40.0
    stamps, poses = integrate_wheel_states(
        states, WheelParams.for_sim(res.config.robot, res.config.odometry)
    )
    pos, head, _ = _errors(res, stamps, poses)
    assert pos < 0.01 and head < 0.003


def test_exact_beats_euler_on_ackermann_arcs_with_a_coarse_step() -> None:
    # a 5 Hz sensor (the speed is the mean over each 0.2 s interval). Here the steering angle
    # changing inside an interval is the larger error source, so the margin is smaller than
    # for the differential drive, whose decimated ticks carry the exact travel
    res, states = _run("ackermann", "loop", noise_free=True, rate=5.0)
    p = WheelParams.for_sim(res.config.robot, res.config.odometry)
    err = {m: _errors(res, *integrate_wheel_states(states, p, m)) for m in ("euler", "exact")}
    assert err["exact"][0] < 0.1
    assert err["euler"][0] > 1.3 * err["exact"][0]
    assert err["euler"][2] > 1.6 * err["exact"][2]


@pytest.mark.parametrize(
    ("kind", "world", "tol"), [("diff_drive", "office", 0.01), ("ackermann", "loop", 1e-6)]
)
def test_noisy_wheel_states_reproduce_the_simulators_own_odometry(
    kind: str, world: str, tol: float
) -> None:
    # the simulator integrates its measured wheel travel exactly; the wheel topic samples the
    # same signal (ticks: quantised; steering: the reading at the end of each interval)
    res, states = _run(kind, world, noise_free=False)
    stamps, poses = integrate_wheel_states(
        states, WheelParams.for_sim(res.config.robot, res.config.odometry), steering_hold="end"
    )
    ref = res.odometry.se2()
    assert stamps == pytest.approx(res.odometry.stamps)
    assert np.abs(poses[:, :2] - ref[:, :2]).max() < tol
    # and the noise makes it drift from the truth
    assert _errors(res, stamps, poses)[0] > 10 * tol


def test_streaming_odometer_gives_the_batch_poses(ackermann_run) -> None:
    res, states = ackermann_run
    p = WheelParams.for_sim(res.config.robot, res.config.odometry)
    odo = WheelOdometer(p, "rk2")
    msgs = [m for m in map(odo.update, states) if m is not None]
    _, poses = integrate_wheel_states(states, p, "rk2")
    got = np.array([m.pose2d for m in msgs])
    assert len(got) == len(poses) - 1
    assert np.abs(got[:, :2] - poses[1:, :2]).max() < 1e-8
    assert np.abs(se2.wrap_angle(got[:, 2] - poses[1:, 2])).max() < 1e-8
    # the twist is the true mean velocity over each interval
    t = np.array([m.stamp for m in msgs]) - res.config.clock.start_time
    dt = np.diff(t)
    v_true = np.diff(res.motion.distance_at(t)) / dt
    w_true = se2.wrap_angle(np.diff(res.motion.pose_at(t)[:, 2])) / dt
    v = np.array([m.linear_velocity[0] for m in msgs[1:]])
    w = np.array([m.angular_velocity[2] for m in msgs[1:]])
    assert np.abs(v - v_true).max() < 1e-6  # stamps near 1.7e9 s carry ~0.2 µs
    assert np.abs(w - w_true).max() < 0.01  # the steering turns inside an interval


# ----------------------------------------------------------------------------- real rover log


def test_rover_ticks_integrate_to_a_plausible_path(data_dir: Path) -> None:
    from surveyor.io.log_reader import open_log

    path = need(data_dir / "laser" / "rover_exp1.dat")
    with open_log(path) as reader:
        states = [m for _, m in reader.messages(["/wheels"])]
    assert len(states) == 756
    stamps, poses = integrate_wheel_states(states, WheelParams.rover())
    assert len(stamps) == 756 and np.all(np.diff(stamps) > 0)
    steps = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    length = steps.sum()
    # 74.6 s of indoor driving: walking pace at most, inside the ~10 m building of the map
    assert 30.0 < length < 60.0
    assert (steps / np.diff(stamps)).max() < 2.0
    assert np.abs(poses[:, :2]).max() < 15.0
    # the odometer agrees with the batch
    odo = WheelOdometer(WheelParams.rover())
    last = [m for m in map(odo.update, states) if m is not None][-1]
    assert last.pose2d[:2] == pytest.approx(poses[-1, :2], abs=1e-9)
