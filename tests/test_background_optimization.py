"""Periodic pose-graph solves in a worker thread: applied at fixed node counts, so runs are
reproducible and end where foreground optimization ends."""

from __future__ import annotations

import time

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.mapping.pose_graph import pose_graph_2d
from surveyor.mapping.pose_graph.graph_elements import Constraint
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph, PoseGraphOptions
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.submaps import Submap

N_NODES = 160
EVERY = 20


def _truth() -> np.ndarray:
    """Two laps of a 6 m circle: the second lap revisits the first one's submaps."""
    th = np.linspace(0, 4 * np.pi, N_NODES, endpoint=False)
    return np.column_stack([6 * np.cos(th), 6 * np.sin(th), th + np.pi / 2])


def _local_slam(truth: np.ndarray, seed: int) -> np.ndarray:
    """Local SLAM poses: the true motion with a small bias and noise that add up to drift."""
    rng = np.random.default_rng(seed)
    steps = se2.between(truth[:-1], truth[1:])
    steps = steps + [0.0, 0.0, 0.001] + rng.normal(scale=[0.01, 0.01, 0.001], size=steps.shape)
    local = [truth[0]]
    for s in steps:
        local.append(se2.compose(local[-1], s))
    return np.array(local)


def _run(options: PoseGraphOptions, record: list[np.ndarray] | None = None) -> PoseGraph:
    """Nodes into two overlapping submaps at a time (like local SLAM), and loop closures of the
    second lap against the first lap's submaps, the true relative poses, as they come."""
    truth = _truth()
    local = _local_slam(truth, seed=3)
    g = PoseGraph(options)
    points = np.random.default_rng(0).uniform(-5, 5, size=(200, 2))
    submaps: list[Submap] = []
    true_submap: list[np.ndarray] = []  # true pose of each submap's frame
    for n in range(N_NODES):
        if n % 10 == 0:
            submaps.append(Submap(local[n, :2], ProbabilityGrid(0.05), index=len(submaps)))
            # The submap frame sits in the local frame; in truth the local frame at node n is
            # truth[n] ∘ local[n]⁻¹.
            true_submap.append(
                se2.compose(se2.compose(truth[n], se2.inverse(local[n])), submaps[-1].local_pose)
            )
        into = submaps[-2:] if len(submaps) > 1 and n % 10 < 5 else submaps[-1:]
        g.add_node(float(n), local[n], points, into, None)
        if n >= N_NODES // 2 and n % 3 == 0:
            sid = (n - N_NODES // 2) // 10  # the first lap's submap around this place
            rel = se2.between(true_submap[sid], truth[n])
            g.constraints.append(Constraint(sid, n, rel, 1e4, 1e5, True, 0.9))
        if record is not None:
            record.append(np.array([x.global_pose for x in g.nodes]))
    return g


def _opts(background: bool, apply_after: int = 7) -> PoseGraphOptions:
    return PoseGraphOptions(
        optimize_every_n_nodes=EVERY,
        background_optimization=background,
        background_apply_after_nodes=apply_after,
    )


def _poses(g: PoseGraph) -> np.ndarray:
    return np.array([n.global_pose for n in g.nodes])


def _loop_closure_error(g: PoseGraph) -> float:
    """Largest translation by which the map misses a loop closure."""
    lc = [c for c in g.constraints if c.loop_closure]
    sub = np.array([g.submaps[c.submap_id].global_pose for c in lc])
    node = np.array([g.nodes[c.node_id].global_pose for c in lc])
    e = se2.between(np.array([c.relative for c in lc]), se2.between(sub, node))
    return float(np.hypot(e[:, 0], e[:, 1]).max())


def test_background_and_foreground_reach_the_same_map() -> None:
    unoptimized = _loop_closure_error(_run(PoseGraphOptions(optimize_every_n_nodes=0)))
    results = []
    for background in (False, True):
        g = _run(_opts(background))
        g.optimize(final=True)
        assert not g.background_pending
        assert _loop_closure_error(g) < 0.25 * unoptimized  # the solves did their job
        assert len(g.optimization_seconds) == N_NODES // EVERY + 1
        assert len(g.optimization_wait_seconds) == (N_NODES // EVERY if background else 0)
        results.append(_poses(g))
    fg, bg = results
    assert np.abs(fg[:, :2] - bg[:, :2]).max() < 1e-4
    assert np.abs(se2.wrap_angle(fg[:, 2] - bg[:, 2])).max() < 1e-5


def test_applied_at_fixed_node_counts_whatever_the_solve_takes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(1)
    real_solve = pose_graph_2d.solve

    def erratic_solve(*args, **kwargs):  # type: ignore[no-untyped-def]
        time.sleep(float(rng.uniform(0.0, 0.03)))
        return real_solve(*args, **kwargs)

    runs = []
    for slow in (False, True):
        if slow:
            monkeypatch.setattr(pose_graph_2d, "solve", erratic_solve)
        record: list[np.ndarray] = []
        g = _run(_opts(True), record)
        g.optimize(final=True)
        runs.append((record, _poses(g)))
    (rec_a, final_a), (rec_b, final_b) = runs
    assert all(np.array_equal(a, b) for a, b in zip(rec_a, rec_b, strict=True))
    assert np.array_equal(final_a, final_b)
    # Nothing moves between a trigger and its apply point; at the apply point, everything does.
    n = 3 * EVERY + 7  # nodes after the third solve is applied
    moved = [k for k in range(1, len(rec_a)) if not np.array_equal(rec_a[k][:k], rec_a[k - 1])]
    assert n - 1 in moved and n - 2 not in moved


def test_apply_after_zero_is_foreground_optimization() -> None:
    rec_fg: list[np.ndarray] = []
    rec_bg: list[np.ndarray] = []
    _run(_opts(False), rec_fg)
    _run(_opts(True, apply_after=0), rec_bg)
    assert all(np.array_equal(a, b) for a, b in zip(rec_fg, rec_bg, strict=True))


def test_nodes_added_during_a_solve_move_rigidly_with_the_newest_solved_node() -> None:
    record: list[np.ndarray] = []
    _run(_opts(True), record)
    trigger, applied = 6 * EVERY, 6 * EVERY + 7  # node counts: snapshot, apply
    before, after = record[applied - 2], record[applied - 1]
    assert not np.allclose(before[trigger - 1], after[trigger - 1], atol=1e-3)
    k = trigger - 1
    rel_before = se2.between(before[k], before[trigger : applied - 1])
    rel_after = se2.between(after[k], after[trigger : applied - 1])
    assert np.allclose(rel_before, rel_after, atol=1e-9)


def test_a_failed_solve_is_raised_when_applied(monkeypatch: pytest.MonkeyPatch) -> None:
    def failing_solve(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise FloatingPointError("solver blew up")

    monkeypatch.setattr(pose_graph_2d, "solve", failing_solve)
    with pytest.raises(FloatingPointError, match="blew up"):
        _run(_opts(True))


def test_a_pending_solve_is_applied_before_the_final_pass() -> None:
    opts = _opts(True, apply_after=1000)
    g = _run(opts)
    assert g.background_pending
    n_solves = len(g.optimization_seconds)
    g.search_unchecked_submaps()
    assert not g.background_pending
    assert len(g.optimization_seconds) == n_solves + 1
