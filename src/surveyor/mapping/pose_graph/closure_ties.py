"""Which loop closures later loop-closure searches may lean on, solved or not yet.

A solved closure that the optimized poses honour is a *tie* of the search-distance graph
(search_distance): the node and the submap's middle node are then zero travel apart.

A closure found since the last solve is not honoured yet: the global poses of the nodes after
it still carry the drift it measured, so a later node's search of the same submap, guessed from
those poses, would need a window sized for all the travel since the last solve (the periodic
solves grow further apart as the graph grows, and so would the windows). The closure itself says
where its node sits in the submap, and local SLAM says how the later node moved since, which it
knows to centimetres over a few metres: together they predict the later node in the submap, off
only by the drift over the travel between the two nodes. :class:`RecentClosures` keeps, per
submap, the newest closure accepted since the last solve to make that prediction; a solve
forgets the closures it covered (honoured, they are ties; not honoured, they are suspect).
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
    """Per submap, the newest loop closure accepted since the last solve (see the module)."""

    def __init__(self) -> None:
        self._newest: dict[int, tuple[int, F64]] = {}  # submap → (node, node in submap frame)

    def __len__(self) -> int:
        return len(self._newest)

    def add(self, constraints: Sequence[Constraint]) -> None:
        """Record the loop closures among ``constraints`` (just accepted)."""
        for c in constraints:
            if not c.loop_closure:
                continue
            held = self._newest.get(c.submap_id)
            if held is None or c.node_id >= held[0]:
                self._newest[c.submap_id] = (c.node_id, np.array(c.relative, dtype=np.float64))

    def forget_solved(self, num_nodes: int) -> None:
        """A solve covered the first ``num_nodes`` nodes: their closures are now its to keep."""
        self._newest = {s: e for s, e in self._newest.items() if e[0] >= num_nodes}

    def prediction(
        self,
        submap_id: int,
        node_id: int,
        nodes: Sequence[Node],
        travel: Callable[[int], float],
    ) -> tuple[F64, float] | None:
        """(node ``node_id`` in the submap's frame, metres travelled between it and the
        closure's node) from the submap's newest recent closure; None without one in the same
        trajectory (local SLAM relates only the nodes of one trajectory)."""
        held = self._newest.get(submap_id)
        if held is None:
            return None
        closed, relative = held
        a, b = nodes[closed], nodes[node_id]
        if a.trajectory != b.trajectory:
            return None
        moved = se2.between(a.local_pose, b.local_pose)
        return se2.compose(relative, moved), abs(travel(node_id) - travel(closed))
