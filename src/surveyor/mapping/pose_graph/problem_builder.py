"""The sparse pose adjustment problem of a 2D pose graph.

Poses are the submaps' then the nodes' global poses (the first submap fixed). Residual blocks:
every constraint (loop closures robust with a Huber loss), the local-SLAM motion between
consecutive nodes, and, where both nodes have odometry, their odometry motion, left out where it
disagrees with local SLAM's by more than the gate (Cartographer's optimization problem, with
that gate added).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from surveyor.core import se2
from surveyor.mapping.pose_graph.graph_elements import Constraint, Node, SubmapEntry
from surveyor.mapping.pose_graph.spa_solver import SpaProblem


class ProblemWeights(Protocol):
    """The settings :func:`build_problem` reads (``PoseGraphOptions`` has them, documented)."""

    huber_scale: float
    local_slam_pose_translation_weight: float
    local_slam_pose_rotation_weight: float
    odometry_translation_weight: float
    odometry_rotation_weight: float
    odometry_gate_translation: float
    odometry_gate_rotation: float
    gap_translation_noise: float
    gap_rotation_noise: float


def build_problem(
    submaps: Sequence[SubmapEntry],
    nodes: Sequence[Node],
    constraints: Sequence[Constraint],
    o: ProblemWeights,
    free_from_node: int | None = None,
) -> tuple[SpaProblem, int | None]:
    """The problem over the graph's current global poses, and how many odometry constraints the
    gate left out (``None`` when no consecutive nodes both have odometry, or odometry is off).
    With ``free_from_node`` only the nodes from that id on, and the submaps holding one of them,
    move; the rest is held where it is."""
    n_sub = len(submaps)
    gated: int | None = None
    poses = np.vstack(
        [np.array([s.global_pose for s in submaps]).reshape(-1, 3)]
        + [np.array([n.global_pose for n in nodes]).reshape(-1, 3)]
    )
    c = constraints
    i = [x.submap_id for x in c]
    j = [n_sub + x.node_id for x in c]
    z = [x.relative for x in c]
    tw = [x.translation_weight for x in c]
    rw = [x.rotation_weight for x in c]
    hub = [o.huber_scale if x.loop_closure else 0.0 for x in c]
    # Consecutive nodes: local SLAM motion and odometry motion.
    m = len(nodes) - 1
    parts_i = [np.asarray(i, dtype=np.int64)]
    parts_j = [np.asarray(j, dtype=np.int64)]
    parts_z = [np.asarray(z, dtype=np.float64).reshape(-1, 3)]
    parts_tw, parts_rw = [np.asarray(tw)], [np.asarray(rw)]
    parts_h = [np.asarray(hub)]
    if m > 0:
        local = np.array([n.local_pose for n in nodes])
        seq = np.arange(m, dtype=np.int64) + n_sub
        parts_i.append(seq)
        parts_j.append(seq + 1)
        parts_z.append(se2.between(local[:-1], local[1:]))
        travel = np.array([n.gap_travel for n in nodes[1:]])  # > 0: the node follows a gap
        turn_noise = np.array([n.gap_rotation_noise or o.gap_rotation_noise for n in nodes[1:]])
        tw_local, rw_local = _local_weights(travel, turn_noise, parts_z[1], o)
        parts_tw.append(tw_local)
        parts_rw.append(rw_local)
        parts_h.append(np.zeros(m))
        has = np.array([n.odometry is not None for n in nodes])
        # Across a gap the local edge already carries the odometry's motion, weakly.
        both = np.flatnonzero(has[:-1] & has[1:] & (travel <= 0))
        use_odometry = o.odometry_translation_weight > 0 or o.odometry_rotation_weight > 0
        if len(both) and use_odometry:
            odo = np.array([n.odometry if n.odometry is not None else np.zeros(3) for n in nodes])
            z_odo = se2.between(odo[both], odo[both + 1])
            diff = se2.between(parts_z[1][both], z_odo)
            ok = (np.hypot(diff[:, 0], diff[:, 1]) <= o.odometry_gate_translation) & (
                np.abs(diff[:, 2]) <= o.odometry_gate_rotation
            )
            gated = int(len(both) - ok.sum())
            both, z_odo = both[ok], z_odo[ok]
            parts_i.append(seq[both])
            parts_j.append(seq[both] + 1)
            parts_z.append(z_odo)
            parts_tw.append(np.full(len(both), o.odometry_translation_weight))
            parts_rw.append(np.full(len(both), o.odometry_rotation_weight))
            parts_h.append(np.zeros(len(both)))
    # Frozen submaps and nodes (a saved state added to) are held; else the first submap.
    fixed = np.array([s.frozen for s in submaps] + [n.frozen for n in nodes], dtype=bool)
    if free_from_node is not None:
        fixed[:n_sub] |= [not s.node_ids or max(s.node_ids) < free_from_node for s in submaps]
        fixed[n_sub : n_sub + min(free_from_node, len(nodes))] = True
    if n_sub and not fixed.any():
        fixed[0] = True
    g = SpaProblem(
        poses,
        np.concatenate(parts_i),
        np.concatenate(parts_j),
        np.concatenate(parts_z),
        SpaProblem.diagonal_sqrt_info(np.concatenate(parts_tw), np.concatenate(parts_rw)),
        np.concatenate(parts_h),
        fixed,
    )
    return g, gated


def _local_weights(
    travel: np.ndarray, turn_noise: np.ndarray, motion: np.ndarray, o: ProblemWeights
) -> tuple[np.ndarray, np.ndarray]:
    """√information of the local-SLAM edges between consecutive nodes: the configured weights,
    except into a node after a gap, whose edge is only the prediction across the gap: its
    1σ grows with the distance travelled across it (gap_translation_noise and the node's
    ``turn_noise`` per metre, at least one)."""
    m = len(travel)
    tw = np.full(m, o.local_slam_pose_translation_weight)
    rw = np.full(m, o.local_slam_pose_rotation_weight)
    gap = np.flatnonzero(travel > 0)
    if len(gap):
        dist = np.maximum(np.maximum(np.hypot(motion[gap, 0], motion[gap, 1]), travel[gap]), 1.0)
        tw[gap] = 1.0 / (o.gap_translation_noise * dist)
        rw[gap] = 1.0 / (turn_noise[gap] * dist)
    return tw, rw
