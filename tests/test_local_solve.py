"""Periodic solves of a huge graph move only its recent part: the problem holds everything
older fixed, and the final solve still frees every node."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.pose_graph.graph_elements import Constraint, Node, SubmapEntry
from surveyor.mapping.pose_graph.pose_graph_options import PoseGraphOptions
from surveyor.mapping.pose_graph.problem_builder import build_problem


class _Submap:
    finished = True


def _graph(n_nodes: int, per_submap: int) -> tuple[list, list, list]:
    nodes = [
        Node(0.1 * k, np.array([k, 0.0, 0.0]), np.array([k, 0.0, 0.0]), np.zeros((0, 2)), None)
        for k in range(n_nodes)
    ]
    submaps, constraints = [], []
    for s in range(0, n_nodes, per_submap):
        e = SubmapEntry(_Submap(), np.array([float(s), 0.0, 0.0]))  # type: ignore[arg-type]
        e.node_ids = list(range(s, min(s + per_submap, n_nodes)))
        submaps.append(e)
        for k in e.node_ids:
            rel = np.array([float(k - s), 0.0, 0.0])
            constraints.append(Constraint(len(submaps) - 1, k, rel, 1.0, 1.0, False))
    return submaps, nodes, constraints


def test_only_recent_nodes_and_their_submaps_are_free() -> None:
    submaps, nodes, constraints = _graph(100, 10)
    g, _ = build_problem(submaps, nodes, constraints, PoseGraphOptions(), free_from_node=75)
    fixed_sub, fixed_nodes = g.fixed[:10], g.fixed[10:]
    assert fixed_nodes[:75].all() and not fixed_nodes[75:].any()
    # submaps 0..6 hold only nodes < 75; submap 7 (70..79) holds some free ones
    assert fixed_sub.tolist() == [True] * 7 + [False] * 3


def test_without_a_cut_only_the_first_submap_is_held() -> None:
    submaps, nodes, constraints = _graph(40, 10)
    g, _ = build_problem(submaps, nodes, constraints, PoseGraphOptions())
    assert g.fixed.tolist() == [True] + [False] * 43
