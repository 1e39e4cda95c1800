"""Final trajectory refinement: every scan matched against the whole optimized map, smoothed.

After the final optimization, the pose graph's submaps are rigid: a submap bent by local SLAM
drift cannot line up all its nodes with a later pass through the same place (its
node-in-own-submap constraints stay off by centimetres). This step lets every scan move on its
own:

1. render one hits-only grid of the whole map from the nodes' poses;
2. match every scan (nodes and the scans between them) against it, and take the curvature of
   each match's cost (``match_batch``): strong across a corridor, weak along it;
3. solve for all scan poses at once: the map matches, weighted by that curvature, against
   the scans' original relative motion (a chain of constant weight), so high-frequency jitter of
   the matches does not enter short relations while offsets between passes are corrected;
4. repeat from 1 with the refined node poses.

The grid is hits-only on purpose: a free-space map of the whole log erodes the near face of
walls seen along many rays, and re-matching against it drags every scan toward what it faces
(forward, on average, which also pulls revisits apart; figures in benchmarks/RESULTS.md).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.map_render import render_grid
from surveyor.mapping.pose_graph.spa_solver import SolverOptions, SpaProblem, solve
from surveyor.mapping.range_insertion import RangeDataInserterOptions
from surveyor.mapping.scan_matching.batch_matching import match_batch
from surveyor.mapping.scan_matching.least_squares import LeastSquaresOptions
from surveyor.sensors.scan_points import RangeData


class RefinementOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    enabled: bool = True
    iterations: int = Field(3, ge=1)
    resolution: float = Field(0.05, gt=0.0)
    hit_probability: float = Field(0.55, gt=0.5, lt=1.0)
    # The matcher: a strong occupied-space term and a light pull toward the start, so that the
    # match says where the map puts the scan and its information says how sure that is.
    occupied_space_weight: float = Field(20.0, gt=0.0)
    translation_weight: float = Field(1.0, ge=0.0)
    rotation_weight: float = Field(1.0, ge=0.0)
    max_iterations: int = Field(20, ge=1)
    # Square-root weights of the consecutive-scan motion (m⁻¹, rad⁻¹). Strong enough that
    # the matches' high-frequency jitter does not reach short relations, weak enough that
    # offsets between passes are still corrected. A weaker chain follows noisy local SLAM
    # (delivery-time stamps) more closely, a stronger one keeps clean local SLAM smooth; no
    # data property found predicts which a log wants, so one value serves all logs
    # (benchmarks/RESULTS.md compares the settings).
    chain_translation_weight: float = Field(300.0, gt=0.0)
    chain_rotation_weight: float = Field(300.0, gt=0.0)
    # Scans with fewer returns get no map term (they follow their neighbours).
    min_points: int = Field(10, ge=3)
    solver: SolverOptions = Field(default_factory=lambda: SolverOptions(max_iterations=50))


@dataclass
class RefinementResult:
    poses: F64  # (N, 3) refined tracking-frame poses, one per scan
    seconds: float
    shift_per_iteration: list[float] = field(default_factory=list)  # mean |Δt| (m) each round

    @property
    def mean_correction(self) -> float:
        return self.shift_per_iteration[0] if self.shift_per_iteration else 0.0


def _sqrt_information(info: F64, counts: NDArray[np.int64], min_points: int) -> F64:
    """Upper Cholesky factors Lᵀ (LᵀL = information) per scan; zero where there is no match."""
    n = len(info)
    # A tiny ridge keeps degenerate matches (a featureless wall) factorizable; along the
    # degenerate direction the chain then decides.
    ridge = 1e-9 * np.maximum(np.trace(info, axis1=1, axis2=2), 1.0)
    reg = info + ridge[:, None, None] * np.eye(3)[None]
    out = np.zeros((n, 3, 3))
    ok = counts >= min_points
    if ok.any():
        out[ok] = np.transpose(np.linalg.cholesky(reg[ok]), (0, 2, 1))
    return out


def refine_trajectory(
    poses: F64,
    scan_points: Sequence[F64],
    node_rows: NDArray[np.intp],
    node_scans: Sequence[RangeData],
    options: RefinementOptions,
) -> RefinementResult:
    """Refined poses for every scan (``poses``/``scan_points`` in time order, tracking frame).

    ``node_rows`` are the rows of ``poses`` that are pose-graph nodes, whose ``node_scans`` make
    the map.
    """
    t0 = time.perf_counter()
    cur = np.array(poses, dtype=np.float64).reshape(-1, 3)
    n = len(cur)
    if n < 2 or len(node_rows) == 0:
        return RefinementResult(cur, time.perf_counter() - t0)
    counts = np.array([len(p) for p in scan_points], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    pts = (
        np.vstack([np.asarray(p, dtype=np.float64)[:, :2] for p in scan_points])
        if offsets[-1]
        else np.zeros((0, 2))
    )
    inserter = RangeDataInserterOptions(
        hit_probability=options.hit_probability, insert_free_space=False
    )
    matcher = LeastSquaresOptions(
        occupied_space_weight=options.occupied_space_weight,
        translation_weight=options.translation_weight,
        rotation_weight=options.rotation_weight,
        max_iterations=options.max_iterations,
    )
    # The chain keeps the motion the scans had before refinement, in every round.
    chain = se2.between(cur[:-1], cur[1:])
    chain_sqrt = SpaProblem.diagonal_sqrt_info(
        np.full(n - 1, options.chain_translation_weight),
        np.full(n - 1, options.chain_rotation_weight),
    )
    anchor = np.zeros(n, dtype=np.int64)  # pose 0 of the problem: the map frame, held fixed
    ei = np.concatenate([anchor, np.arange(1, n, dtype=np.int64)])
    ej = np.concatenate([np.arange(1, n + 1, dtype=np.int64), np.arange(2, n + 1, dtype=np.int64)])
    fixed = np.zeros(n + 1, dtype=bool)
    fixed[0] = True
    result = RefinementResult(cur, 0.0)
    for _ in range(options.iterations):
        grid = render_grid(cur[node_rows], node_scans, options.resolution, inserter)
        m = match_batch(grid, pts, offsets, cur, matcher)
        sqrt_info = _sqrt_information(m.information, counts, options.min_points)
        problem = SpaProblem(
            np.vstack([np.zeros((1, 3)), cur]),
            ei,
            ej,
            np.vstack([m.poses, chain]),
            np.concatenate([sqrt_info, chain_sqrt]),
            np.zeros(2 * n - 1),
            fixed,
        )
        solve(problem, options.solver)
        new = problem.poses[1:].copy()
        result.shift_per_iteration.append(float(np.hypot(*(new[:, :2] - cur[:, :2]).T).mean()))
        cur = new
    result.poses = cur
    result.seconds = time.perf_counter() - t0
    return result
