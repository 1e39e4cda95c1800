"""Planar UKF: agrees with the EKF where both should, handles the heading wrap, gates jumps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.odometry.ekf import PlanarEKF, make_filter
from surveyor.odometry.fusion_config import FilterOptions
from surveyor.odometry.ukf import PlanarUKF
from tests.test_ekf import fuse_sim, heading_errors, position_errors, simulated_run


def _pair() -> tuple[PlanarEKF, PlanarUKF]:
    e = make_filter(FilterOptions(kind="ekf"))
    u = make_filter(FilterOptions(kind="ukf"))
    assert isinstance(e, PlanarEKF) and isinstance(u, PlanarUKF)
    return e, u


def test_weights_sum_to_one_and_sigma_points_reproduce_the_covariance() -> None:
    _, u = _pair()
    u.initialize(0.0, [1.0, 2.0, 0.5], np.diag([0.3, 0.2, 0.1]), velocity=(1.0, 0.2))
    assert u.wm.sum() == pytest.approx(1.0)
    pts = u.sigma_points()
    d = pts - u.x
    d[:, 2] = se2.wrap_angle(d[:, 2])
    np.testing.assert_allclose((d * u.wc[:, None]).T @ d, u.p, atol=1e-12)


def test_ukf_matches_ekf_when_the_uncertainty_is_small() -> None:
    e, u = _pair()
    rng = np.random.default_rng(0)
    for f in (e, u):
        f.initialize(0.0, [0.0, 0.0, 0.2], velocity=(0.5, 0.1))
    for k in range(1, 400):
        t = 0.02 * k
        v = 0.5 + 0.2 * math.sin(0.3 * t)
        w = 0.1 + 0.05 * rng.standard_normal()
        for f in (e, u):
            f.update_yaw_rate(t, w, 0.01)
            if k % 5 == 0:
                f.update_twist(t, v, None, 0.02)
    assert np.linalg.norm(e.pose[:2] - u.pose[:2]) < 0.01
    assert abs(se2.wrap_angle(e.pose[2] - u.pose[2])) < 1e-3
    np.testing.assert_allclose(np.diag(e.p), np.diag(u.p), rtol=0.05, atol=1e-6)


def test_heading_across_the_wrap() -> None:
    _, u = _pair()
    u.initialize(0.0, [0.0, 0.0, math.pi - 0.01], np.diag([0.01, 0.01, 0.04]), (0.0, 0.3))
    for k in range(1, 11):
        u.update_yaw_rate(0.01 * k, 0.3, 0.01)
    # it crossed +π: the circular mean keeps it near ±π instead of averaging to 0
    assert abs(se2.wrap_angle(u.pose[2] - (math.pi - 0.01 + 0.03))) < 0.01
    assert u.update_yaw(0.2, -math.pi + 0.02, 0.01)  # offset reference, across the wrap
    assert u.update_pose(0.3, [0.0, 0.0, -math.pi + 0.05], np.diag([1.0, 1.0, 0.01]))
    assert abs(u.pose[2]) > 3.0


def test_ukf_gate_rejects_a_position_jump() -> None:
    _, u = _pair()
    u.initialize(0.0, [0.0, 0.0, 0.0], np.diag([0.25, 0.25, 0.01]), velocity=(0.0, 0.0))
    assert u.update_position(0.1, [0.3, -0.2], 0.5)
    assert not u.update_position(0.2, [20.3, -0.2], 0.5)
    assert u.gate.stats.rejected["gps"] == 1


def test_ukf_agrees_with_ekf_on_the_simulated_run() -> None:
    run = simulated_run()
    e = fuse_sim(run)  # the default: ekf
    u = fuse_sim(run, "filter.kind=ukf")
    he, hu = heading_errors(run, e.fused), heading_errors(run, u.fused)
    pe, pu = position_errors(run, e.fused), position_errors(run, u.fused)
    rms = lambda x: float(np.sqrt(np.mean(x * x)))  # noqa: E731
    # the same accuracy class: within 25 % of each other and both far better than the wheels
    assert rms(hu) == pytest.approx(rms(he), rel=0.25)
    assert pu.max() == pytest.approx(pe.max(), rel=0.25)
    assert pu.max() < 0.3 * position_errors(run, e.wheel).max()
    assert u.report()["gate_rejections"] == e.report()["gate_rejections"]
