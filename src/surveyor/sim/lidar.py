"""Simulated 2D LiDAR: exact ray casting against wall segments, then the sensor's errors."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from surveyor.core import se2
from surveyor.core.arrays import F32, F64
from surveyor.sim.config import LidarConfig
from surveyor.sim.robots import Motion


@njit(cache=True)
def ray_segment_distance(
    ox: float, oy: float, dx: float, dy: float, x1: float, y1: float, x2: float, y2: float
) -> float:
    """Distance along the ray ``o + t·d`` (``|d| = 1``) to the segment, ``inf`` if missed.

    Rays parallel to a segment never hit it: a wall seen exactly edge-on has no surface.
    """
    ex = x2 - x1
    ey = y2 - y1
    den = dx * ey - dy * ex
    if abs(den) < 1e-12:
        return np.inf
    qx = x1 - ox
    qy = y1 - oy
    t = (qx * ey - qy * ex) / den
    u = (qx * dy - qy * dx) / den
    if t >= 0.0 and 0.0 <= u <= 1.0:
        return t
    return np.inf


@njit(cache=True)
def cast_rays(ox: F64, oy: F64, angles: F64, segments: F64, max_range: float) -> F64:
    """Nearest hit per ray; ``inf`` where nothing is within ``max_range``.

    Brute force over segments: the built-in worlds have ~100 of them, so a spatial index would
    cost more than it saves.
    """
    n = len(angles)
    m = len(segments)
    out = np.empty(n)
    for i in range(n):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        best = np.inf
        for j in range(m):
            t = ray_segment_distance(
                ox[i], oy[i], dx, dy, segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3]
            )
            if t < best:
                best = t
        out[i] = best if best <= max_range else np.inf
    return out


def beam_angles(cfg: LidarConfig) -> tuple[float, float]:
    """``(angle_min, angle_increment)``; a full circle does not repeat its first beam."""
    full = cfg.fov >= 2 * math.pi - 1e-9
    inc = cfg.fov / cfg.beams if full else cfg.fov / (cfg.beams - 1)
    return -cfg.fov / 2, inc


def scan_ranges(
    motion: Motion,
    segments: F64,
    cfg: LidarConfig,
    times: F64,
    rng: np.random.Generator,
) -> F32:
    """Ranges ``(len(times), beams)`` as the sensor reports them, scans starting at ``times``."""
    n_scans = len(times)
    b = cfg.beams
    angle_min, inc = beam_angles(cfg)
    rel = angle_min + inc * np.arange(b)
    if cfg.motion_distortion:
        beam_t = times[:, None] + (np.arange(b) / (b * cfg.rate))[None, :]
        base = motion.pose_at(beam_t.reshape(-1))
    else:
        base = np.repeat(motion.pose_at(times), b, axis=0)
    laser = se2.compose(base, np.asarray(cfg.offset, dtype=np.float64))
    angles = laser[:, 2] + np.tile(rel, n_scans)
    true = cast_rays(
        np.ascontiguousarray(laser[:, 0]),
        np.ascontiguousarray(laser[:, 1]),
        np.ascontiguousarray(angles),
        segments,
        cfg.max_range,
    ).reshape(n_scans, b)
    # draw every random number whatever the options, so options do not reshuffle the noise
    noise = rng.standard_normal((n_scans, b)) * cfg.range_noise
    dropped = rng.random((n_scans, b)) < cfg.dropout_prob
    hit = np.isfinite(true)
    r = np.where(hit, np.maximum(true + noise, 0.0), 0.0)
    no_return = {"inf": np.inf, "nan": np.nan, "max_range": cfg.max_range}[cfg.no_return_value]
    r = np.where(hit, r, no_return)
    drop_value = np.nan if cfg.dropout_value == "nan" else cfg.max_range
    r = np.where(dropped, drop_value, r)
    return r.astype(np.float32)
