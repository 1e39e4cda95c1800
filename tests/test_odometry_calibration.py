"""Online odometry calibration against matched motion (odometry.odometry_calibration)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.odometry.odometry_calibration import OdometryCalibration, OdometryCalibrationOptions
from surveyor.odometry.pose_extrapolator import PoseExtrapolator

ON = OdometryCalibrationOptions(enabled=True)


def _feed(cal: OdometryCalibration, s: float, r: float, b: float, n: int, seed: int = 0) -> None:
    """``n`` odometry steps of a robot whose odometry errs by scale 1/s, turn 1/r, drift -b."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        d, turn = rng.uniform(0.3, 1.2), rng.uniform(-0.5, 0.5)
        odom = np.array([d, rng.normal(0, 0.01), turn])
        matched = np.array([s * odom[0], s * odom[1], r * turn + b * math.hypot(d, odom[1])])
        cal.add(odom, matched)


@given(st.floats(0.95, 1.05), st.floats(0.95, 1.05), st.floats(-0.02, 0.02))
@settings(max_examples=30, deadline=None)
def test_recovers_scale_turn_scale_and_drift(s: float, r: float, b: float) -> None:
    cal = OdometryCalibration(ON)
    _feed(cal, s, r, b, 300)
    es, er, eb = cal.parameters()
    assert abs(es - s) < 0.005 and abs(er - r) < 0.01 and abs(eb - b) < 0.002


def test_applies_only_when_enabled_and_after_enough_travel() -> None:
    step = np.array([1.0, 0.0, 0.1])
    off = OdometryCalibration(OdometryCalibrationOptions(enabled=False))
    _feed(off, 0.98, 1.0, 0.01, 100)
    assert np.array_equal(off.correct(step), step)
    cal = OdometryCalibration(ON)
    _feed(cal, 0.98, 1.0, 0.01, 5)  # under min_distance_m of travel
    assert not cal.active and np.array_equal(cal.correct(step), step)
    _feed(cal, 0.98, 1.0, 0.01, 100)
    fixed = cal.correct(step)
    assert cal.active and abs(fixed[0] - 0.98) < 0.005 and abs(fixed[2] - 0.11) < 0.003


def test_gross_disagreements_are_left_out() -> None:
    cal = OdometryCalibration(ON)
    _feed(cal, 1.0, 1.0, 0.0, 100)
    for _ in range(20):  # a slipping wheel / a failed match: 1 m of odometry, 0.2 m matched
        cal.add(np.array([1.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0]))
    assert cal.rejected == 20
    assert abs(cal.parameters()[0] - 1.0) < 1e-6


def test_the_extrapolator_predicts_with_the_corrected_odometry() -> None:
    class Buffer:  # odometry that reports 2 % too far: 1.02 m per 1 m driven
        def covers(self, t: float, tolerance: float) -> bool:
            return True

        def at(self, t: float) -> np.ndarray:
            return np.array([1.02 * t, 0.0, 0.0])

    e = PoseExtrapolator(Buffer(), calibration=OdometryCalibration(ON))  # type: ignore[arg-type]
    assert e.measured_heading_drift() is None  # nothing compared yet
    for t in range(40):
        e.add_pose(float(t), np.array([float(t), 0.0, 0.0]))
    pred = e.predict(40.0)
    assert abs(pred[0] - 40.0) < 0.01
    drift = e.measured_heading_drift()
    assert drift is not None and abs(drift) < 1e-3  # straight driving: no drift
    assert np.allclose(se2.between(e.graph_odometry(39.0), e.graph_odometry(39.0)), 0.0)


def test_heading_noise_is_measured_from_prior_free_deviations() -> None:
    """Prior-free matches off the odometry's heading by 1° of noise plus 5 % of the turn: the
    fitted model gives back about that, larger for sharper turns; nothing before the
    calibration applies."""
    cal = OdometryCalibration(ON)
    assert cal.heading_noise(1.0, 0.0) is None
    rng = np.random.default_rng(3)
    for _ in range(400):
        d, turn = rng.uniform(0.5, 1.5), rng.uniform(-0.8, 0.8)
        step = np.array([d, 0.0, turn])
        cal.add(step, step)
        cal.add_heading_deviation(step, rng.normal(0.0, math.hypot(math.radians(1.0), 0.05 * turn)))
    straight, sharp = cal.heading_noise(1.0, 0.0), cal.heading_noise(1.0, 0.8)
    assert straight is not None and sharp is not None
    assert 0.7 < math.degrees(straight) < 1.4
    assert abs(sharp - math.hypot(math.radians(1.0), 0.04)) < math.radians(0.5)
    assert len(cal.summary()["heading_noise_deg"]) == 3  # type: ignore[arg-type]


def test_the_heading_prior_follows_the_measured_noise_below_its_limit() -> None:
    from surveyor.mapping.local_trajectory_builder import LocalSlamOptions, LocalTrajectoryBuilder

    odometry = [np.zeros(3)]  # drives 1 m and turns 0.1 rad per second
    for _ in range(80):
        odometry.append(se2.compose(odometry[-1], [1.0, 0.0, 0.1]))

    class Buffer:
        def covers(self, t: float, tolerance: float) -> bool:
            return True

        def at(self, t: float) -> np.ndarray:
            return odometry[round(t)]

    def builder(limit_deg: float) -> LocalTrajectoryBuilder:
        e = PoseExtrapolator(Buffer(), calibration=OdometryCalibration(ON))  # type: ignore[arg-type]
        b = LocalTrajectoryBuilder(LocalSlamOptions(heading_prior_below=math.radians(limit_deg)), e)
        rng = np.random.default_rng(0)
        for t in range(60):  # matched as odometry says; prior-free searches 1° off at random
            e.note_heading_deviation(float(t), rng.normal(0.0, math.radians(1.0)))
            e.add_pose(float(t), odometry[t])
        return b

    default = LocalSlamOptions().real_time_correlative.rotation_delta_cost_weight
    b = builder(3.0)
    sigma = b.extrapolator.heading_noise(60.0)
    assert sigma is not None and 0.6 < math.degrees(sigma) < 1.5
    weight = b._prior_search(60.0).options.rotation_delta_cost_weight
    assert weight == pytest.approx(1.0 / (math.sqrt(2.0) * sigma)) and b.heading_priors == 1
    b = builder(0.3)  # odometry noisier than the limit: the fixed weight
    assert b._prior_search(60.0).options.rotation_delta_cost_weight == default
    assert b.heading_priors == 0
