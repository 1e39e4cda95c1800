"""Loop closures are accepted only in groups that agree on the correction they imply."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.pose_graph.graph_elements import Constraint
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions


def _c(node: int, submap: int = 0) -> Constraint:
    return Constraint(submap, node, np.zeros(3), 1.0, 1.0, True, 0.6)


def test_agreeing_matches_are_accepted_together_and_outliers_wait() -> None:
    g = PoseGraph(PoseGraphOptions(loop_closure_min_agreeing=3))
    g.verify_closure(_c(1), np.array([0.5, 0.1, 0.02]))
    g.verify_closure(_c(2), np.array([3.0, -2.0, 0.4]))  # a look-alike place: disagrees
    g.verify_closure(_c(3), np.array([0.55, 0.12, 0.025]))
    assert g.constraints == []
    g.verify_closure(_c(4), np.array([0.48, 0.05, 0.015]))
    assert sorted(c.node_id for c in g.constraints) == [1, 3, 4]
    assert [c.node_id for c, _ in g.agreement.pending[0]] == [2]


def test_agreement_is_per_submap() -> None:
    g = PoseGraph(PoseGraphOptions(loop_closure_min_agreeing=2))
    g.verify_closure(_c(1, submap=0), np.zeros(3))
    g.verify_closure(_c(2, submap=1), np.zeros(3))
    assert g.constraints == []
    g.verify_closure(_c(3, submap=1), np.array([0.1, 0.0, 0.0]))
    assert sorted(c.node_id for c in g.constraints) == [2, 3]
