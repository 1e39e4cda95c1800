"""Online odometry calibration against matched motion (odometry.odometry_calibration)."""

from __future__ import annotations

import math

import numpy as np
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
