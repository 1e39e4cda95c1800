"""Global SLAM: nodes (scans) and submaps in one pose graph, loop closure, and SPA.

Frames: each node has a *local* pose (from local SLAM) and a *global* pose (optimized).
A submap's pose is the frame of its grid: ``(x, y, 0)`` in the local frame, and its global pose
after optimization. Constraints say where a node sits in a submap's frame:
intra-submap ones from local SLAM (the submaps the scan was inserted into), inter-submap ones
from loop closure. Consecutive nodes are also tied by their local-SLAM motion and, when present,
by odometry (Cartographer's optimization problem).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Hashable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.pose_graph.closure_agreement import ClosureAgreement
from surveyor.mapping.pose_graph.closure_ties import RecentClosures, honoured_ties
from surveyor.mapping.pose_graph.constraint_builder import ConstraintBuilder
from surveyor.mapping.pose_graph.gap_search import GAP_SUBMAPS_FACTOR, UNKNOWN_TRAVEL, GapSearch
from surveyor.mapping.pose_graph.graph_elements import Constraint, Node, SubmapEntry, TrajectoryLink
from surveyor.mapping.pose_graph.pose_graph_options import PoseGraphOptions
from surveyor.mapping.pose_graph.problem_builder import build_problem
from surveyor.mapping.pose_graph.search_distance import (
    GraphDistances,
    saturation_distance,
    window_for,
)
from surveyor.mapping.pose_graph.spa_solver import (
    SolverOptions,
    SolveSummary,
    SpaProblem,
    solve,
)
from surveyor.mapping.submaps import Submap
from surveyor.sensors.point_filters import adaptive_voxel_filter


@dataclass(slots=True)
class _BackgroundSolve:
    """A periodic solve running on a snapshot of the graph."""

    future: Future[tuple[SolveSummary, float]]  # summary and the solve's CPU seconds
    problem: SpaProblem  # its poses become the optimized ones
    num_submaps: int  # submaps and nodes in the snapshot
    num_nodes: int
    newest_node_pose: F64  # global pose of the snapshot's newest node before the solve
    apply_at: int  # node count at which the result is applied
    build_seconds: float  # main-thread time spent building the snapshot


def _timed_solve(problem: SpaProblem, options: SolverOptions) -> tuple[SolveSummary, float]:
    """The worker thread's job. It runs at the lowest CPU priority: on a machine with a spare
    core it gets that core, on a busy one it does not slow mapping down, and once mapping waits
    for it (the main thread blocks) it has mapping's core."""
    if sys.platform.startswith("linux"):  # where a thread id sets that thread's niceness
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
    t0 = time.thread_time()
    summary = solve(problem, options)
    return summary, time.thread_time() - t0


class PoseGraph:
    def __init__(self, options: PoseGraphOptions) -> None:
        self.options = options
        self.nodes: list[Node] = []
        self.submaps: list[SubmapEntry] = []
        self._submap_ids: dict[int, int] = {}  # id(Submap) → index
        self.constraints: list[Constraint] = []
        self.builder = ConstraintBuilder(options.constraint_builder)
        # Per solve: building the problem, solving and applying it. For a background solve the
        # solving part is the worker thread's CPU time (its wall time overlaps mapping and
        # includes waiting for a core).
        self.optimization_seconds: list[float] = []
        # Per background solve: how long the main thread waited for it when applying.
        self.optimization_wait_seconds: list[float] = []
        self._background: _BackgroundSolve | None = None
        self._nodes_since_optimization = 0
        self.odometry_constraints_gated = 0  # in the latest problem built
        self._finished_checked: set[int] = set()
        self.agreement = ClosureAgreement(
            options.loop_closure_min_agreeing,
            options.loop_closure_agreement_translation,
            options.loop_closure_agreement_rotation,
        )
        fc = options.constraint_builder.fast_correlative
        self._max_window = (fc.linear_search_window, fc.angular_search_window)
        self.distances = GraphDistances(
            saturation_distance(options.search_window, *self._max_window)
        )
        self.gap_search = GapSearch(options.gap_search_nodes, options.gap_translation_noise)
        self.gap_search.max_window = self._max_window
        self._ties: list[tuple[int, int]] = []  # (node, submap) loop closures already optimized
        self.recent = RecentClosures()  # and those found since the last solve
        # Trajectories after the first: where each started and when it was linked in.
        self.links: list[TrajectoryLink] = []
        # The trajectory nodes are added to (after frozen ones, surveyor map --add-to: the
        # last of those until the next start) and how many frozen ones came first.
        self.trajectory = 0
        self.frozen_trajectories = 0
        self._linked_now = False

    # --- frames -----------------------------------------------------------------------------
    def local_to_global(self) -> F64:
        """Transform mapping the local SLAM frame into the global one (from the newest node)."""
        if not self.nodes:
            return np.zeros(3)
        n = self.nodes[-1]
        return se2.compose(n.global_pose, se2.inverse(n.local_pose))

    def add_saved_submap(self, submap: Submap, global_pose: F64, held: bool) -> int:
        """A finished submap of a saved state (its old nodes were searched against it in the
        run that made it); ``held``: fixed in every solve."""
        idx = len(self.submaps)
        self._submap_ids[id(submap)] = idx
        self.submaps.append(SubmapEntry(submap, global_pose.copy(), frozen=held))
        self._finished_checked.add(idx)
        return idx

    def _submap_index(self, submap: Submap, local_to_global: F64) -> int:
        key = id(submap)
        idx = self._submap_ids.get(key)
        if idx is None:
            idx = len(self.submaps)
            self._submap_ids[key] = idx
            glob = se2.compose(local_to_global, submap.local_pose)
            self.submaps.append(SubmapEntry(submap, glob))
        return idx

    # --- building ---------------------------------------------------------------------------
    def add_node(
        self,
        stamp: float,
        local_pose: F64,
        points: F64,
        inserted_into: list[Submap],
        odom: F64 | None,
        gap_travel: float = 0.0,
        gap_heading_drift: float | None = None,
        trajectory_start: bool = False,
        start_pose: F64 | None = None,
    ) -> int:
        """A node of the current trajectory; ``trajectory_start``: the first of a new one,
        whose pose relative to the graph is unknown (searched for everywhere, any heading),
        unless ``start_pose`` gives it: in the frame of the graph's first node."""
        o = self.options
        known = trajectory_start and start_pose is not None and bool(self.nodes)
        if known:
            glob = se2.compose(self.nodes[0].global_pose, np.asarray(start_pose, np.float64))
            to_global = se2.compose(glob, se2.inverse(local_pose))
        else:
            to_global = self.local_to_global()
            glob = se2.compose(to_global, local_pose)
        node_id = len(self.nodes)
        submap_ids = [self._submap_index(s, to_global) for s in inserted_into]
        prev = self.nodes[-1].local_pose if self.nodes else local_pose
        step = float(np.hypot(*(local_pose[:2] - prev[:2])))
        self.distances.add_node(step)
        if trajectory_start and self.nodes:
            self.trajectory += 1
            self.links.append(
                TrajectoryLink(self.trajectory, node_id, stamp, searches=self.gap_search.searches)
            )
            gap_travel, gap_heading_drift = UNKNOWN_TRAVEL, None
        gap_noise = 0.0
        if gap_travel and not known:  # a known start needs no search
            gap_noise = self._gap_noise(max(step, gap_travel), gap_heading_drift)
            self.gap_search.first_node = node_id
        elif known:
            gap_noise = o.gap_rotation_noise  # the edge to the node before: next to no weight
            self._tie_to_start(node_id, glob)
        points = adaptive_voxel_filter(points, o.loop_closure_filter)
        trajectory = self.trajectory
        node = Node(stamp, local_pose.copy(), glob, points, odom, gap_travel, gap_noise, trajectory)
        self.nodes.append(node)
        for sid in submap_ids:
            entry = self.submaps[sid]
            entry.node_ids.append(node_id)
            rel = se2.between(entry.submap.local_pose, local_pose)
            w = (o.matcher_translation_weight, o.matcher_rotation_weight)
            self.constraints.append(Constraint(sid, node_id, rel, *w, False))
        self._search_new_node(node_id, glob, set(submap_ids))
        # A submap that just finished: search older nodes against it.
        for sid in submap_ids:
            if self.submaps[sid].submap.finished:
                self._search_old_nodes(sid)
        self._nodes_since_optimization += 1
        if self._background is not None and len(self.nodes) >= self._background.apply_at:
            self.settle()
        if self._linked_now:  # a part put in place: solve, so the nodes after it follow
            self._linked_now = False
            self.optimize()
        if o.optimize_every_n_nodes > 0 and self._nodes_since_optimization >= self.solve_interval():
            if o.background_optimization:
                self._start_background_solve()
            else:
                self.optimize()
        return node_id

    def _tie_to_start(self, node_id: int, glob: F64) -> None:
        """A trajectory started at a known pose: tied to the graph's first submap there, as
        firmly as a scan to its own submap; it is linked from the start."""
        first = self.submaps[0]
        rel = se2.between(first.global_pose, glob)
        w = (self.options.matcher_translation_weight, self.options.matcher_rotation_weight)
        self.constraints.append(Constraint(0, node_id, rel, *w, False))
        link = self.links[-1]
        link.linked_node, link.linked_stamp, link.searches = node_id, link.start_stamp, 0

    def _gap_noise(self, distance: float, heading_drift: float | None) -> float:
        """The heading's 1σ per metre across a gap (see the options), and the search after it."""
        o = self.options
        floor, drift = o.gap_min_rotation_noise, heading_drift
        noise = o.gap_rotation_noise if drift is None else max(floor, abs(drift))
        self.gap_search.gap(distance, noise)
        return noise

    def _search_new_node(self, node_id: int, glob: F64, own: set[int]) -> None:
        """Loop closure: the new node against the finished submaps it is not part of."""
        o = self.options
        finished = [k for k, e in enumerate(self.submaps) if e.submap.finished and k not in own]
        if not finished:
            return
        sub_poses = np.array([self.submaps[k].global_pose for k in finished])
        after_gap = self.gap_search.take()
        near = self._near(sub_poses, glob[None, :], after_gap)
        d = np.linalg.norm(sub_poses[near, :2] - glob[:2], axis=1)
        by_distance = near[np.argsort(d)]
        if after_gap:
            # The estimate may sit nearer other submaps than its own: the nodes after the
            # gap share every submap in the widened radius between them.
            picked = self.gap_search.pick(by_distance, GAP_SUBMAPS_FACTOR * o.max_submaps_per_node)
        else:
            picked = by_distance[: o.max_submaps_per_node]
        for k in picked:
            self._try_constraint(finished[k], node_id, after_gap=after_gap)

    def solve_interval(self) -> int:
        """Nodes between periodic solves now: the fixed interval, or the graph's fraction."""
        o = self.options
        return max(o.optimize_every_n_nodes, int(o.optimize_every_fraction * len(self.nodes)))

    def _search_old_nodes(self, sid: int) -> None:
        """Once per finished submap: an evenly spread subset of the nodes near it."""
        if sid in self._finished_checked:
            return
        self._finished_checked.add(sid)
        # Only this submap's row: the others stay exact until an optimization changes the ties.
        self._refresh_distances(only=[sid])
        entry = self.submaps[sid]
        members = np.zeros(len(self.nodes), dtype=bool)
        members[entry.node_ids] = True
        others = np.flatnonzero(~members)
        if len(others) == 0:
            return
        node_poses = np.array([self.nodes[n].global_pose for n in others])
        near = self._near(entry.global_pose[None, :], node_poses)
        cap = self.options.max_old_nodes_per_submap
        if len(near) > cap:
            near = near[np.unique(np.round(np.linspace(0, len(near) - 1, cap)).astype(int))]
        for k in near:
            self._try_constraint(sid, int(others[k]), sampled=False)

    def search_unchecked_submaps(self) -> None:
        """Final pass: finish the active submaps and search them like finished ones."""
        self.settle()
        for entry in self.submaps:
            entry.submap.finish()
        for sid in range(len(self.submaps)):
            self._search_old_nodes(sid)

    def _near(
        self, submap_poses: F64, node_poses: F64, after_gap: bool = False
    ) -> NDArray[np.intp]:
        """Indices (into whichever side is a batch) of pairs within the constraint distance
        (widened by the gap's error for the nodes just after a gap)."""
        d = np.linalg.norm(node_poses[:, :2] - submap_poses[:, :2], axis=1)
        limit = self.options.constraint_builder.max_constraint_distance
        return np.flatnonzero(d <= (self.gap_search.radius(limit) if after_gap else limit))

    def _anchors(self) -> dict[int, int]:
        """Finished submap → its middle node (where the submap sits on the trajectory)."""
        return {
            k: e.node_ids[len(e.node_ids) // 2]
            for k, e in enumerate(self.submaps)
            if e.submap.finished and e.node_ids
        }

    def _refresh_distances(self, only: list[int] | None = None) -> None:
        if self.options.search_window.adaptive:
            self.distances.refresh(self._anchors(), self._ties, only)

    def _guess_and_window(self, sid: int, nid: int) -> tuple[F64, tuple[float, float]]:
        """Node ``nid`` in submap ``sid``'s frame, and the search window (see closure_ties)."""
        guess = se2.between(self.submaps[sid].global_pose, self.nodes[nid].global_pose)
        recent = self.recent.prediction(sid, nid, self.nodes, self.submaps, self.distances.travel)
        if recent is None:
            return guess, self.search_window(sid, nid)
        near = window_for(recent[1], self.options.search_window, *self._max_window)
        # No window is below the minimum: within 10 % of it, the graph distance is moot.
        if near[0] <= 1.1 * self.options.search_window.min_linear:
            return recent[0], near
        graph = self.search_window(sid, nid)
        return (recent[0], near) if near[0] < graph[0] else (guess, graph)

    def search_window(self, sid: int, nid: int) -> tuple[float, float]:
        """(linear, angular) half-widths of the loop-closure search of node ``nid`` in ``sid``."""
        ids = self.submaps[sid].node_ids
        if not self.options.search_window.adaptive or not ids:
            return self._max_window
        d = self.distances.distance(nid, sid, ids[len(ids) // 2])
        return window_for(d, self.options.search_window, *self._max_window)

    def _try_constraint(
        self, sid: int, nid: int, sampled: bool = True, after_gap: bool = False
    ) -> None:
        if sampled and not after_gap and not self.builder.sample(sid):
            return
        entry, node = self.submaps[sid], self.nodes[nid]
        guess, window = self._guess_and_window(sid, nid)
        if after_gap:
            window = self.gap_search.window(*window)
            self.gap_search.searches += 1
        # A window wider than the matcher's own is a search for where the node is at all: the
        # global localization score applies there (Cartographer's global_localization_min_score).
        fc = self.options.constraint_builder.fast_correlative
        wide = window[0] > fc.linear_search_window
        m = self.builder.match(
            sid,
            entry.submap,
            node.loop_points,
            guess,
            window=window,
            min_score=fc.global_min_score if wide else None,
        )
        if m is None:
            return
        cb = self.options.constraint_builder
        c = Constraint(
            sid,
            nid,
            m.relative,
            cb.loop_closure_translation_weight,
            cb.loop_closure_rotation_weight,
            True,
            m.score,
        )
        matched = se2.compose(entry.global_pose, m.relative)
        if after_gap:
            # Everything after the gap is off by one rigid motion (of the map frame), whichever
            # submap a node matched: its matches agree on that motion, and only agreeing ones
            # are kept, however high one scores in a window this wide.
            motion = se2.compose(matched, se2.inverse(node.global_pose))
            if self.verify_closure(c, motion, key=("gap", self.gap_search.count)):
                self._part_linked(nid, motion)
            return
        if (
            self.options.loop_closure_min_agreeing <= 1
            or m.score >= self.options.loop_closure_sure_score
        ):
            self.constraints.append(c)
            self.recent.add([c], self.submaps)
            return
        self.verify_closure(c, se2.between(node.global_pose, matched))

    def _part_linked(self, nid: int, motion: F64) -> None:
        """Agreeing matches put the part after the last gap (or trajectory start) in place:
        it is moved there by their ``motion`` (of the map frame) at once — a few solver steps
        from metres and radians away need not get there — and solved again before the next
        node; no more wide searches for it."""
        self.gap_search.left = 0
        self._linked_now = True
        first = self.gap_search.first_node
        for n in self.nodes[first:]:
            n.global_pose = se2.compose(motion, n.global_pose)
        for e in self.submaps:
            if e.node_ids and min(e.node_ids) >= first and not e.frozen:
                e.global_pose = se2.compose(motion, e.global_pose)
        link = self.links[-1] if self.links else None
        if link and link.linked_node is None and self.nodes[nid].trajectory == link.trajectory:
            link.linked_node = nid
            link.linked_stamp = self.nodes[nid].stamp
            link.searches = self.gap_search.searches - link.searches

    def verify_closure(self, c: Constraint, correction: F64, key: Hashable | None = None) -> bool:
        """Offer a loop closure to its agreement group (``key``, by default its submap;
        mapping.pose_graph.closure_agreement); True when the group was accepted with it."""
        accepted = self.agreement.offer(c.submap_id if key is None else key, c, correction)
        self.constraints.extend(accepted)
        self.recent.add(accepted, self.submaps)
        return bool(accepted)

    # --- optimization -----------------------------------------------------------------------
    def problem(self, free_from: int | None = None) -> tuple[SpaProblem, int]:
        """The sparse problem of the graph as it stands (only nodes from ``free_from`` on free,
        see build_problem), and its number of submaps."""
        c = self.constraints
        g, gated = build_problem(self.submaps, self.nodes, c, self.options, free_from)
        if gated is not None:
            self.odometry_constraints_gated = gated
        return g, len(self.submaps)

    def optimize(self, final: bool = False) -> None:
        """Solve now, in this thread (after applying a background solve still running)."""
        self.settle()
        self._nodes_since_optimization = 0
        if not self.constraints:
            return
        t0 = time.perf_counter()
        o, n = self.options, len(self.nodes)
        local = not final and 0 < o.local_solve_above_nodes < n
        g, n_sub = self.problem(n - 2 * self.solve_interval() if local else None)
        solve(g, o.final_solver if final else o.solver)
        for k, s in enumerate(self.submaps):
            s.global_pose = g.poses[k].copy()
        for k, n in enumerate(self.nodes):
            n.global_pose = g.poses[n_sub + k].copy()
        self.optimization_seconds.append(time.perf_counter() - t0)
        self._after_optimization(len(self.nodes), len(self.submaps))

    def _after_optimization(self, solved_nodes: int, solved_submaps: int) -> None:
        # Ties: the closures the optimized poses satisfy to well within the smallest window.
        w = self.options.search_window
        self._ties = honoured_ties(
            self.constraints, self.submaps, self.nodes, 0.5 * w.min_linear, 0.5 * w.min_angular
        )
        self.recent.forget_solved(solved_nodes, solved_submaps)
        self._refresh_distances()

    def _start_background_solve(self) -> None:
        self._nodes_since_optimization = 0
        self.settle()  # one solve at a time
        if not self.constraints:
            return
        t0 = time.perf_counter()
        g, n_sub = self.problem()
        worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pose-graph-solve")
        future = worker.submit(_timed_solve, g, self.options.solver)
        worker.shutdown(wait=False)  # the thread ends with the solve
        self._background = _BackgroundSolve(
            future,
            g,
            n_sub,
            len(self.nodes),
            self.nodes[-1].global_pose.copy(),
            len(self.nodes) + self.options.background_apply_after_nodes,
            time.perf_counter() - t0,
        )
        if self.options.background_apply_after_nodes == 0:
            self.settle()

    @property
    def background_pending(self) -> bool:
        """Whether a background solve is pending (its result not yet applied)."""
        return self._background is not None

    def settle(self) -> None:
        """Wait for a pending background solve and apply it (re-raising what it raised).

        The snapshot's submaps and nodes take their optimized poses; those added since move
        rigidly with the snapshot's newest node, so they stay continuous with local SLAM."""
        bg = self._background
        if bg is None:
            return
        self._background = None
        t0 = time.perf_counter()
        try:
            _, solve_cpu_seconds = bg.future.result()
        finally:
            self.optimization_wait_seconds.append(time.perf_counter() - t0)
        t1 = time.perf_counter()
        poses = bg.problem.poses
        n_sub = bg.num_submaps
        corr = se2.compose(poses[n_sub + bg.num_nodes - 1], se2.inverse(bg.newest_node_pose))
        for k, s in enumerate(self.submaps):
            s.global_pose = poses[k].copy() if k < n_sub else se2.compose(corr, s.global_pose)
        for k, n in enumerate(self.nodes):
            n.global_pose = (
                poses[n_sub + k].copy() if k < bg.num_nodes else se2.compose(corr, n.global_pose)
            )
        apply_seconds = time.perf_counter() - t1
        self.optimization_seconds.append(bg.build_seconds + solve_cpu_seconds + apply_seconds)
        self._after_optimization(bg.num_nodes, bg.num_submaps)

    @property
    def num_loop_closures(self) -> int:
        return sum(1 for c in self.constraints if c.loop_closure)
