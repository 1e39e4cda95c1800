"""Simulated GPS fixes: the antenna position in the map frame, rotated into ENU and turned into
latitude/longitude/altitude around a configurable origin, with noise and outages."""

from __future__ import annotations

import numpy as np
import pymap3d
from numpy.typing import NDArray

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.sim.config import GpsConfig
from surveyor.sim.robots import Motion


def map_to_enu(xy: F64, heading: float) -> F64:
    """ENU east/north of map points; ``heading`` is the map x axis' angle from east (CCW)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])


def gps_fixes(
    motion: Motion, cfg: GpsConfig, times: F64, rng: np.random.Generator
) -> tuple[F64, F64, NDArray[np.bool_]]:
    """``(lla (N, 3), covariance (3, 3), available (N,))`` at true ``times``."""
    n = len(times)
    ant = se2.compose(motion.pose_at(times), np.array([cfg.offset[0], cfg.offset[1], 0.0]))
    en = map_to_enu(ant[:, :2], cfg.heading)
    noise = rng.standard_normal((n, 3))
    e = en[:, 0] + cfg.horizontal_noise * noise[:, 0]
    nn = en[:, 1] + cfg.horizontal_noise * noise[:, 1]
    u = cfg.offset[2] + cfg.vertical_noise * noise[:, 2]
    lat0, lon0, h0 = cfg.origin
    lat, lon, alt = pymap3d.enu2geodetic(e, nn, u, lat0, lon0, h0)
    lla = np.column_stack([lat, lon, alt]).astype(np.float64)
    available = np.ones(n, dtype=bool)
    for a, b in cfg.outages:
        available &= ~((times >= a) & (times <= b))
    h2 = cfg.horizontal_noise**2
    cov = np.diag([h2, h2, cfg.vertical_noise**2])
    return lla, cov, available
