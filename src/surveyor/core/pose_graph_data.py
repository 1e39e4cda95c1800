"""Plain pose-graph containers (numpy arrays, no behaviour) shared by g2o I/O and the solvers.

Edges refer to vertices by their *ids* (as in g2o files), not by row index; ``index_of`` maps
ids to rows. Information matrices are full symmetric matrices in the g2o order of the
measurement: ``(dx, dy, dtheta)`` in 2D, ``(dx, dy, dz, dqx, dqy, dqz)`` in 3D (the rotation
block is w.r.t. the quaternion vector part, exactly as g2o stores it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core.arrays import F64, I64


def _index_of(ids: I64, query: ArrayLike) -> I64:
    """Rows of ``query`` ids in ``ids``; raises ``KeyError`` naming the first unknown id."""
    q = np.asarray(query, dtype=np.int64)
    if len(ids) == 0:
        if q.size:
            raise KeyError(f"unknown vertex id {int(q.reshape(-1)[0])}")
        return np.zeros(q.shape, dtype=np.int64)
    order = np.argsort(ids, kind="stable")
    rows = order[np.clip(np.searchsorted(ids[order], q), 0, len(ids) - 1)]
    bad = ids[rows] != q
    if np.any(bad):
        raise KeyError(f"unknown vertex id {int(q[bad].reshape(-1)[0])}")
    return rows


@dataclass(slots=True)
class PoseGraphFile:
    ids: I64  # (N,)
    poses: F64  # (N, 3) x y theta: the initial guess
    edge_i: I64  # (M,) vertex ids
    edge_j: I64  # (M,)
    measurements: F64  # (M, 3) pose of j in i's frame
    information: F64  # (M, 3, 3)
    fixed: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # vertex ids
    guess_from_edges: bool = False  # True when the file held no vertices (see io/g2o.py)

    @property
    def num_vertices(self) -> int:
        return len(self.ids)

    @property
    def num_edges(self) -> int:
        return len(self.edge_i)

    def index_of(self, ids: ArrayLike) -> I64:
        return _index_of(self.ids, ids)


@dataclass(slots=True)
class PoseGraph3D:
    ids: I64  # (N,)
    positions: F64  # (N, 3)
    quats: F64  # (N, 4) x y z w
    edge_i: I64  # (M,)
    edge_j: I64  # (M,)
    meas_positions: F64  # (M, 3) translation of j in i's frame
    meas_quats: F64  # (M, 4) x y z w rotation of j in i's frame
    information: F64  # (M, 6, 6)
    fixed: I64 = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    guess_from_edges: bool = False

    @property
    def num_vertices(self) -> int:
        return len(self.ids)

    @property
    def num_edges(self) -> int:
        return len(self.edge_i)

    def index_of(self, ids: ArrayLike) -> I64:
        return _index_of(self.ids, ids)
