"""Speed controller (seed 002 Eq. 3.6): limits on random streams, exact 50 Hz, convergence,
steady-state yaw rate, timeout braking."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.navigation.control_types import AckermannLimits, VelocityCommand
from surveyor.navigation.speed_controller import (
    SpeedController,
    SpeedControllerOptions,
    ackermann_target,
    run_stream,
)

LIMITS = AckermannLimits(
    wheelbase=2.0, max_speed=3.0, max_steering=0.6, max_steering_rate=0.8, max_accel=1.2
)
PERIOD = 1.0 / 50.0

commands = st.lists(
    st.tuples(
        st.floats(0.01, 0.6),  # gap to the previous command (s): 10 Hz, jitter, dropouts
        st.floats(-5.0, 5.0),  # v beyond the limits too
        st.floats(-3.0, 3.0),  # w
    ),
    min_size=1,
    max_size=40,
)


def _stream(items: list[tuple[float, float, float]]) -> list[tuple[float, VelocityCommand]]:
    t = np.cumsum([g for g, _, _ in items])
    return [(float(s), VelocityCommand(v, w)) for s, (_, v, w) in zip(t, items, strict=True)]


@settings(max_examples=60, deadline=None)
@given(commands, st.sampled_from(["rear_axle", "front_wheel"]))
def test_every_output_within_limits(items, reference) -> None:
    stream = _stream(items)
    opts = SpeedControllerOptions(speed_reference=reference)
    stamps, speed, steer = run_stream(LIMITS, stream, stream[-1][0] + 1.0, opts)
    assert np.abs(speed).max() <= LIMITS.max_speed + 1e-12
    assert np.abs(steer).max() <= LIMITS.max_steering + 1e-12
    dv = np.abs(np.diff(np.r_[0.0, speed]))
    da = np.abs(np.diff(np.r_[0.0, steer]))
    assert dv.max() <= LIMITS.max_accel * PERIOD + 1e-12
    assert da.max() <= LIMITS.max_steering_rate * PERIOD + 1e-12


def test_output_rate_is_exactly_50_hz() -> None:
    # Commands at an irregular ~10 Hz with a long dropout.
    t = np.r_[np.arange(0.0, 3.0, 0.1) + 0.013, np.arange(5.0, 10.0, 0.097)]
    stream = [(float(s), VelocityCommand(1.0, 0.2)) for s in t]
    stamps, _, _ = run_stream(LIMITS, stream, 10.0, start=0.0)
    assert len(stamps) == 501  # 0.00, 0.02, ..., 10.00
    assert np.allclose(np.diff(stamps), PERIOD, rtol=0, atol=1e-12)
    assert stamps[0] == 0.0 and np.isclose(stamps[-1], 10.0)


@pytest.mark.parametrize("reference", ["rear_axle", "front_wheel"])
@pytest.mark.parametrize(("v", "w"), [(1.5, 0.3), (-1.0, 0.2), (2.0, -0.4)])
def test_converges_and_steering_reproduces_the_yaw_rate(reference, v, w) -> None:
    stream = [(0.1 * k, VelocityCommand(v, w)) for k in range(100)]
    opts = SpeedControllerOptions(speed_reference=reference)
    _, speed, steer = run_stream(LIMITS, stream, 9.9, opts)
    target = ackermann_target(VelocityCommand(v, w), LIMITS, reference)
    assert speed[-1] == target.speed and steer[-1] == target.steering  # exactly, held
    d = LIMITS.wheelbase
    if reference == "rear_axle":
        assert speed[-1] == v
        assert np.isclose(speed[-1] * np.tan(steer[-1]) / d, w)  # Eq. 2.2c
    else:
        assert np.isclose(speed[-1] * np.sin(steer[-1]) / d, w)  # Eq. 2.2d
        assert np.isclose(speed[-1] * np.cos(steer[-1]), v)  # rear axle speed


def test_steering_is_clamped_when_the_yaw_rate_is_unreachable() -> None:
    tgt = ackermann_target(VelocityCommand(0.5, 2.0), LIMITS)  # would need asin(8/8.06)
    assert tgt.steering == LIMITS.max_steering
    tgt = ackermann_target(VelocityCommand(0.0, -0.5), LIMITS)  # turning on the spot
    assert tgt == type(tgt)(0.0, -LIMITS.max_steering)
    assert ackermann_target(VelocityCommand(0.0, 0.0), LIMITS).steering == 0.0


def test_brakes_to_a_stop_holding_the_steering_when_commands_stop() -> None:
    stream = [(0.1 * k, VelocityCommand(2.0, 0.3)) for k in range(60)]  # last at 5.9 s
    stamps, speed, steer = run_stream(LIMITS, stream, 12.0)
    held = steer[np.searchsorted(stamps, 5.9)]
    after = stamps > 5.9 + 0.5 + 1e-9
    assert np.all(np.diff(speed[after]) <= 0)  # decelerating only
    assert np.allclose(np.diff(speed[after][:50]), -LIMITS.max_accel * PERIOD)  # at max_accel
    assert speed[-1] == 0.0
    assert np.all(steer[stamps > 5.9] == held)
    # Still the old command until the timeout.
    assert np.all(speed[(stamps > 5.9) & (stamps <= 6.4)] == 2.0)


def test_commands_going_back_in_time_are_refused() -> None:
    ctl = SpeedController(LIMITS)
    ctl.receive(1.0, VelocityCommand(1.0, 0.0))
    with pytest.raises(ValueError):
        ctl.receive(0.5, VelocityCommand(1.0, 0.0))
