"""A world's waypoint route as an open polyline with arc lengths, unrolled over laps."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from surveyor.core.arrays import F64
from surveyor.sim.worlds import World


@dataclass(slots=True)
class Path:
    points: F64  # (N, 2)
    s: F64  # (N,) cumulative arc length, s[0] = 0

    @property
    def length(self) -> float:
        return float(self.s[-1])


def polyline(points: F64) -> Path:
    pts = np.asarray(points, dtype=np.float64)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = np.ascontiguousarray(pts[keep])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return Path(pts, s)


def cut(path: Path, length: float) -> Path:
    """The first ``length`` metres of ``path`` (all of it when shorter)."""
    if length >= path.length:
        return path
    i = int(np.searchsorted(path.s, length, side="right"))
    a = (length - path.s[i - 1]) / (path.s[i] - path.s[i - 1])
    end = path.points[i - 1] + a * (path.points[i] - path.points[i - 1])
    return polyline(np.vstack([path.points[:i], end]))


def route_path(world: World, length: float | None = None) -> Path:
    """The route driven for ``length`` metres (default: ``world.laps`` laps).

    Closed routes wrap around as often as needed; open routes end at their last waypoint.
    """
    lap = world.route_length()
    if length is None:
        length = world.laps * lap if world.closed else lap
    if not world.closed:
        return cut(polyline(world.route), length)
    laps = max(1, math.ceil(length / lap) + 1)
    pts = np.vstack([world.route] * laps + [world.route[:1]])
    return cut(polyline(pts), length)
