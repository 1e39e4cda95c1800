"""Gaps in a log: a scan long after the last one, the robot moved meanwhile (mapping.log_gaps)."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.log_gaps import GapDetector


def _detector() -> GapDetector:
    g = GapDetector(10.0, 5.0)
    for k in range(11):  # 0.5 m/s for 10 s
        g.add_pose(90.0 + k, np.array([0.5 * k, 0.0, 0.0]))
    return g


def test_a_long_silence_over_a_long_way_is_a_gap() -> None:
    g = _detector()
    last = np.array([5.0, 0.0, 0.0])
    # 6 m predicted over 30 s at 0.5 m/s with odometry silent as long: 15 m travelled
    assert g.travel_across(130.0, last + [6.0, 0.0, 0.0], blind=False, odometry_silence=30) == 15
    # odometry recorded through it: its 8 m
    assert g.travel_across(130.0, last + [8.0, 0.0, 0.0], blind=False, odometry_silence=1) == 8
    assert g.travel_across(130.0, last, blind=True) == 15  # no odometry: the speed's


def test_a_short_way_or_a_short_silence_is_not() -> None:
    g = _detector()
    last = np.array([5.0, 0.0, 0.0])
    # odometry recorded through the silence, 2 m: bridged like any step
    assert g.travel_across(130.0, last + [2.0, 0.0, 0.0], blind=False, odometry_silence=1) == 0
    # stood still, then moved 2 m, odometry silent meanwhile: no gap
    assert g.travel_across(130.0, last + [2.0, 0.0, 0.0], blind=False, odometry_silence=30) == 0
    # a sparse log's slow stretch: 12 s at 0.3 m/s mean speed stays under 5 m
    slow = GapDetector(10.0, 5.0)
    for k in range(11):
        slow.add_pose(90.0 + 3 * k, np.array([0.9 * k, 0.0, 0.0]))
    assert slow.travel_across(132.0, np.array([10.0, 0.0, 0.0]), False, odometry_silence=12) == 0
    assert g.travel_across(105.0, last + [8.0, 0.0, 0.0], blind=False) == 0.0  # 5 s: too short


def test_the_search_after_a_gap_widens_with_the_travel_and_lasts_its_nodes() -> None:
    from surveyor.mapping.pose_graph.gap_search import GapSearch

    s = GapSearch(nodes=2, translation_noise=0.1)
    assert not s.take()  # no gap yet
    s.gap(20.0, rotation_noise=0.02)
    # 1σ: 0.1 m/m × 20 m, plus the sideways error of a heading drifting 0.02 rad/m: 0.02 × 20² / 2
    assert np.isclose(s.radius(15.0), 15.0 + 3 * (2.0 + 4.0))
    lin, ang = s.window(7.0, 0.5)
    assert np.isclose(lin, 7.0 + 18.0) and np.isclose(ang, 0.5 + 1.2)
    assert s.take() and s.take() and not s.take()
    s.gap(1000.0, rotation_noise=0.02)
    assert s.window(7.0, 0.5)[1] == np.pi  # never more than all headings


def test_a_gap_beyond_the_ordinary_window_is_searched_until_linked() -> None:
    """3σ of a 30 m gap at 0.02 rad/m is 1.8 rad, beyond a 0.5 rad ordinary window: the
    ordinary searches after it could never link the part, so the gap's search lasts (at most)
    ten times as many nodes; a 2 m gap inside the window lasts its nodes."""
    from surveyor.mapping.pose_graph.gap_search import START_NODES_FACTOR, GapSearch

    s = GapSearch(nodes=3, translation_noise=0.01, max_window=(7.0, 0.5))
    s.gap(30.0, rotation_noise=0.02)
    assert s.beyond_ordinary_window() and s.left == 3 * START_NODES_FACTOR
    s.gap(2.0, rotation_noise=0.02)  # 3σ: 0.12 rad, 0.18 m
    assert not s.beyond_ordinary_window() and s.left == 3


def test_the_nodes_after_a_gap_share_every_submap_in_the_radius() -> None:
    from surveyor.mapping.pose_graph.gap_search import GapSearch

    s = GapSearch(nodes=4, translation_noise=0.1)
    s.gap(30.0, rotation_noise=0.02)
    candidates = np.array([7, 3, 9, 1, 4])  # nearest first
    seen = []
    for _ in range(3):
        assert s.take()
        seen.append(s.pick(candidates, 2).tolist())
    assert seen == [[7, 3], [9, 1], [4, 7]]  # round and round: all five by the third node
    assert s.pick(candidates[:2], 2).tolist() == [7, 3]  # fewer than asked: all of them


def test_matches_after_a_gap_agree_on_one_motion_of_the_map_frame() -> None:
    """Nodes far apart after a gap, off by one rigid motion that turns them 0.5 rad: their
    corrections in their own frames differ by metres, the motion of the map frame does not."""
    from surveyor.core import se2
    from surveyor.mapping.pose_graph.graph_elements import Constraint
    from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions

    g = PoseGraph(PoseGraphOptions(loop_closure_min_agreeing=3))
    motion = np.array([4.0, -2.0, 0.5])
    for node, est in enumerate(([0.0, 0.0, 0.0], [8.0, 0.0, 0.3], [8.0, 9.0, 1.5])):
        true = se2.compose(motion, np.array(est))
        assert np.hypot(*se2.between(np.array(est), true)[:2]) > 1.0 or node == 0
        c = Constraint(node, node, np.zeros(3), 1.0, 1.0, True, 0.6)
        g.verify_closure(c, se2.compose(true, se2.inverse(np.array(est))), key=("gap", 1))
    assert sorted(c.node_id for c in g.constraints) == [0, 1, 2]


def test_the_heading_noise_across_a_gap_is_the_measured_odometry_drift() -> None:
    """Odometry measured drifting 2.3°/m (intel's) is trusted across a gap no more than that;
    one measured drifting less gets the floor; unmeasured drift gets the configured noise."""
    from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions
    from surveyor.mapping.probability_grid import ProbabilityGrid
    from surveyor.mapping.submaps import Submap

    o = PoseGraphOptions(optimize_every_n_nodes=0)
    g = PoseGraph(o)
    sub = Submap(np.zeros(2), ProbabilityGrid(0.05), index=0)
    pts = np.random.default_rng(0).uniform(-5, 5, size=(50, 2))
    drifts = [None, np.radians(-2.3), 0.001, None]
    for n, drift in enumerate(drifts):
        g.add_node(10.0 * n, np.array([8.0 * n, 0.0, 0.0]), pts, [sub], None, 30.0 * (n > 0), drift)
    noise = [node.gap_rotation_noise for node in g.nodes]
    assert np.allclose(
        noise, [0.0, np.radians(2.3), o.gap_min_rotation_noise, o.gap_rotation_noise]
    )
    assert g.gap_search.rotation_noise == o.gap_rotation_noise  # the last gap's


def test_the_longest_odometry_silence_inside_a_stretch() -> None:
    from surveyor.odometry.odometry_buffer import OdometryBuffer

    buf = OdometryBuffer()
    for t in [*range(0, 6), *range(20, 26)]:
        buf.add(float(t), np.zeros(3))
    assert buf.longest_silence(2.0, 22.0) == 15.0  # 5 s → 20 s
    assert buf.longest_silence(30.0, 40.0) == 10.0  # nothing recorded in it at all
    buf.time_offset = 1.0  # stamps as used: 1..6 and 21..26
    assert buf.longest_silence(2.0, 22.0) == 15.0 and buf.longest_silence(0.0, 3.0) == 1.0
