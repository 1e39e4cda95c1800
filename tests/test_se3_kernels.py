"""SE(3) exp/log kernels of mapping3d against scipy's rotations and each other."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from surveyor.mapping3d.se3_kernels import scale_motion, se3_exp, se3_log, so3_exp, so3_log

finite = st.floats(-3.0, 3.0, allow_nan=False)
twists = st.lists(finite, min_size=6, max_size=6).map(np.array)


@settings(max_examples=60, deadline=None)
@given(twists)
def test_so3_exp_matches_scipy_and_log_inverts_it(xi: np.ndarray) -> None:
    w = xi[3:]
    r = so3_exp(w)
    np.testing.assert_allclose(r, Rotation.from_rotvec(w).as_matrix(), atol=1e-9)
    if np.linalg.norm(w) < np.pi - 1e-3:
        np.testing.assert_allclose(so3_log(r), w, atol=1e-7)
    else:  # near π the rotation vector is defined up to its sign and a turn: compare rotations
        np.testing.assert_allclose(so3_exp(so3_log(r)), r, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(twists)
def test_se3_log_inverts_exp(xi: np.ndarray) -> None:
    m = se3_exp(xi)
    np.testing.assert_allclose(se3_exp(se3_log(m)), m, atol=1e-6)


def test_small_angles_and_pi_are_stable() -> None:
    for w in (
        [1e-9, 0, 0],
        [0, 0, np.pi],
        [np.pi - 1e-6, 0, 0],
        [0, -np.pi / np.sqrt(2)] * 1 + [np.pi / np.sqrt(2)],
    ):
        r = Rotation.from_rotvec(np.array(w, dtype=float)).as_matrix()
        np.testing.assert_allclose(so3_exp(so3_log(r)), r, atol=1e-6)


def test_scale_motion_halves_a_constant_velocity_motion() -> None:
    m = se3_exp(np.array([1.0, 0.2, 0.0, 0.0, 0.1, 0.4]))
    half = scale_motion(m, 0.5)
    np.testing.assert_allclose(half @ half, m, atol=1e-12)
    np.testing.assert_allclose(scale_motion(m, 0.0), np.eye(4), atol=1e-15)
