"""Odometry constraints that contradict local SLAM are left out of the pose graph."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.pose_graph.graph_elements import Node
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions


def _graph(odometry_steps: list[float]) -> PoseGraph:
    g = PoseGraph(PoseGraphOptions())
    x = np.cumsum([0.0] + [0.1] * len(odometry_steps))  # local SLAM: 0.1 m forward a step
    odo = np.cumsum([0.0, *odometry_steps])
    for k in range(len(x)):
        pose = np.array([x[k], 0.0, 0.0])
        g.nodes.append(
            Node(float(k), pose, pose.copy(), np.zeros((0, 2)), np.array([odo[k], 0, 0]))
        )
    return g


def test_contradicting_odometry_step_is_gated() -> None:
    # The fourth step: odometry says forward while local SLAM backs up (fr079's sign error).
    steps = [0.1, 0.1, 0.1, -0.1, 0.1, 0.1]
    g = _graph(steps)
    problem, _ = g.problem()
    assert g.odometry_constraints_gated == 1
    kept = _graph([0.1] * 6)
    kept_problem, _ = kept.problem()
    assert kept.odometry_constraints_gated == 0
    # One edge fewer than with consistent odometry: only the contradicting one went.
    assert len(kept_problem.i) - len(problem.i) == 1


def test_small_odometry_drift_is_kept() -> None:
    g = _graph([0.105, 0.095, 0.11, 0.1])
    g.problem()
    assert g.odometry_constraints_gated == 0


def test_the_edge_across_a_gap_is_weak_and_carries_no_odometry_twin() -> None:
    g = _graph([0.1] * 4)
    g.nodes[3].gap_travel = 5.0
    problem, _ = g.problem()
    # local edges: 4; odometry edges: 4 without a gap, 3 with the one across it left out
    assert len(problem.i) == 4 + 3
    local = problem.sqrt_info[:4]
    assert local[2, 0, 0] < 1e-3 * local[0, 0, 0]  # 1σ of 0.1 m against 1e-5 m
    assert local[2, 2, 2] < 1e-3 * local[0, 2, 2]
