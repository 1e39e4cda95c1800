"""Options of the 2D pose graph (:mod:`surveyor.mapping.pose_graph.pose_graph_2d`): loop-closure
candidates and their verification, constraint weights, gaps in the log, and solving."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.mapping.pose_graph.constraint_builder import ConstraintBuilderOptions
from surveyor.mapping.pose_graph.search_distance import SearchWindowOptions
from surveyor.mapping.pose_graph.spa_solver import SolverOptions
from surveyor.sensors.point_filters import AdaptiveVoxelFilterOptions


class PoseGraphOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    optimize_every_n_nodes: int = 90
    # A periodic solve covers the whole graph, so at a fixed interval its cost per node grows
    # with the graph (hours of driving: it dominates). The interval grows with the graph instead,
    # to at least this fraction of its nodes, which keeps the amortised cost per node flat (ours;
    # Cartographer solves at a fixed interval). 0 = always every optimize_every_n_nodes.
    optimize_every_fraction: float = Field(0.05, ge=0.0, lt=1.0)
    # Even so one solve of a huge graph costs more than in proportion to its size (the sparse
    # factorization fills in with its loop closures). Past this many nodes a periodic solve moves
    # only the recent part (the last two solve intervals' nodes and their submaps), held by its
    # constraints to the fixed rest, as localization in the map made so far; the final solve
    # still covers the whole graph. 0 = every periodic solve covers the whole graph.
    local_solve_above_nodes: int = Field(20000, ge=0)
    # Candidate selection (ours; Cartographer tries every submap in range through its sampler,
    # which in a building-sized map is most submaps for every node): the nearest few submaps
    # per new node, and an evenly spread subset of old nodes per newly finished submap.
    max_submaps_per_node: int = 3
    max_old_nodes_per_submap: int = 60
    # Loop-closure verification: matches are kept only when this many candidates against the
    # same submap agree on the correction (1 = accept every match above min_score), unless the
    # score alone is at least loop_closure_sure_score.
    loop_closure_min_agreeing: int = 3
    loop_closure_agreement_translation: float = 0.3
    loop_closure_agreement_rotation: float = float(np.radians(3.0))
    loop_closure_sure_score: float = 0.8
    constraint_builder: ConstraintBuilderOptions = Field(default_factory=ConstraintBuilderOptions)
    # Search windows sized by how far node and submap are apart in the graph (ours).
    search_window: SearchWindowOptions = Field(default_factory=SearchWindowOptions)
    matcher_translation_weight: float = 5e2
    matcher_rotation_weight: float = 1.6e3
    local_slam_pose_translation_weight: float = 1e5
    local_slam_pose_rotation_weight: float = 1e5
    odometry_translation_weight: float = 1e5
    # Wheel-odometry heading is the weaker half (wheel slip, reversing): weighted 1e3, well
    # below Cartographer's 1e5, so local SLAM's heading wins where the two disagree.
    odometry_rotation_weight: float = 1e3
    # An odometry constraint whose motion disagrees with local SLAM's by more than this is left
    # out: at 1e5 weight one wrong odometry step (slip, a sign error when reversing) bends the
    # whole map, while small consistent drift still passes and is what odometry is good for.
    odometry_gate_translation: float = 0.1
    odometry_gate_rotation: float = float(np.radians(5.0))
    # Across a gap in the log (local_slam.gap_seconds) the edge between the nodes on its two
    # sides is the prediction alone: 1σ of this many m and rad per metre predicted.
    gap_translation_noise: float = Field(0.1, gt=0.0)
    # The heading's 1σ per metre: odometry's heading drift as the online calibration measured
    # it (the drift it corrects varies as much), at least gap_min_rotation_noise; this when
    # the drift was not measured.
    gap_rotation_noise: float = Field(0.02, gt=0.0)
    gap_min_rotation_noise: float = Field(0.005, gt=0.0)
    # Nodes after a gap searched against the finished submaps in a radius and window widened
    # by three times the gap's error (pose_graph.gap_search), every one (no sampling).
    gap_search_nodes: int = Field(30, ge=0)
    huber_scale: float = 1e1
    loop_closure_filter: AdaptiveVoxelFilterOptions = Field(
        default_factory=lambda: AdaptiveVoxelFilterOptions(
            max_length=0.9, min_num_points=100, max_range=50.0
        )
    )
    # Periodic solves start from the previous optimum and are followed by more of them, so a few
    # LM steps suffice (``final_solver`` gets many more).
    solver: SolverOptions = Field(default_factory=lambda: SolverOptions(max_iterations=4))
    final_solver: SolverOptions = Field(default_factory=lambda: SolverOptions(max_iterations=200))
    # Periodic solves run in a worker thread while mapping goes on (the solver's numba kernels
    # and SuperLU release the GIL). The result is applied once this many more nodes have been
    # added, waiting for the solve if needed: at a fixed node count, never whenever the thread
    # happens to finish, so runs stay reproducible. 0 = apply at once (same as foreground).
    # Off by default: it can only pay with a core to spare, and has not on the shared 2-core
    # benchmark machine (the worker waits for CPU, then mapping waits for the worker).
    background_optimization: bool = False
    background_apply_after_nodes: int = Field(30, ge=0)
