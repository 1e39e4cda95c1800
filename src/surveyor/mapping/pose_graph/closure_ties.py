"""Which loop closures later loop-closure searches may lean on, solved or not yet.

A solved closure that the optimized poses honour is a *tie* of the search-distance graph
(search_distance): the node and the submap's middle node are then zero travel apart.

A closure found since the last solve is not honoured yet: the global poses of the nodes after
it still carry the drift it measured, so a later node's search, guessed from those poses, would
need a window sized for all the travel since the last solve (the periodic solves grow further
apart as the graph grows, and so would the windows). The closure itself says where its node sits
in the submap, and local SLAM says how the later node moved since, which it knows to centimetres
over a few metres: together they predict the later node, off only by the drift over the travel
between the two nodes. :class:`RecentClosures` keeps what that prediction needs: per submap, the
newest closure accepted since the last solve; and the newest closure to any submap the last solve
placed whole (finished before it), which predicts every node or submap added since in the frame
of everything that solve placed. A solve forgets them (honoured, they are ties; not honoured,
they are suspect).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.pose_graph.graph_elements import Constraint, Node, SubmapEntry


def honoured_ties(
    constraints: Sequence[Constraint],
    submaps: Sequence[SubmapEntry],
    nodes: Sequence[Node],
    max_translation: float,
    max_rotation: float,
) -> list[tuple[int, int]]:
    """(node, submap) of the loop closures the optimized poses satisfy to within
    ``max_translation`` (m) and ``max_rotation`` (rad): only those may shrink later windows
    (a periodic solve that stopped short of a big correction must not)."""
    lc = [c for c in constraints if c.loop_closure]
    if not lc:
        return []
    sub = np.array([submaps[c.submap_id].global_pose for c in lc])
    node = np.array([nodes[c.node_id].global_pose for c in lc])
    err = se2.between(np.array([c.relative for c in lc]), se2.between(sub, node))
    ok = (np.hypot(err[:, 0], err[:, 1]) <= max_translation) & (np.abs(err[:, 2]) <= max_rotation)
    return [(c.node_id, c.submap_id) for c, k in zip(lc, ok, strict=True) if k]


class RecentClosures:
    """What the predictions after unsolved closures need (see the module)."""

    def __init__(self) -> None:
        self._newest: dict[int, tuple[int, F64]] = {}  # submap → (node, node in submap frame)
        self._solved_nodes = 0  # nodes and submaps the last solve placed
        self._solved_submaps = 0
        self._placed: tuple[int, F64] | None = None  # (node, its global pose per its closure)

    def __len__(self) -> int:
        return len(self._newest)

    def add(self, constraints: Sequence[Constraint], submaps: Sequence[SubmapEntry]) -> None:
        """Record the loop closures among ``constraints`` (just accepted)."""
        for c in constraints:
            if not c.loop_closure:
                continue
            held = self._newest.get(c.submap_id)
            if held is None or c.node_id >= held[0]:
                self._newest[c.submap_id] = (c.node_id, np.array(c.relative, dtype=np.float64))
            if (
                self._placed_whole(c.submap_id, submaps)
                and c.node_id >= self._solved_nodes
                and (self._placed is None or c.node_id >= self._placed[0])
            ):
                where = se2.compose(submaps[c.submap_id].global_pose, c.relative)
                self._placed = (c.node_id, where)

    def _placed_whole(self, submap_id: int, submaps: Sequence[SubmapEntry]) -> bool:
        """Whether the last solve placed the submap finished. One still active then took scans
        the solve never saw, which a local SLAM failure may have turned."""
        ids = submaps[submap_id].node_ids if submap_id < self._solved_submaps else None
        return ids is not None and (not ids or ids[-1] < self._solved_nodes)

    def forget_solved(self, num_nodes: int, num_submaps: int) -> None:
        """A solve covered the first ``num_nodes`` nodes and placed ``num_submaps`` submaps:
        their closures are now its to keep; the global poses changed."""
        self._newest = {s: e for s, e in self._newest.items() if e[0] >= num_nodes}
        self._solved_nodes, self._solved_submaps, self._placed = num_nodes, num_submaps, None

    def prediction(
        self,
        submap_id: int,
        node_id: int,
        nodes: Sequence[Node],
        submaps: Sequence[SubmapEntry],
        travel: Callable[[int], float],
    ) -> tuple[F64, float] | None:
        """(node ``node_id`` in the submap's frame, metres travelled between it and the
        closure's node) from the nearest recent closure that predicts it; None without one in
        the same trajectory (local SLAM relates only the nodes of one trajectory)."""
        best: tuple[F64, float] | None = None
        held = self._newest.get(submap_id)
        if held is not None and nodes[held[0]].trajectory == nodes[node_id].trajectory:
            moved = se2.between(nodes[held[0]].local_pose, nodes[node_id].local_pose)
            best = se2.compose(held[1], moved), abs(travel(node_id) - travel(held[0]))
        placed = self._placed
        if placed is None:
            return best
        # One of the two was added since the solve: put it where the closure says, in the frame
        # of the other (which the solve placed); both added since share a frame already.
        closed, where = placed
        new_node, new_submap = node_id >= self._solved_nodes, submap_id >= self._solved_submaps
        entry = submaps[submap_id]
        if new_node == new_submap or not (new_node or entry.node_ids):
            return best
        added = node_id if new_node else entry.node_ids[len(entry.node_ids) // 2]
        if nodes[closed].trajectory != nodes[added].trajectory:
            return best
        d = abs(travel(added) - travel(closed))
        if best is not None and d >= best[1]:
            return best
        ref = nodes[closed].local_pose
        if new_node:
            pose = se2.compose(where, se2.between(ref, nodes[node_id].local_pose))
            return se2.between(entry.global_pose, pose), d
        frame = se2.compose(where, se2.between(ref, entry.submap.local_pose))
        return se2.between(frame, nodes[node_id].global_pose), d
