"""A Hector-SLAM-style mapper (Kohlbrecher et al. 2011), the comparison baseline for graph SLAM.

Every scan is matched against the multi-resolution map (:mod:`surveyor.mapping.hector_grid`) by
Gauss-Newton on the sum of ``(1 - M(S_i(ξ)))²``, where ``S_i(ξ)`` is the i-th return moved by the
pose ξ and M the interpolated occupancy: from the coarsest level to the finest, each level
starting from the previous level's result. The first guess is the previous scan's pose, as in
Hector (which uses no odometry); ``use_odometry_guess`` moves it by the odometry's motion since
that scan instead (off by default). The scan is inserted into every level only when the pose
moved more than ``map_update_distance`` or turned more than ``map_update_angle`` since the last
insertion (Hector's ``map_update_distance_thresh`` / ``map_update_angle_thresh``; the first scan
always). No loop closure: errors accumulate. Arrays in, poses and grid out; no I/O.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.hector_grid import GridPyramid, interpolate_point, log_odds


class HectorOptions(BaseModel):
    """Defaults are Hector's ROS node's (``hector_mapping``) except the cell size."""

    model_config = ConfigDict(extra="forbid")

    # Cell size of the finest level (m); Hector's map_resolution.
    resolution: float = Field(0.05, gt=0.0)
    # Pyramid levels, each with cells twice the size of the level below (map_multi_res_levels).
    levels: int = Field(3, ge=1, le=6)
    # Probability update of a cell a beam crosses (update_factor_free).
    update_free: float = Field(0.4, gt=0.0, lt=0.5)
    # Probability update of a beam's end cell (update_factor_occupied).
    update_occupied: float = Field(0.9, gt=0.5, lt=1.0)
    # The scan is inserted after the pose moved this far since the last insertion (m).
    map_update_distance: float = Field(0.4, ge=0.0)
    # ... or turned this much (rad).
    map_update_angle: float = Field(0.9, ge=0.0)
    # Gauss-Newton steps on each coarser level (Hector: one plus 3).
    coarse_iterations: int = Field(4, ge=1)
    # Gauss-Newton steps on the finest level (Hector: one plus 5).
    fine_iterations: int = Field(6, ge=1)
    # A step turns at most this much (rad), as Hector clamps it.
    max_angle_step: float = Field(0.2, gt=0.0)
    # Returns nearer than this to the scanner are ignored (laser_min_dist, m).
    min_range: float = Field(0.4, ge=0.0)
    # Returns farther than this are ignored (laser_max_dist, m).
    max_range: float = Field(30.0, gt=0.0)
    # Start each match from the previous pose moved by the odometry's motion since (original
    # Hector uses no odometry: off).
    use_odometry_guess: bool = False
    # Side of the first grid (m); the levels grow as the map does.
    initial_size: float = Field(40.0, gt=0.0)


def moved_enough(last: F64 | None, pose: F64, distance: float, angle: float) -> bool:
    """True when ``pose`` is farther than ``distance`` or turned more than ``angle`` from
    ``last`` (always when there is no ``last``)."""
    if last is None:
        return True
    d = float(np.hypot(pose[0] - last[0], pose[1] - last[1]))
    a = abs(float(se2.wrap_angle(pose[2] - last[2])))
    return d > distance or a > angle


class HectorSlam:
    """Feed scans in time order with :meth:`add_scan`; ``poses`` is every scan's pose (the
    tracking frame in the map frame), ``grid.levels[0]`` the map."""

    def __init__(self, options: HectorOptions | None = None, initial_pose: F64 | None = None):
        self.options = options or HectorOptions()
        o = self.options
        self.pose = np.zeros(3) if initial_pose is None else np.asarray(initial_pose, float).copy()
        self.grid = GridPyramid(o.resolution, o.levels, self.pose[:2], o.initial_size)
        self.free = log_odds(o.update_free)
        self.occupied = log_odds(o.update_occupied)
        self.poses: list[F64] = []
        self.inserted: list[bool] = []  # per scan: inserted into the map
        self.last_update: F64 | None = None
        self._last_odometry: F64 | None = None
        self.match_seconds = 0.0

    def add_scan(self, hits: F64, origin: F64, odometry: F64 | None = None) -> F64:
        """One scan: returns ``(N, 2)`` and the scanner's position ``(2,)``, both in the tracking
        frame; ``odometry`` the odometry pose at the scan (used only with
        ``use_odometry_guess``). Returns the scan's pose."""
        o = self.options
        pts = _in_range(np.asarray(hits, dtype=np.float64)[:, :2], origin, o.min_range, o.max_range)
        guess = self.pose
        if o.use_odometry_guess and odometry is not None:
            if self._last_odometry is not None:
                guess = se2.compose(self.pose, se2.between(self._last_odometry, odometry))
            self._last_odometry = np.asarray(odometry, dtype=np.float64).copy()
        if self.poses and len(pts) >= 3:
            pose = self.match(pts, guess)
        else:
            pose = np.asarray(guess, dtype=np.float64).copy()
        insert = len(pts) > 0 and moved_enough(
            self.last_update, pose, o.map_update_distance, o.map_update_angle
        )
        if insert:
            world = se2.transform_points(pose, pts)
            sensor = se2.transform_points(pose, np.asarray(origin, float)[None, :2])[0]
            self.grid.insert(world, sensor, self.free, self.occupied)
            self.last_update = pose.copy()
        self.pose = pose
        self.poses.append(pose.copy())
        self.inserted.append(insert)
        return pose

    def match(self, points: F64, guess: F64) -> F64:
        """Coarse-to-fine Gauss-Newton of ``points`` (tracking frame) against the map."""
        o = self.options
        pose = np.asarray(guess, dtype=np.float64).copy()
        pts = np.ascontiguousarray(points)
        for k in range(len(self.grid.levels) - 1, -1, -1):
            g = self.grid.levels[k]
            iterations = o.fine_iterations if k == 0 else o.coarse_iterations
            pose = gauss_newton(
                g.values, g.origin[0], g.origin[1], g.resolution, pts, pose,
                iterations, o.max_angle_step,
            )  # fmt: skip
        pose[2] = float(se2.wrap_angle(pose[2]))
        return pose

    def stats(self) -> dict[str, object]:
        return {
            "scans": len(self.poses),
            "scans_inserted": int(sum(self.inserted)),
            "levels": [
                {"resolution": g.resolution, "cells": [int(s) for s in g.shape]}
                for g in self.grid.levels
            ],
            "odometry_guess": self.options.use_odometry_guess,
        }


def _in_range(points: F64, origin: F64, lo: float, hi: float) -> F64:
    r = np.hypot(points[:, 0] - origin[0], points[:, 1] - origin[1])
    ok = np.isfinite(r) & (r >= lo) & (r <= hi)
    return np.ascontiguousarray(points[ok])


@njit(cache=True)
def normal_equations(values, ox, oy, res, points, pose):  # pragma: no cover - numba
    """H = Σ JᵀJ and b = Σ Jᵀ(1 − M) over the points moved by ``pose`` (world units)."""
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    h = np.zeros((3, 3))
    b = np.zeros(3)
    inv = 1.0 / res
    for k in range(points.shape[0]):
        px = points[k, 0]
        py = points[k, 1]
        wx = c * px - s * py + pose[0]
        wy = s * px + c * py + pose[1]
        m, du, dv = interpolate_point(values, (wx - ox) * inv, (wy - oy) * inv)
        gx = du * inv
        gy = dv * inv
        r = 1.0 - m
        j0 = gx
        j1 = gy
        j2 = gx * (-s * px - c * py) + gy * (c * px - s * py)
        b[0] += j0 * r
        b[1] += j1 * r
        b[2] += j2 * r
        h[0, 0] += j0 * j0
        h[0, 1] += j0 * j1
        h[0, 2] += j0 * j2
        h[1, 1] += j1 * j1
        h[1, 2] += j1 * j2
        h[2, 2] += j2 * j2
    h[1, 0] = h[0, 1]
    h[2, 0] = h[0, 2]
    h[2, 1] = h[1, 2]
    return h, b


@njit(cache=True)
def gauss_newton(values, ox, oy, res, points, pose, iterations, max_angle):  # pragma: no cover
    """``iterations`` Gauss-Newton steps from ``pose``; a step whose normal equations are
    degenerate (no gradient under the points) stops the level, as Hector skips it."""
    p = pose.copy()
    for _ in range(iterations):
        h, b = normal_equations(values, ox, oy, res, points, p)
        if h[0, 0] == 0.0 or h[1, 1] == 0.0 or abs(np.linalg.det(h)) < 1e-12:
            break
        step = np.linalg.solve(h, b)
        if step[2] > max_angle:
            step[2] = max_angle
        elif step[2] < -max_angle:
            step[2] = -max_angle
        p[0] += step[0]
        p[1] += step[1]
        p[2] += step[2]
    return p
