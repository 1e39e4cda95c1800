"""SE(2) poses as float64 arrays ``(x, y, theta)``; every function also takes ``(N, 3)`` batches."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def wrap_angle(a: ArrayLike) -> Array:
    """Wrap angles to [-pi, pi)."""
    a = np.asarray(a, dtype=np.float64)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _as_poses(p: ArrayLike) -> Array:
    return np.asarray(p, dtype=np.float64)


def compose(a: ArrayLike, b: ArrayLike) -> Array:
    """a ∘ b: pose b expressed in a's frame, mapped to a's parent frame. Broadcasts over batches."""
    a = _as_poses(a)
    b = _as_poses(b)
    c = np.cos(a[..., 2])
    s = np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    th = wrap_angle(a[..., 2] + b[..., 2])
    return np.stack([x, y, th], axis=-1)


def inverse(a: ArrayLike) -> Array:
    a = _as_poses(a)
    c = np.cos(a[..., 2])
    s = np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


def between(a: ArrayLike, b: ArrayLike) -> Array:
    """a⁻¹ ∘ b: the motion from a to b expressed in a's frame."""
    return compose(inverse(a), b)


def transform_points(pose: ArrayLike, points: ArrayLike) -> Array:
    """Map ``(N, 2)`` points from the pose's frame to its parent frame."""
    pose = _as_poses(pose)
    pts = np.asarray(points, dtype=np.float64)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    out = np.empty_like(pts)
    out[:, 0] = c * pts[:, 0] - s * pts[:, 1] + pose[0]
    out[:, 1] = s * pts[:, 0] + c * pts[:, 1] + pose[1]
    return out


def interpolate(a: ArrayLike, b: ArrayLike, alpha: ArrayLike) -> Array:
    """Linear in translation, shortest arc in rotation; alpha=0 gives a, alpha=1 gives b."""
    a = _as_poses(a)
    b = _as_poses(b)
    alpha = np.asarray(alpha, dtype=np.float64)
    xy = a[..., :2] + alpha[..., None] * (b[..., :2] - a[..., :2])
    dth = wrap_angle(b[..., 2] - a[..., 2])
    th = wrap_angle(a[..., 2] + alpha * dth)
    return np.concatenate([xy, th[..., None]], axis=-1)


def to_matrix(p: ArrayLike) -> Array:
    p = _as_poses(p)
    c, s = np.cos(p[2]), np.sin(p[2])
    return np.array([[c, -s, p[0]], [s, c, p[1]], [0.0, 0.0, 1.0]])


def from_matrix(m: ArrayLike) -> Array:
    m = np.asarray(m, dtype=np.float64)
    return np.array([m[0, 2], m[1, 2], np.arctan2(m[1, 0], m[0, 0])])


def interpolate_trajectory(stamps: ArrayLike, poses: ArrayLike, t: ArrayLike) -> Array:
    """Poses at times ``t`` from a time-sorted trajectory; clamps outside the stamped span."""
    stamps = np.asarray(stamps, dtype=np.float64)
    poses = _as_poses(poses)
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if len(stamps) == 1:
        return np.repeat(poses[:1], len(t), axis=0)
    i = np.clip(np.searchsorted(stamps, t, side="right") - 1, 0, len(stamps) - 2)
    span = stamps[i + 1] - stamps[i]
    alpha = np.where(span > 0, (t - stamps[i]) / np.where(span > 0, span, 1.0), 0.0)
    return interpolate(poses[i], poses[i + 1], np.clip(alpha, 0.0, 1.0))
