"""KITTI-style drift: exact odometry has none; a scale error of s % drifts s %; a constant
heading error drifts as the chord it opens."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.core import se3
from surveyor.core.errors import SurveyorError
from surveyor.eval.odometry_drift import odometry_drift


def _straight(n: int, step: float) -> np.ndarray:
    m = np.tile(np.eye(4), (n, 1, 1))
    m[:, 0, 3] = np.arange(n) * step
    return m


def test_exact_odometry_has_no_drift() -> None:
    ref = _straight(50, 0.5)
    d = odometry_drift(ref, ref)
    assert d.translation_pct == pytest.approx(0.0, abs=1e-9)
    assert d.end_error_m == pytest.approx(0.0, abs=1e-9)
    assert d.lengths == (1.0, 2.0, 5.0, 10.0, 20.0)  # the short lengths that fit 24.5 m


def test_a_scale_error_drifts_by_that_fraction() -> None:
    ref = _straight(101, 1.0)
    est = _straight(101, 1.01)
    d = odometry_drift(est, ref)
    assert d.translation_pct == pytest.approx(1.0, rel=1e-6)
    assert d.end_error_m == pytest.approx(1.0, rel=1e-6)
    assert d.lengths == (100.0,)


def test_a_constant_rotation_error_shows_as_rotation_drift() -> None:
    ref = _straight(21, 1.0)
    est = ref.copy()
    turn = se3.from_translation_quat(np.zeros(3), se3.from_rpy(0.0, 0.0, np.radians(0.1)))
    for k in range(1, 21):
        est[k] = est[k - 1] @ turn @ se3.between(ref[k - 1], ref[k])
    d = odometry_drift(est, ref, lengths=(10.0,))
    assert d.rotation_deg_per_m == pytest.approx(0.1, rel=1e-3)
    assert d.translation_pct > 0


def test_mismatched_inputs_are_refused() -> None:
    with pytest.raises(SurveyorError):
        odometry_drift(_straight(3, 1.0), _straight(4, 1.0))
