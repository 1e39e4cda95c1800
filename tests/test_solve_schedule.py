"""The periodic solve's schedule: a fixed interval on small graphs, a fraction of the graph on
big ones (so a long run's amortised solve cost per node stays flat)."""

from __future__ import annotations

import pytest

from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions


@pytest.mark.parametrize(
    ("nodes", "fraction", "expected"),
    [(0, 0.05, 90), (1800, 0.05, 90), (1819, 0.05, 90), (4000, 0.05, 200), (70000, 0.05, 3500)]
    + [(70000, 0.0, 90), (1000, 0.5, 500)],
)
def test_interval_is_the_larger_of_fixed_and_fraction(
    nodes: int, fraction: float, expected: int
) -> None:
    g = PoseGraph(PoseGraphOptions(optimize_every_n_nodes=90, optimize_every_fraction=fraction))
    g.nodes = [None] * nodes  # type: ignore[list-item]  # only the count matters
    assert g.solve_interval() == expected


def test_amortised_solve_work_per_node_stays_flat() -> None:
    """Nodes solved over (each solve covers the graph so far) while a graph grows to N:
    per node about 1 / fraction with the fraction, N / (2 · interval) with a fixed interval."""

    def work(fraction: float, total: int) -> tuple[int, int]:
        g = PoseGraph(PoseGraphOptions(optimize_every_fraction=fraction))
        solves, solved, since = 0, 0, 0
        for n in range(1, total + 1):
            g.nodes = [None] * n  # type: ignore[list-item]
            since += 1
            if since >= g.solve_interval():
                solves, solved, since = solves + 1, solved + n, 0
        return solves, solved

    n = 70000
    fixed_solves, fixed_work = work(0.0, n)
    assert fixed_solves == n // 90
    assert fixed_work / n > 300  # grows with the run: ~N / 180
    solves, solved = work(0.05, n)
    assert solves < 100
    assert solved / n < 1.2 / 0.05  # flat: ~1 / fraction, whatever N
