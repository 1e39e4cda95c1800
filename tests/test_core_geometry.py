"""SE(2)/SE(3) algebra: identities that must hold for any pose (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2, se3

coord = st.floats(-100, 100, allow_nan=False)
angle = st.floats(-10, 10, allow_nan=False)
pose2 = st.tuples(coord, coord, angle).map(np.array)
quat = (
    st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: np.array(q) / np.linalg.norm(q))
)


def _close_pose(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    return np.allclose(a[..., :2], b[..., :2], atol=tol) and np.allclose(
        se2.wrap_angle(a[..., 2] - b[..., 2]), 0.0, atol=tol
    )


@given(pose2)
def test_se2_inverse_gives_identity(p: np.ndarray) -> None:
    assert _close_pose(se2.compose(p, se2.inverse(p)), np.zeros(3), 1e-7)


@given(pose2, pose2, pose2)
def test_se2_compose_is_associative(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> None:
    assert _close_pose(se2.compose(se2.compose(a, b), c), se2.compose(a, se2.compose(b, c)), 1e-6)


@given(pose2, pose2)
def test_se2_matches_matrix_product(a: np.ndarray, b: np.ndarray) -> None:
    m = se2.to_matrix(a) @ se2.to_matrix(b)
    assert _close_pose(se2.compose(a, b), se2.from_matrix(m), 1e-7)


@given(pose2, st.lists(st.tuples(coord, coord), min_size=1, max_size=20))
def test_se2_transform_points_matches_compose(p: np.ndarray, pts: list) -> None:
    pts_a = np.asarray(pts, dtype=float)
    out = se2.transform_points(p, pts_a)
    as_poses = np.column_stack([pts_a, np.zeros(len(pts_a))])
    assert np.allclose(out, se2.compose(p, as_poses)[:, :2], atol=1e-7)


def test_se2_interpolate_takes_short_arc() -> None:
    a = np.array([0.0, 0.0, np.pi - 0.1])
    b = np.array([2.0, 0.0, -np.pi + 0.1])
    mid = se2.interpolate(a, b, 0.5)
    assert np.allclose(mid[:2], [1.0, 0.0])
    assert abs(abs(mid[2]) - np.pi) < 1e-9


def test_se2_batch_broadcasts() -> None:
    a = np.random.default_rng(0).normal(size=(50, 3))
    b = np.random.default_rng(1).normal(size=(50, 3))
    batch = se2.compose(a, b)
    one = np.stack([se2.compose(x, y) for x, y in zip(a, b, strict=True)])
    assert np.allclose(batch, one)


@given(quat)
def test_quaternion_matrix_round_trip(q: np.ndarray) -> None:
    q2 = se3.matrix_to_quat(se3.quat_to_matrix(q))
    assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-7


@given(quat, quat)
def test_quat_multiply_matches_matrices(a: np.ndarray, b: np.ndarray) -> None:
    m = se3.quat_to_matrix(se3.quat_multiply(a, b))
    assert np.allclose(m, se3.quat_to_matrix(a) @ se3.quat_to_matrix(b), atol=1e-9)


@settings(max_examples=50)
@given(quat, quat, st.floats(0, 1))
def test_slerp_stays_on_the_arc(a: np.ndarray, b: np.ndarray, alpha: float) -> None:
    q = se3.quat_slerp(a, b, alpha)
    assert abs(np.linalg.norm(q) - 1) < 1e-9
    ra, rb, rq = (se3.quat_to_matrix(x) for x in (a, b, q))
    total = se3.rotation_angle(ra.T @ rb)
    # Angles from a and to b add up to the whole shortest arc.
    assert abs(se3.rotation_angle(ra.T @ rq) + se3.rotation_angle(rq.T @ rb) - total) < 1e-6


@given(quat, st.tuples(coord, coord, coord))
def test_se3_inverse(q: np.ndarray, t: tuple) -> None:
    m = se3.from_translation_quat(np.array(t), q)
    assert np.allclose(se3.compose(m, se3.inverse(m)), np.eye(4), atol=1e-9)


@given(pose2)
def test_se2_se3_round_trip(p: np.ndarray) -> None:
    assert _close_pose(se3.se3_to_se2(se3.se2_to_se3(p)), p, 1e-9)


def test_rpy_yaw_only_matches_yaw_quat() -> None:
    assert np.allclose(se3.from_rpy(0, 0, 0.7), se3.yaw_to_quat(0.7))
    assert abs(se3.quat_to_yaw(se3.from_rpy(0, 0, -2.5)) + 2.5) < 1e-12
