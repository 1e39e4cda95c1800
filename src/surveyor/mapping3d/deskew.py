"""Motion compensation of one sweep: every point moved into the sensor frame at the scan stamp.

A spinning LiDAR measures its points over a sweep while it moves; with the motion of one sweep
``delta`` (the sensor frame at the stamp to the one a sweep later, constant velocity assumed)
a point measured at the fraction ``s`` of the sweep after the stamp was seen from
``exp(s log(delta))``, so that pose maps it back into the stamp's frame.

Per-point times are offsets (s) from the scan stamp; they are normalised by the sweep's own
duration (``max - min`` of the times), so the stamp may be at the start, the end or the middle
of the sweep and the times may be in any unit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping3d.se3_kernels import se3_log


@njit(cache=True)
def _move_points(
    points: np.ndarray,
    fractions: np.ndarray,
    xi: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out[n] = exp(fractions[n] * xi) points[n]``, with Rodrigues' formula per point."""
    for n in range(points.shape[0]):
        s = fractions[n]
        rx, ry, rz = s * xi[0], s * xi[1], s * xi[2]
        wx, wy, wz = s * xi[3], s * xi[4], s * xi[5]
        th2 = wx * wx + wy * wy + wz * wz
        th = np.sqrt(th2)
        if th < 1e-5:
            a, b, c = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0
        else:
            a, b, c = np.sin(th) / th, (1.0 - np.cos(th)) / th2, (th - np.sin(th)) / (th2 * th)
        px, py, pz = points[n, 0], points[n, 1], points[n, 2]
        # w x p and w x (w x p), for R p = p + a (w x p) + b w x (w x p)
        cx, cy, cz = wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px
        ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
        # V rho = rho + b (w x rho) + c w x (w x rho)
        ux, uy, uz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
        uux, uuy, uuz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
        out[n, 0] = px + a * cx + b * ccx + rx + b * ux + c * uux
        out[n, 1] = py + a * cy + b * ccy + ry + b * uy + c * uuy
        out[n, 2] = pz + a * cz + b * ccz + rz + b * uz + c * uuz


def sweep_fractions(times: np.ndarray) -> np.ndarray:
    """Per-point offsets from the stamp as fractions of the sweep's duration (0 at the stamp)."""
    t = np.asarray(times, dtype=np.float64)
    span = float(t.max() - t.min()) if t.size else 0.0
    if span <= 0.0:
        return np.zeros_like(t)
    return t / span


def deskew(points: np.ndarray, times: np.ndarray, sweep_motion: np.ndarray) -> np.ndarray:
    """``points`` (N, 3) measured at ``times`` (N,) offsets from the stamp, moved into the
    sensor frame at the stamp, given the sensor's motion over one sweep (4x4)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    out = np.empty_like(pts)
    xi = se3_log(np.ascontiguousarray(sweep_motion, dtype=np.float64))
    _move_points(pts, sweep_fractions(times), xi, out)
    return out
