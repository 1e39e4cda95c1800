"""Every scan's pose from the pose graph: its local pose moved by the local → global correction
of the neighbouring nodes, interpolated in time between them (scans that did not become nodes
follow the nodes around them)."""

from __future__ import annotations

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64, I64


def scan_poses_from_nodes(
    stamps: F64,
    local: F64,
    last_node: I64,
    node_stamps: F64,
    node_local: F64,
    node_global: F64,
    node_trajectory: I64 | None = None,
) -> F64:
    """``(N, 3)`` global poses of N scans. ``last_node[i]`` is the newest node at or before
    scan i (-1 before the first node); node arrays are ``(M,)`` / ``(M, 3)``. A scan after its
    trajectory's last node keeps that node's correction (``node_trajectory``: each node's
    trajectory; the next trajectory's local frame is another)."""
    if len(node_stamps) == 0:
        return local.copy()
    # Node by node (not as one batch), so each correction is computed exactly as for one pose.
    corr = np.array(
        [se2.compose(g, se2.inverse(loc)) for g, loc in zip(node_global, node_local, strict=True)]
    )
    m = len(node_stamps)
    prev = np.clip(last_node, 0, m - 1)
    nxt = np.where(last_node < 0, 0, np.clip(prev + 1, 0, m - 1))
    if node_trajectory is not None:
        nxt = np.where(node_trajectory[nxt] == node_trajectory[prev], nxt, prev)
    span = node_stamps[nxt] - node_stamps[prev]
    alpha = np.where(span > 0, (stamps - node_stamps[prev]) / np.where(span > 0, span, 1), 0.0)
    c = se2.interpolate(corr[prev], corr[nxt], np.clip(alpha, 0, 1))
    return se2.compose(c, local)
