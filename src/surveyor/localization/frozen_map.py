"""Localization in a frozen SLAM map (seed 000, Cartographer's pure localization), without jumps.

Local SLAM runs as in mapping, in its own local frame, so consecutive poses stay as smooth as
local SLAM makes them. Each scan that local SLAM inserts (a node) is also matched against the
frozen submaps of the saved map near its estimated pose — branch and bound in a window, then
least squares, as loop closures are found — and each match is a constraint: where the node sits
in the map. A Kalman filter on the map ← local correction
(:mod:`surveyor.localization.correction_filter`) fuses them: local SLAM's drift widens it, each
match that passes its chi-squared gate narrows it, and a match that local SLAM's drift cannot
explain (the same corridor a metre further along) is rejected. The correction the output uses
moves toward the filter's by at most a step per scan: when local SLAM drifts or a match
corrects it, the trajectory bends, it does not jump (Cartographer's pure localization jumps on
each optimization: cartographer#1624, #1664).

Without an initial pose (global localization) the first nodes are searched over every frozen
submap, at any heading; the first match above ``global_min_score`` sets the correction, and the
scans before it get their poses from it too.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.localization.correction_filter import CorrectionFilter, CorrectionFilterOptions
from surveyor.localization.match_information import match_covariance, match_information
from surveyor.mapping.local_slam_stream import LocalSlamStream, MapInputs, ScanProgress
from surveyor.mapping.local_trajectory_builder import LocalResult
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_state import FrozenSubmap, MapState
from surveyor.mapping.pose_graph.constraint_builder import (
    ConstraintBuilder,
    ConstraintBuilderOptions,
)


class FrozenMapOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    # Half-widths of the search around a node's estimated pose in a frozen submap (m, rad).
    linear_search_window: float = Field(1.0, gt=0.0)
    angular_search_window: float = Field(math.radians(20.0), gt=0.0, le=math.pi)
    # A windowed match is a constraint when it scores at least this (mean probability).
    min_score: float = Field(0.55, ge=0.0, le=1.0)
    # Global localization: a whole-submap match must score at least this.
    global_min_score: float = Field(0.6, ge=0.0, le=1.0)
    # Frozen submaps matched per node, nearest first, within max_distance (m) of the node.
    submaps_per_node: int = Field(2, ge=1)
    max_distance: float = Field(15.0, gt=0.0)
    # The Kalman filter on the map ← local correction that fuses the matches.
    correction_filter: CorrectionFilterOptions = Field(default_factory=CorrectionFilterOptions)
    # Per scan, the output pose moves toward the filter's pose by at most this much beyond
    # the local SLAM motion (m, rad): the output bends, it does not jump.
    max_step_translation: float = Field(0.02, gt=0.0)
    max_step_rotation: float = Field(math.radians(0.5), gt=0.0)


class FrozenMapLocalizer(LocalSlamStream):
    def __init__(
        self,
        config: MapConfig,
        inputs: MapInputs,
        state: MapState,
        options: FrozenMapOptions | None = None,
        initial_pose: F64 | None = None,
        progress: ScanProgress | None = None,
    ) -> None:
        super().__init__(config, inputs, progress)
        self.options = o = options or FrozenMapOptions()
        self.frozen: list[FrozenSubmap] = state.submaps
        cb = config.pose_graph.constraint_builder
        fc = cb.fast_correlative.model_copy(update={"global_min_score": o.global_min_score})
        self.matcher = ConstraintBuilder(
            ConstraintBuilderOptions(
                min_score=o.min_score, fast_correlative=fc, least_squares=cb.least_squares
            )
        )
        # Each frozen submap's grid coordinates (its local SLAM frame) in the map frame.
        self._grid_to_map = [
            se2.compose(s.global_pose, se2.inverse(s.local_pose)) for s in self.frozen
        ]
        self._centres = np.array([_grid_centre(s) for s in self.frozen]).reshape(-1, 2)
        self.correction: F64 | None = (
            None if initial_pose is None else np.asarray(initial_pose, float)
        )
        self.target: F64 | None = None if self.correction is None else self.correction.copy()
        self.filter: CorrectionFilter | None = None
        self.scan_corrections: list[F64 | None] = []  # per scan, None before the first fix
        self.constraints = 0
        self.searches = 0
        self.fixed_at: float | None = None  # stamp of the global search's fix (--global only)
        # The filter's covariance of the robot's map pose (x, y, yaw), per scan: the covariance
        # a localization pose is published with (None before the first fix).
        self.spread: F64 | None = None
        self.scan_spreads: list[F64 | None] = []

    def on_local_result(self, res: LocalResult) -> None:
        if res.inserted_into and len(res.matched_points):
            if self.correction is None:
                self._global_search(res)
            else:
                self._constrain(res)
        if self.correction is not None and self.target is not None:
            self.correction = step_toward(
                self.correction,
                self.target,
                res.local_pose,
                self.options.max_step_translation,
                self.options.max_step_rotation,
            )
        self.scan_corrections.append(None if self.correction is None else self.correction.copy())
        self.scan_spreads.append(self.spread)

    def _constrain(self, res: LocalResult) -> None:
        assert self.correction is not None and self.target is not None
        o = self.options
        if self.filter is None:
            fo = o.correction_filter
            self.filter = CorrectionFilter(
                fo,
                self.target,
                res.local_pose,
                fo.initial_sigma_translation,
                fo.initial_sigma_rotation,
            )
        f = self.filter
        f.predict(res.local_pose)
        guess = se2.compose(f.x, res.local_pose)
        near = np.argsort(np.hypot(*(self._centres - guess[:2]).T))[: o.submaps_per_node]
        for k in near:
            if np.hypot(*(self._centres[k] - guess[:2])) > o.max_distance:
                continue
            found = self._match_frozen(int(k), res.matched_points, guess)
            if found is not None:
                self.constraints += 1
                f.update(res.local_pose, found[0], found[2])
        self.target = f.x.copy()
        self.spread = f.published_covariance(res.local_pose)

    def _match_frozen(
        self, k: int, points: F64, guess: F64 | None
    ) -> tuple[F64, float, F64] | None:
        """The node's map pose, the match score and the pose's covariance (map frame) against
        frozen submap ``k`` (None: no match); without a guess, anywhere on the submap at any
        heading."""
        s = self.frozen[k]
        self.searches += 1
        if guess is None:
            m = self.matcher.match(k, s, points, np.zeros(3), full=True)
        else:
            to_grid = se2.inverse(self._grid_to_map[k])
            relative_guess = se2.between(s.local_pose, se2.compose(to_grid, guess))
            o = self.options
            window = (o.linear_search_window, o.angular_search_window)
            m = self.matcher.match(k, s, points, relative_guess, window=window)
        if m is None:
            return None
        in_grid = se2.compose(s.local_pose, m.relative)
        fo = self.options.correction_filter
        cov = match_covariance(
            match_information(s.grid, points, in_grid),
            float(self._grid_to_map[k][2]),
            fo.match_sigma_translation,
            fo.match_sigma_rotation,
            fo.match_max_sigma_translation,
        )
        return se2.compose(s.global_pose, m.relative), m.score, cov

    def _global_search(self, res: LocalResult) -> None:
        best: tuple[float, F64] | None = None
        for k in range(len(self.frozen)):
            found = self._match_frozen(k, res.matched_points, None)
            if found is not None and (best is None or found[1] > best[0]):
                best = (found[1], found[0])
        if best is None:
            return
        self.correction = se2.compose(best[1], se2.inverse(res.local_pose))
        self.target = self.correction.copy()
        fo = self.options.correction_filter
        self.filter = CorrectionFilter(
            fo,
            self.correction,
            res.local_pose,
            2.0 * fo.match_sigma_translation,
            2.0 * fo.match_sigma_rotation,
        )
        self.spread = self.filter.published_covariance(res.local_pose)
        self.constraints += 1
        self.fixed_at = res.stamp

    def poses(self) -> tuple[F64, F64]:
        """Every scan's map pose, and a mask of the scans localized (all after a fix: the scans
        before the first fix take its correction)."""
        local = np.asarray(self.scan_local).reshape(-1, 3)
        first = next((c for c in self.scan_corrections if c is not None), None)
        if first is None:
            return np.full_like(local, np.nan), np.zeros(len(local), bool)
        corr = np.array([first if c is None else c for c in self.scan_corrections])
        return se2.compose(corr, local), np.ones(len(local), bool)

    def stats(self) -> dict[str, object]:
        out = self.input_stats()
        out.update(
            {
                "frozen_submaps": len(self.frozen),
                "frozen_searches": self.searches,
                "frozen_constraints": self.constraints,
                "constraints_accepted": 0 if self.filter is None else self.filter.accepted,
                "constraints_rejected": 0 if self.filter is None else self.filter.rejected,
                "filter_resets": 0 if self.filter is None else self.filter.resets,
                "fixed_at": self.fixed_at,
            }
        )
        return out


def step_toward(current: F64, target: F64, local: F64, max_t: float, max_r: float) -> F64:
    """The map ← local correction moved from ``current`` toward ``target`` so that the robot's
    output pose (the correction applied to its ``local`` pose) moves by at most ``max_t`` and
    turns by at most ``max_r``. Stepping the correction's own parameters would pivot about the
    local frame's origin: 0.5° of it moves a robot 30 m from that origin by 0.26 m."""
    now, goal = se2.compose(current, local), se2.compose(target, local)
    d = goal[:2] - now[:2]
    n = float(np.hypot(d[0], d[1]))
    xy = now[:2] + (d if n <= max_t else d * (max_t / n))
    dr = math.remainder(float(goal[2] - now[2]), 2 * math.pi)
    th = math.remainder(now[2] + max(-max_r, min(max_r, dr)), 2 * math.pi)
    return se2.compose(np.array([xy[0], xy[1], th]), se2.inverse(local))


def _grid_centre(s: FrozenSubmap) -> F64:
    """The centre of the submap's observed cells, in the map frame."""
    g = s.grid
    h, w = g.values.shape
    centre_grid = g.origin + 0.5 * g.resolution * np.array([w, h])
    to_map = se2.compose(s.global_pose, se2.inverse(s.local_pose))
    return se2.transform_points(to_map, centre_grid[None, :])[0]
