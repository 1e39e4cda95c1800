"""Loop closures the later searches lean on: honoured ties, and closures since the last solve."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.pose_graph.closure_ties import RecentClosures, honoured_ties
from surveyor.mapping.pose_graph.graph_elements import Constraint, Node, SubmapEntry
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph
from surveyor.mapping.pose_graph.pose_graph_options import PoseGraphOptions

poses = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi)).map(
    lambda p: np.array(p, dtype=np.float64)
)


def _node(local: np.ndarray, glob: np.ndarray | None = None, trajectory: int = 0) -> Node:
    g = local if glob is None else glob
    return Node(0.0, local, g, np.zeros((0, 2)), None, trajectory=trajectory)


def _closure(submap: int, node: int, relative: np.ndarray) -> Constraint:
    return Constraint(submap, node, relative, 1.0, 1.0, True)


@settings(max_examples=50, deadline=None)
@given(closure_pose=poses, local_a=poses, local_b=poses)
def test_prediction_is_the_closure_composed_with_the_local_motion(
    closure_pose: np.ndarray, local_a: np.ndarray, local_b: np.ndarray
) -> None:
    """Where the closure put node a, moved by local SLAM's a → b: node b in the submap."""
    nodes = [_node(local_a), _node(local_b)]
    recent = RecentClosures()
    recent.add([_closure(3, 0, closure_pose)], [])
    got = recent.prediction(3, 1, nodes, [], travel=lambda n: [0.0, 2.5][n])
    assert got is not None
    pose, travelled = got
    want = se2.compose(closure_pose, se2.between(local_a, local_b))
    np.testing.assert_allclose(se2.between(want, pose), 0.0, atol=1e-9)
    assert travelled == 2.5


def test_the_newest_closure_of_a_submap_is_kept() -> None:
    nodes = [_node(np.array([float(k), 0.0, 0.0])) for k in range(3)]
    recent = RecentClosures()
    recent.add([_closure(0, 1, np.array([1.0, 0.0, 0.0]))], [])
    recent.add([_closure(0, 0, np.array([9.0, 0.0, 0.0]))], [])  # older node: not taken
    got = recent.prediction(0, 2, nodes, [], travel=float)
    assert got is not None
    np.testing.assert_allclose(got[0], [2.0, 0.0, 0.0])
    assert got[1] == 1.0


def test_no_prediction_across_trajectories_or_without_a_closure() -> None:
    nodes = [_node(np.zeros(3)), _node(np.ones(3), trajectory=1)]
    recent = RecentClosures()
    recent.add([_closure(0, 0, np.zeros(3))], [])
    recent.add([Constraint(1, 0, np.zeros(3), 1.0, 1.0, False)], [])  # local SLAM's: no closure
    assert recent.prediction(0, 1, nodes, [], travel=float) is None
    assert recent.prediction(1, 0, nodes, [], travel=float) is None


def test_a_solve_forgets_the_closures_it_covered() -> None:
    recent = RecentClosures()
    recent.add([_closure(0, 4, np.zeros(3)), _closure(1, 9, np.zeros(3))], [])
    recent.forget_solved(5, 2)  # a background solve of the first 5 nodes
    assert len(recent) == 1
    recent.forget_solved(10, 2)
    assert len(recent) == 0


def _entry(pose: list[float]) -> SubmapEntry:
    return SubmapEntry(None, np.array(pose, dtype=np.float64))  # type: ignore[arg-type]


def test_a_closure_to_a_solved_submap_predicts_the_node_in_the_others_that_solve_placed() -> None:
    """The solve placed submaps 0 and 1; node 0 closed against 0 (its global pose 3 m off): node
    1, a metre on, is predicted in submap 1 by that closure, not by its drifted global pose."""
    submaps = [_entry([0.0, 0.0, 0.0]), _entry([10.0, 0.0, math.pi / 2]), _entry([0.0, 0.0, 0.0])]
    nodes = [
        _node(np.array([5.0, 0.0, 0.0]), glob=np.array([5.0, 3.0, 0.0])),
        _node(np.array([6.0, 0.0, 0.0]), glob=np.array([6.0, 3.0, 0.0])),
    ]
    recent = RecentClosures()
    recent.forget_solved(0, 2)  # submaps 0 and 1 placed by the last solve; 2 came after it
    recent.add([_closure(0, 0, np.array([5.0, 0.0, 0.0]))], submaps)
    got = recent.prediction(1, 1, nodes, submaps, travel=float)
    assert got is not None
    want = se2.between(submaps[1].global_pose, np.array([6.0, 0.0, 0.0]))
    np.testing.assert_allclose(got[0], want, atol=1e-12)
    assert got[1] == 1.0
    assert recent.prediction(2, 1, nodes, submaps, travel=float) is None  # not placed together
    recent.forget_solved(2, 3)  # the next solve: global poses changed, nothing to predict from
    assert recent.prediction(1, 1, nodes, submaps, travel=float) is None


def test_a_submap_still_active_at_the_solve_predicts_no_other() -> None:
    """Submap 0 took node 0 after the solve (it was still active): a local SLAM failure may
    have turned what it holds since, so a closure to it places nothing else."""
    submaps = [_entry([0.0, 0.0, 0.0]), _entry([10.0, 0.0, math.pi / 2])]
    nodes = [_node(np.array([5.0, 0.0, 0.0])), _node(np.array([6.0, 0.0, 0.0]))]
    recent = RecentClosures()
    recent.forget_solved(0, 2)
    submaps[0].node_ids = [0]
    recent.add([_closure(0, 0, np.array([5.0, 0.0, 0.0]))], submaps)
    assert recent.prediction(1, 1, nodes, submaps, travel=float) is None
    got = recent.prediction(0, 1, nodes, submaps, travel=float)  # its own frame still predicts
    assert got is not None
    np.testing.assert_allclose(got[0], [6.0, 0.0, 0.0], atol=1e-12)


def test_honoured_ties_are_the_closures_the_poses_satisfy() -> None:
    submaps = [SubmapEntry(None, np.zeros(3))]  # type: ignore[arg-type]  # only its pose is read
    nodes = [_node(np.array([1.0, 0.0, 0.0])), _node(np.array([2.0, 0.0, 0.0]))]
    cs = [
        _closure(0, 0, np.array([1.01, 0.0, 0.0])),  # 1 cm off: honoured
        _closure(0, 1, np.array([2.5, 0.0, 0.0])),  # 0.5 m off: not
        Constraint(0, 1, np.array([2.0, 0.0, 0.0]), 1.0, 1.0, False),  # not a closure
    ]
    assert honoured_ties(cs, submaps, nodes, 0.05, 0.01) == [(0, 0)]


def test_a_node_after_an_unsolved_closure_is_searched_near_it() -> None:
    """Far along the chain from a submap's nodes, with no solve since a closure of the node
    before: the next node's guess comes from that closure, in a window for one metre."""
    g = PoseGraph(PoseGraphOptions())
    for k in range(100):
        p = np.array([float(k), 0.0, 0.0])
        g.nodes.append(_node(p, glob=p + np.array([0.0, 3.0, 0.0])))  # global drift: 3 m
        g.distances.add_node(1.0 if k else 0.0)
    entry = SubmapEntry(None, np.zeros(3))  # type: ignore[arg-type]
    entry.node_ids = list(range(10))
    g.submaps.append(entry)
    before, wide = g._guess_and_window(0, 99)
    assert wide == g._max_window  # 94 m of chain: the largest window
    closed = np.array([98.0, 0.0, 0.0])  # where the match put node 98 (no drift)
    g.recent.add([_closure(0, 98, closed)], g.submaps)
    guess, window = g._guess_and_window(0, 99)
    np.testing.assert_allclose(guess, [99.0, 0.0, 0.0], atol=1e-12)
    assert window[0] <= 1.1 * g.options.search_window.min_linear
    np.testing.assert_allclose(before, [99.0, 3.0, 0.0])  # from the drifted global poses


def test_a_submap_added_since_the_solve_is_placed_by_the_closure_for_old_nodes() -> None:
    """Submap 1 was built after the solve (its frame 2 m off, like its nodes'); node 2 of it
    closed against the solved submap 0: old node 0 is predicted in submap 1 by that closure."""
    old = _node(np.array([0.0, 0.0, 0.0]), glob=np.array([0.0, 0.0, 0.0]))
    n1 = _node(np.array([4.0, 0.0, 0.0]), glob=np.array([4.0, 2.0, 0.0]))
    n2 = _node(np.array([5.0, 0.0, 0.0]), glob=np.array([5.0, 2.0, 0.0]))
    nodes = [old, n1, n2]
    submaps = [_entry([0.0, 0.0, 0.0]), _entry([4.0, 2.0, 0.0])]
    submaps[1].submap = type("S", (), {"local_pose": np.array([4.0, 0.0, 0.0])})()  # type: ignore[assignment]
    submaps[1].node_ids = [1, 2]
    recent = RecentClosures()
    recent.forget_solved(1, 1)  # node 0 and submap 0 placed
    recent.add([_closure(0, 2, np.array([5.0, 0.0, 0.0]))], submaps)  # node 2 is at (5, 0)
    got = recent.prediction(1, 0, nodes, submaps, travel=lambda n: [0.0, 4.0, 5.0][n])
    assert got is not None
    np.testing.assert_allclose(got[0], [-4.0, 0.0, 0.0], atol=1e-12)  # node 0 in submap 1
    assert got[1] == 0.0  # the submap's middle node is the closure's
