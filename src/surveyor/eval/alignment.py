"""Umeyama least-squares alignment of point sets: SE(3), SE(2) (yaw + xy only) and Sim(3)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import SurveyorError
from surveyor.eval.choices import Alignment

__all__ = ["Alignment", "align_transform", "apply_alignment", "umeyama"]


def umeyama(
    src: NDArray[np.float64], dst: NDArray[np.float64], with_scale: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """R, t, s minimising sum |dst - (s R src + t)|^2 (Umeyama 1991). Points are rows."""
    if src.shape != dst.shape or len(src) < 2:
        raise SurveyorError("alignment needs at least two matched positions")
    d = src.shape[1]
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    var_s = float((xs**2).sum() / len(src))
    cov = xd.T @ xs / len(src)
    u, sv, vt = np.linalg.svd(cov)
    s_fix = np.eye(d)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_fix[-1, -1] = -1.0
    r = u @ s_fix @ vt
    scale = float(np.trace(np.diag(sv) @ s_fix) / var_s) if with_scale and var_s > 0 else 1.0
    t = mu_d - scale * r @ mu_s
    return r, t, scale


def align_transform(
    est_xyz: NDArray[np.float64], ref_xyz: NDArray[np.float64], mode: Alignment
) -> tuple[NDArray[np.float64], float]:
    """4x4 rigid transform (rotation, translation) and scale mapping estimate onto reference."""
    m = np.eye(4)
    if mode is Alignment.NONE:
        return m, 1.0
    if mode is Alignment.SE2:
        r2, t2, _ = umeyama(est_xyz[:, :2], ref_xyz[:, :2])
        m[:2, :2] = r2
        m[:2, 3] = t2
        return m, 1.0
    r, t, s = umeyama(est_xyz, ref_xyz, with_scale=mode is Alignment.SIM3)
    m[:3, :3] = r
    m[:3, 3] = t
    return m, s


def apply_alignment(
    mats: NDArray[np.float64], transform: NDArray[np.float64], scale: float
) -> NDArray[np.float64]:
    out = transform @ mats
    # Scale acts on positions only; orientations take the rotation part of the transform.
    out[:, :3, 3] = scale * (transform[:3, :3] @ mats[:, :3, 3].T).T + transform[:3, 3]
    return out
