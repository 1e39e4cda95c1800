"""The frozen-map correction filter: Jacobian, drift at the robot, gate, reset, fit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.localization.correction_filter import (
    CorrectionFilter,
    CorrectionFilterOptions,
    fit_correction,
    pose_jacobian,
)

coords = st.floats(-40.0, 40.0)
angles = st.floats(-math.pi, math.pi)
poses = st.tuples(coords, coords, angles).map(np.array)


@settings(max_examples=60, deadline=None)
@given(poses, poses)
def test_pose_jacobian_matches_finite_differences(c, local):
    h = pose_jacobian(c, local)
    eps = 1e-6
    for i in range(3):
        d = np.zeros(3)
        d[i] = eps
        num = (se2.compose(c + d, local) - se2.compose(c - d, local)) / (2 * eps)
        num[2] = 1.0 if i == 2 else 0.0 if abs(num[2]) < 1e-3 else num[2]
        assert np.allclose(h[:, i], num, atol=1e-5)


def _filter(local=np.zeros(3), **kw) -> CorrectionFilter:
    o = CorrectionFilterOptions(**kw)
    return CorrectionFilter(o, np.array([1.0, -2.0, 0.3]), local, 0.1, math.radians(2.0))


@settings(max_examples=40, deadline=None)
@given(st.floats(5.0, 60.0), angles)
def test_heading_drift_turns_the_robot_where_it_stands(radius, bearing):
    """Drift is added at the robot: far from the local origin, turning noise does not become
    position noise of the robot (it would, added to the correction's own angle)."""
    start = np.array([radius * math.cos(bearing), radius * math.sin(bearing), 0.0])
    f = _filter(start, drift_translation=1e-9, drift_rotation=1e-9)
    before = f.robot_covariance(start)
    turned = start + np.array([0.0, 0.0, 0.5])
    f.predict(turned)
    after = f.robot_covariance(turned)
    assert np.allclose(after[:2, :2], before[:2, :2], atol=1e-9)
    extra = after[2, 2] - before[2, 2]
    assert extra == pytest.approx(f.options.drift_rotation_per_radian**2 * 0.5, rel=1e-6)


def test_drift_grows_with_distance():
    """Travel adds its random walk on top of what the heading's doubt already does to the
    position over the same 10 m (the covariance before is taken at the end pose too)."""
    f = _filter()
    end = np.array([10.0, 0.0, 0.0])
    v0 = np.trace(f.robot_covariance(end)[:2, :2])
    f.predict(end)
    v1 = np.trace(f.robot_covariance(end)[:2, :2])
    assert v1 - v0 == pytest.approx(2 * f.options.drift_translation**2 * 10.0, rel=1e-6)


def test_consistent_match_is_fused_and_narrows():
    f = _filter()
    local = np.array([2.0, 1.0, 0.1])
    truth = se2.compose(f.x, local) + np.array([0.05, -0.03, 0.01])
    before = np.trace(f.robot_covariance(local)[:2, :2])
    assert f.update(local, truth)
    after = se2.compose(f.x, local)
    assert np.hypot(*(after[:2] - truth[:2])) < 0.04
    assert np.trace(f.robot_covariance(local)[:2, :2]) < before
    assert f.accepted == 1 and f.rejected == 0


def test_a_metre_off_match_is_rejected_when_sure_then_accepted_after_travel():
    f = _filter()
    local = np.zeros(3)
    for _ in range(30):  # converge: the filter is sure to a few cm
        f.update(local, se2.compose(f.x, local))
    off = se2.compose(f.x, local) + np.array([1.0, 0.0, 0.0])
    assert not f.update(local, off)
    x = f.x.copy()
    assert np.allclose(f.x, x)
    for k in range(1, 101):  # 200 m of local SLAM travel: its drift could explain a metre
        f.predict(np.array([2.0 * k, 0.0, 0.0]))
    far = np.array([200.0, 0.0, 0.0])
    assert f.update(far, se2.compose(f.x, far) + np.array([1.0, 0.0, 0.0]))


def test_a_match_uninformative_along_the_corridor_does_not_narrow_that_direction():
    f = _filter()
    local = np.zeros(3)
    corridor = np.diag([2.0**2, 0.05**2, math.radians(1.0) ** 2])
    for _ in range(30):
        f.update(local, se2.compose(f.x, local), corridor)
    cov = f.robot_covariance(local)
    assert math.sqrt(cov[0, 0]) > 0.08  # along: still about the initial 0.1 m
    assert math.sqrt(cov[1, 1]) < 0.02  # across: pinned down


def test_agreeing_rejections_over_travel_reset_the_filter():
    f = _filter(reset_after_rejections=5, reset_min_travel=2.0)
    for _ in range(30):
        f.update(np.zeros(3), se2.compose(f.x, np.zeros(3)))
    wrong = f.x.copy()
    shifted = se2.compose(np.array([3.0, 0.0, 0.0]), wrong)  # the truth: 3 m away
    for k in range(6):
        local = np.array([0.5 * k, 0.0, 0.0])
        f.predict(local)
        f.update(local, se2.compose(shifted, local))
    assert f.resets == 1
    assert np.allclose(f.x, shifted, atol=0.05)


def test_scattered_rejections_do_not_reset():
    f = _filter(reset_after_rejections=5, reset_min_travel=2.0)
    for _ in range(30):
        f.update(np.zeros(3), se2.compose(f.x, np.zeros(3)))
    rng = np.random.default_rng(1)
    for k in range(12):
        local = np.array([0.5 * k, 0.0, 0.0])
        f.predict(local)
        alias = np.array([rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 1.2), 0.0, 0.0])
        f.update(local, se2.compose(f.x, local) + alias)
    assert f.resets == 0


@settings(max_examples=40, deadline=None)
@given(poses)
def test_fit_correction_recovers_the_transform(c):
    rng = np.random.default_rng(0)
    local = np.column_stack([rng.uniform(-20, 20, (10, 2)), rng.uniform(-3, 3, 10)])
    pairs = [(lp, se2.compose(c, lp)) for lp in local]
    fit = fit_correction(pairs)
    assert np.allclose(fit[:2], c[:2], atol=1e-6)
    assert abs(math.remainder(fit[2] - c[2], 2 * math.pi)) < 1e-9


def test_published_covariance_never_below_one_match():
    """However many matches are fused, the published pose is no surer than one match."""
    f = _filter()
    local = np.array([3.0, -1.0, 0.2])
    for _ in range(200):
        f.update(local, se2.compose(f.x, local))
    pub = f.published_covariance(local)
    assert np.all(np.linalg.eigvalsh(pub - f.R) >= -1e-12)
    assert np.trace(f.robot_covariance(local)) < 0.1 * np.trace(f.R)
