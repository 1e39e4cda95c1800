"""Labelled synthetic LiDAR clouds for ground removal: a 16-beam spinning LiDAR (VLP-16-like,
±15° at 2°, 0.2° azimuth steps) over terrain with a 12 % ramp, a hill, a 0.15 m curb, walls,
boxes and poles. Labels: 0 ground (the ray hit the terrain, curb face included), 1 obstacle.

Ray casting in numba: obstacles analytically (boxes by slabs, poles as vertical cylinders),
the terrain by marching along the ray and bisecting the first sign change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

F64 = NDArray[np.float64]


@dataclass
class Scene:
    """Terrain: z = ramp + hill + curb; obstacles stand on it (they reach below the ground)."""

    ramp: tuple[float, float, float] = (8.0, 18.0, 0.12)  # x start, x end, slope (rises in +x)
    hill: tuple[float, float, float, float] = (-12.0, -10.0, 1.0, 5.0)  # x, y, height, sigma
    curb: tuple[float, float] = (5.0, 0.15)  # y of the edge, step height (y > edge is raised)
    # boxes: xmin, xmax, ymin, ymax, top z (walls are thin boxes)
    boxes: F64 = field(
        default_factory=lambda: np.array(
            [
                [4.0, 5.0, -3.0, -2.0, 0.8],
                [-6.0, -4.5, 2.0, 3.5, 1.2],
                [12.0, 13.0, -4.0, -3.0, 2.0],
                [-20.0, -19.6, -15.0, 15.0, 3.0],
                [-15.0, 15.0, 19.6, 20.0, 3.0],
                [9.0, 10.5, 7.0, 8.0, 0.6],
                [-30.0, 30.0, 30.0, 30.5, 5.0],  # the enclosure: 60 m x 60 m
                [-30.0, 30.0, -30.5, -30.0, 5.0],
                [30.0, 30.5, -30.0, 30.0, 5.0],
                [-30.5, -30.0, -30.0, 30.0, 5.0],
            ]
        )
    )
    poles: F64 = field(  # x, y, radius, top z
        default_factory=lambda: np.array(
            [[3.0, 3.0, 0.1, 3.0], [-3.0, -4.0, 0.15, 2.5], [7.0, -1.5, 0.08, 4.0]]
        )
    )

    def params(self) -> F64:
        return np.array([*self.ramp, *self.hill, *self.curb], dtype=np.float64)


@njit(cache=True)
def _terrain(x, y, p):  # pragma: no cover - numba
    z = p[2] * (min(max(x, p[0]), p[1]) - p[0])
    dx = x - p[3]
    dy = y - p[4]
    z += p[5] * math.exp(-(dx * dx + dy * dy) / (2.0 * p[6] * p[6]))
    if y > p[7]:
        z += p[8]
    return z


@njit(cache=True)
def _hit_obstacles(o, d, boxes, poles, tmax):  # pragma: no cover - numba
    best = tmax
    for b in range(boxes.shape[0]):
        lo = np.array([boxes[b, 0], boxes[b, 2], -50.0])
        hi = np.array([boxes[b, 1], boxes[b, 3], boxes[b, 4]])
        t0, t1 = 0.0, best
        for a in range(3):
            if abs(d[a]) < 1e-12:
                if o[a] < lo[a] or o[a] > hi[a]:
                    t0, t1 = 1.0, 0.0
            else:
                ta = (lo[a] - o[a]) / d[a]
                tb = (hi[a] - o[a]) / d[a]
                t0 = max(t0, min(ta, tb))
                t1 = min(t1, max(ta, tb))
        if t0 <= t1 and t0 > 0.0:
            best = t0
    for c in range(poles.shape[0]):
        ox = o[0] - poles[c, 0]
        oy = o[1] - poles[c, 1]
        a = d[0] * d[0] + d[1] * d[1]
        bq = 2.0 * (ox * d[0] + oy * d[1])
        cq = ox * ox + oy * oy - poles[c, 2] ** 2
        disc = bq * bq - 4.0 * a * cq
        if a > 1e-12 and disc >= 0.0:
            t = (-bq - math.sqrt(disc)) / (2.0 * a)
            if 0.0 < t < best and o[2] + t * d[2] <= poles[c, 3]:
                best = t
    return best


@njit(cache=True)
def _cast(origin, dirs, p, boxes, poles, tmax, out_t, out_label):  # pragma: no cover - numba
    for i in range(dirs.shape[0]):
        d = dirs[i]
        t_obs = _hit_obstacles(origin, d, boxes, poles, tmax)
        t = 0.3
        prev = t
        hit = -1.0
        while t < t_obs:
            q = origin + t * d
            if q[2] <= _terrain(q[0], q[1], p):
                lo, hi = prev, t
                for _ in range(30):
                    mid = 0.5 * (lo + hi)
                    m = origin + mid * d
                    if m[2] <= _terrain(m[0], m[1], p):
                        hi = mid
                    else:
                        lo = mid
                hit = hi
                break
            if d[2] > 0.0 and q[2] > 4.0:
                break
            prev = t
            t += 0.03 + 0.004 * t
        if hit > 0.0:
            out_t[i] = hit
            out_label[i] = 0
        elif t_obs < tmax:
            out_t[i] = t_obs
            out_label[i] = 1
        else:
            out_t[i] = np.nan
            out_label[i] = -1


def beam_directions(azimuth_step_deg: float = 0.2, beams: int = 16) -> tuple[F64, F64]:
    """Unit directions (M, 3) in the sensor frame and their elevation angles (M,)."""
    elev = np.radians(np.linspace(-15.0, 15.0, beams))
    az = np.radians(np.arange(0.0, 360.0, azimuth_step_deg))
    e, a = np.meshgrid(elev, az, indexing="ij")
    dirs = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)
    return dirs.reshape(-1, 3), e.reshape(-1)


def _rotation(roll: float, pitch: float, yaw: float) -> F64:
    cr, sr, cp, sp, cy, sy = (f(v) for v in (roll, pitch, yaw) for f in (math.cos, math.sin))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def lidar_cloud(
    scene: Scene,
    x: float = 0.0,
    y: float = 0.0,
    yaw: float = 0.0,
    height: float = 1.8,
    noise: float = 0.015,
    azimuth_step_deg: float = 0.2,
    seed: int = 0,
) -> tuple[NDArray[np.float32], NDArray[np.int8]]:
    """One sweep from a sensor ``height`` above the terrain at (x, y), tilted with the terrain:
    points (N, 3) in the sensor frame and labels (N,), no-return rays left out."""
    p = scene.params()
    tz = _terrain(x, y, p)
    # pitch and roll from the terrain gradient under the sensor (a 2 m footprint)
    gx = (_terrain(x + 1.0, y, p) - _terrain(x - 1.0, y, p)) / 2.0
    gy = (_terrain(x, y + 1.0, p) - _terrain(x, y - 1.0, p)) / 2.0
    cy, sy = math.cos(yaw), math.sin(yaw)
    pitch = -math.atan(gx * cy + gy * sy)
    roll = math.atan(-gx * sy + gy * cy)
    rot = _rotation(roll, pitch, yaw)
    origin = np.array([x, y, tz + height])
    dirs_s, _ = beam_directions(azimuth_step_deg)
    dirs_w = dirs_s @ rot.T
    t = np.empty(len(dirs_w))
    lab = np.empty(len(dirs_w), dtype=np.int8)
    _cast(origin, np.ascontiguousarray(dirs_w), p, scene.boxes, scene.poles, 100.0, t, lab)
    keep = lab >= 0
    rng = np.random.default_rng(seed)
    r = t[keep] + rng.normal(0.0, noise, keep.sum())
    pts = dirs_s[keep] * r[:, None]
    return pts.astype(np.float32), lab[keep]


def precision_recall(ground: NDArray[np.bool_], labels: NDArray[np.integer]) -> tuple[float, float]:
    """Precision and recall of ``ground`` against labels (0 = ground is the positive class)."""
    truth = labels == 0
    tp = float(np.sum(ground & truth))
    return tp / max(1.0, float(ground.sum())), tp / max(1.0, float(truth.sum()))
