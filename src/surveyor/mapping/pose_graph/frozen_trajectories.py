"""The trajectories of a saved mapping state put into a pose graph, held fixed.

``surveyor map LOG --add-to DIR`` maps LOG as a new trajectory into DIR's map: DIR's submaps
(finished) and nodes, with their constraints, go into the graph first and stay where they were
optimized; the new trajectory's start is unknown and is found by the search in every finished
submap (:mod:`surveyor.mapping.pose_graph.pose_graph_2d`).
"""

from __future__ import annotations

import numpy as np

from surveyor.mapping.map_state import MapState
from surveyor.mapping.pose_graph.graph_elements import Constraint, Node
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph
from surveyor.mapping.submaps import Submap


def add_frozen(graph: PoseGraph, state: MapState, hold: bool = True) -> None:
    """``state``'s submaps, nodes and constraints into the empty ``graph``: held fixed, or
    (``hold`` false: a stopped run resumed) optimized with what comes next."""
    if graph.nodes or graph.submaps:
        raise ValueError("frozen trajectories go into an empty pose graph")
    for k, fs in enumerate(state.submaps):
        sub = Submap(fs.local_pose[:2], fs.grid, index=k)
        sub.finished = True  # grids were saved cropped
        graph.add_saved_submap(sub, fs.global_pose, hold)
    n = len(state.node_stamp)
    traj = np.zeros(n, np.int64) if state.node_trajectory is None else state.node_trajectory
    local = state.node_local_pose
    for i in range(n):
        step = float(np.hypot(*(local[i, :2] - local[max(i - 1, 0), :2])))
        graph.distances.add_node(step)
        graph.nodes.append(
            Node(
                float(state.node_stamp[i]),
                local[i].copy(),
                state.node_global_pose[i].copy(),
                state.node_points[i],
                None,
                trajectory=int(traj[i]),
                frozen=hold,
            )
        )
    c = state.constraints
    for s, nid, rel, w, loop in zip(
        c["submap"], c["node"], c["relative"], c["weights"], c["loop_closure"], strict=True
    ):
        graph.constraints.append(
            Constraint(
                int(s), int(nid), np.asarray(rel).copy(), float(w[0]), float(w[1]), bool(loop)
            )
        )
        if not loop:
            graph.submaps[int(s)].node_ids.append(int(nid))
    graph.frozen_trajectories = int(traj.max()) + 1 if n else 0
    graph.trajectory = graph.frozen_trajectories - 1
