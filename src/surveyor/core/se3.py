"""SE(3) poses as ``(..., 4, 4)`` homogeneous matrices, with quaternion (x, y, z, w) helpers.

TUM/ROS order is kept for quaternions: ``(qx, qy, qz, qw)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def quat_normalize(q: ArrayLike) -> Array:
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0, n, 1.0)


def quat_to_matrix(q: ArrayLike) -> Array:
    x, y, z, w = np.moveaxis(quat_normalize(q), -1, 0)
    r = np.empty(np.shape(x) + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def matrix_to_quat(r: ArrayLike) -> Array:
    """Rotation matrices to unit quaternions (x, y, z, w) with w >= 0 (Shepperd's method)."""
    r = np.asarray(r, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for k, m in enumerate(flat):  # small batches only (conversion at I/O boundaries)
        tr = m[0, 0] + m[1, 1] + m[2, 2]
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
        elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
        elif m[1, 1] > m[2, 2]:
            s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
        q = np.asarray(q)
        out[k] = q if q[3] >= 0 else -q
    return quat_normalize(out.reshape(r.shape[:-2] + (4,)))


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Array:
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_slerp(a: ArrayLike, b: ArrayLike, alpha: ArrayLike) -> Array:
    """Shortest-arc spherical interpolation."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    alpha = np.asarray(alpha, dtype=np.float64)
    d = np.sum(a * b, axis=-1)
    b = np.where((d < 0)[..., None], -b, b)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-9
    safe = np.where(small, 1.0, sin_t)
    wa = np.where(small, 1.0 - alpha, np.sin((1.0 - alpha) * theta) / safe)
    wb = np.where(small, alpha, np.sin(alpha * theta) / safe)
    return quat_normalize(wa[..., None] * a + wb[..., None] * b)


def yaw_to_quat(yaw: ArrayLike) -> Array:
    yaw = np.asarray(yaw, dtype=np.float64)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


def quat_to_yaw(q: ArrayLike) -> Array:
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def from_translation_quat(t: ArrayLike, q: ArrayLike) -> Array:
    t = np.asarray(t, dtype=np.float64)
    m = np.zeros(t.shape[:-1] + (4, 4))
    m[..., :3, :3] = quat_to_matrix(q)
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def to_translation_quat(m: ArrayLike) -> tuple[Array, Array]:
    m = np.asarray(m, dtype=np.float64)
    return m[..., :3, 3].copy(), matrix_to_quat(m[..., :3, :3])


def inverse(m: ArrayLike) -> Array:
    m = np.asarray(m, dtype=np.float64)
    r = np.swapaxes(m[..., :3, :3], -1, -2)
    out = np.zeros_like(m)
    out[..., :3, :3] = r
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", r, m[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def compose(a: ArrayLike, b: ArrayLike) -> Array:
    return np.asarray(a, dtype=np.float64) @ np.asarray(b, dtype=np.float64)


def between(a: ArrayLike, b: ArrayLike) -> Array:
    return compose(inverse(a), b)


def transform_points(m: ArrayLike, points: ArrayLike) -> Array:
    m = np.asarray(m, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def rotation_angle(r: ArrayLike) -> Array:
    """Angle (rad) of rotation matrices, robust near 0 and pi."""
    r = np.asarray(r, dtype=np.float64)
    tr = np.trace(r, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def interpolate(a: ArrayLike, b: ArrayLike, alpha: float) -> Array:
    ta, qa = to_translation_quat(a)
    tb, qb = to_translation_quat(b)
    return from_translation_quat(ta + alpha * (tb - ta), quat_slerp(qa, qb, alpha))


def from_rpy(roll: float, pitch: float, yaw: float) -> Array:
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def se2_to_se3(p: ArrayLike) -> Array:
    p = np.asarray(p, dtype=np.float64)
    t = np.concatenate([p[..., :2], np.zeros(p.shape[:-1] + (1,))], axis=-1)
    return from_translation_quat(t, yaw_to_quat(p[..., 2]))


def se3_to_se2(m: ArrayLike) -> Array:
    m = np.asarray(m, dtype=np.float64)
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([m[..., 0, 3], m[..., 1, 3], yaw], axis=-1)
