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


def test_a_periodic_solve_of_a_big_graph_leaves_the_old_part_and_the_final_one_does_not() -> None:
    from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph

    def graph(local_above: int) -> PoseGraph:
        g = PoseGraph(
            PoseGraphOptions(optimize_every_n_nodes=10, local_solve_above_nodes=local_above)
        )
        g.submaps, g.nodes, g.constraints = _graph(100, 10)
        # a loop closure: the last node is 1 m off the line, as seen from the first submap
        g.constraints.append(Constraint(0, 99, np.array([99.0, 1.0, 0.0]), 1e5, 1e5, True))
        return g

    before = np.array([n.global_pose for n in graph(50).nodes])
    g = graph(50)  # 100 nodes > 50: local, the last 2 * 10 nodes free
    g.optimize()
    after = np.array([n.global_pose for n in g.nodes])
    np.testing.assert_array_equal(after[:80], before[:80])
    assert np.abs(after[80:] - before[80:]).max() > 1e-3
    g.optimize(final=True)
    assert np.abs(np.array([n.global_pose for n in g.nodes])[1:80] - before[1:80]).max() > 1e-3
    full = graph(0)  # never local: every node moves
    full.optimize()
    assert np.abs(np.array([n.global_pose for n in full.nodes])[10:80] - before[10:80]).max() > 1e-3
