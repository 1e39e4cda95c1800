"""SE(3) exponential and logarithm as numba kernels, callable from other kernels.

A twist ``xi`` is ``(rho_x, rho_y, rho_z, w_x, w_y, w_z)``: translation part first, rotation
vector (axis times angle, rad) second; ``exp(xi)`` is a 4x4 homogeneous matrix.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_SMALL = 1e-10


@njit(cache=True)
def _skew(w: np.ndarray) -> np.ndarray:
    s = np.zeros((3, 3))
    s[0, 1], s[0, 2] = -w[2], w[1]
    s[1, 0], s[1, 2] = w[2], -w[0]
    s[2, 0], s[2, 1] = -w[1], w[0]
    return s


@njit(cache=True)
def _left_jacobian_terms(theta: float) -> tuple[float, float, float]:
    """(sin θ/θ, (1 - cos θ)/θ², (θ - sin θ)/θ³), with their series near θ = 0."""
    if theta < 1e-5:
        t2 = theta * theta
        return 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    return (
        np.sin(theta) / theta,
        (1.0 - np.cos(theta)) / (theta * theta),
        (theta - np.sin(theta)) / (theta * theta * theta),
    )


@njit(cache=True)
def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``w`` (Rodrigues)."""
    theta = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    a, b, _ = _left_jacobian_terms(theta)
    k = _skew(w)
    return np.eye(3) + a * k + b * (k @ k)


@njit(cache=True)
def so3_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector of the rotation matrix ``r``; stable near 0 and near π."""
    c = min(1.0, max(-1.0, 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)))
    theta = np.arccos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if theta < 1e-5:
        return 0.5 * v
    if np.pi - theta < 1e-4:  # axis from the symmetric part: sin θ is ~0
        d = np.array([r[0, 0], r[1, 1], r[2, 2]])
        i = int(np.argmax(d))
        axis = (r[:, i] + r[i, :]) * 0.5
        axis[i] = np.sqrt(max(0.0, (d[i] - c) / (1.0 - c)))
        axis[i] = max(axis[i], _SMALL)
        for j in range(3):
            if j != i:
                axis[j] = axis[j] / ((1.0 - c) * axis[i])
        axis = axis / np.sqrt(np.sum(axis * axis))
        if np.dot(axis, v) < 0.0:
            axis = -axis
        return theta * axis
    return theta / (2.0 * np.sin(theta)) * v


@njit(cache=True)
def se3_exp(xi: np.ndarray) -> np.ndarray:
    """Homogeneous matrix of the twist ``xi`` (translation part, rotation vector)."""
    w = xi[3:6].copy()
    theta = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    a, b, c = _left_jacobian_terms(theta)
    k = _skew(w)
    k2 = k @ k
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + a * k + b * k2
    v = np.eye(3) + b * k + c * k2
    out[:3, 3] = v @ xi[0:3].copy()
    return out


@njit(cache=True)
def se3_log(m: np.ndarray) -> np.ndarray:
    """Twist of the homogeneous matrix ``m``: the inverse of :func:`se3_exp`."""
    r = np.ascontiguousarray(m[:3, :3])
    w = so3_log(r)
    theta = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    a, b, c = _left_jacobian_terms(theta)
    k = _skew(w)
    v = np.eye(3) + b * k + c * (k @ k)
    out = np.empty(6)
    out[0:3] = np.linalg.solve(v, np.ascontiguousarray(m[:3, 3]))
    out[3:6] = w
    return out


@njit(cache=True)
def scale_motion(m: np.ndarray, fraction: float) -> np.ndarray:
    """``exp(fraction * log(m))``: the same constant-velocity motion over a fraction of the time."""
    return se3_exp(fraction * se3_log(m))
