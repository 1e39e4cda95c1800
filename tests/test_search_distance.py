"""Graph distances that size loop-closure search windows."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.mapping.pose_graph.search_distance import (
    GraphDistances,
    SearchWindowOptions,
    saturation_distance,
    window_for,
)


def _chain(steps: list[float], limit: float = 1e9) -> GraphDistances:
    g = GraphDistances(limit)
    g.add_node(0.0)
    for s in steps:
        g.add_node(s)
    return g


def test_without_ties_the_distance_is_the_travel_between() -> None:
    g = _chain([1.0] * 99)
    g.refresh({0: 10, 1: 50}, [])
    assert g.distance(90, 0, 10) == 80.0
    assert g.distance(40, 1, 50) == 10.0


def test_an_optimized_loop_closure_is_a_shortcut() -> None:
    g = _chain([1.0] * 99)
    # Node 95 was closed against submap 0 (anchored at node 10): nodes near 95 are close to it.
    g.refresh({0: 10}, [(95, 0)])
    assert math.isclose(g.distance(97, 0, 10), 2.0, abs_tol=1e-6)
    assert math.isclose(g.distance(60, 0, 10), 35.0, abs_tol=1e-6)  # back along the chain
    assert math.isclose(g.distance(20, 0, 10), 10.0, abs_tol=1e-6)


def test_nodes_after_the_refresh_extend_the_chain() -> None:
    g = _chain([1.0] * 99)
    g.refresh({0: 10}, [(99, 0)])
    g.add_node(2.0)
    g.add_node(2.0)
    assert math.isclose(g.distance(101, 0, 10), 4.0, abs_tol=1e-6)


def test_unknown_submaps_fall_back_to_the_chain() -> None:
    g = _chain([0.5] * 20)
    g.refresh({}, [])
    assert g.distance(20, 3, 4) == 8.0


def test_ties_to_unknown_submaps_are_ignored() -> None:
    g = _chain([1.0] * 30)
    g.refresh({0: 0}, [(30, 7)])
    assert g.distance(30, 0, 0) == 30.0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.0, 3.0), min_size=5, max_size=60),
    st.lists(st.tuples(st.integers(0, 59), st.integers(0, 59)), max_size=8),
    st.integers(0, 59),
    st.integers(0, 59),
)
def test_distance_is_at_most_the_travel_and_matches_brute_force(
    steps: list[float], raw_ties: list[tuple[int, int]], node: int, anchor: int
) -> None:
    n = len(steps) + 1
    node, anchor = node % n, anchor % n
    g = _chain(steps)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    # Submap k is anchored at node k; ties connect node a to submap b's anchor.
    anchors = {k: k for k in range(n)}
    ties = [(a % n, b % n) for a, b in raw_ties]
    g.refresh(anchors, ties)
    d = g.distance(node, anchor, anchor)
    assert d <= abs(t[node] - t[anchor]) + 1e-9
    # Floyd–Warshall on the same graph.
    full = np.abs(t[:, None] - t[None, :])
    for a, b in ties:
        full[a, b] = full[b, a] = 0.0
    for k in range(n):
        full = np.minimum(full, full[:, k : k + 1] + full[k : k + 1, :])
    assert math.isclose(d, full[node, anchor], abs_tol=1e-6)


def test_window_grows_with_distance_up_to_the_maximum() -> None:
    o = SearchWindowOptions()
    lin0, ang0 = window_for(0.0, o, 7.0, math.radians(30))
    assert (lin0, ang0) == (o.min_linear, o.min_angular)
    lin, ang = window_for(20.0, o, 7.0, math.radians(30))
    assert math.isclose(lin, o.min_linear + 20 * o.linear_per_meter)
    assert math.isclose(ang, o.min_angular + 20 * o.angular_per_meter)
    far = saturation_distance(o, 7.0, math.radians(30))
    assert window_for(far, o, 7.0, math.radians(30)) == (7.0, math.radians(30))
    assert window_for(math.inf, o, 7.0, 0.5) == (7.0, 0.5)
    off = SearchWindowOptions(adaptive=False)
    assert window_for(0.0, off, 7.0, 0.5) == (7.0, 0.5)


def test_refreshing_one_row_keeps_the_others_and_matches_a_full_refresh() -> None:
    g = _chain([1.0] * 50)
    g.refresh({0: 5}, [(40, 0)])
    for _ in range(20):
        g.add_node(1.0)
    g.refresh({0: 5, 1: 60}, [(40, 0)], only=[1])
    full = _chain([1.0] * 50)
    for _ in range(20):
        full.add_node(1.0)
    full.refresh({0: 5, 1: 60}, [(40, 0)])
    for node in (0, 30, 45, 65, 70):
        for sid, anchor in ((0, 5), (1, 60)):
            assert math.isclose(
                g.distance(node, sid, anchor), full.distance(node, sid, anchor), abs_tol=1e-6
            )
