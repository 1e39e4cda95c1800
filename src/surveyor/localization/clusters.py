"""The particle histogram (nav2's pf kd-tree bins), its clusters and the pose estimate.

Bins are 0.5 m × 0.5 m × 10° as nav2's ``pf_kdtree``; a cluster is a set of occupied bins
connected through any of their 26 neighbours (nav2's ``pf_kdtree_cluster``), the heading
wrapping around (nav2 does not wrap, so it splits a cluster that straddles ±180°).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from surveyor.core.arrays import F64, I64

BIN_XY = 0.5  # m
BIN_YAW = math.radians(10.0)
_N_YAW = round(2 * math.pi / BIN_YAW)  # 36 heading bins
# half of the 26 neighbour offsets (the graph is undirected)
_OFFSETS = np.array(
    [
        (dx, dy, da)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for da in (-1, 0, 1)
        if (dx, dy, da) > (0, 0, 0)
    ],
    dtype=np.int64,
)


def bin_keys(poses: F64) -> I64:
    """``(N, 3)`` integer bins: ⌊x/0.5⌋, ⌊y/0.5⌋ and the heading bin 0..35."""
    p = np.asarray(poses, dtype=np.float64)
    k = np.empty((len(p), 3), dtype=np.int64)
    k[:, :2] = np.floor(p[:, :2] / BIN_XY)
    yaw = np.mod(p[:, 2] + math.pi, 2 * math.pi)
    k[:, 2] = np.minimum((yaw / BIN_YAW).astype(np.int64), _N_YAW - 1)
    return k


def _encode(keys: I64, lo: I64, span_y: int) -> I64:
    return ((keys[:, 0] - lo[0]) * span_y + (keys[:, 1] - lo[1])) * _N_YAW + keys[:, 2]


def bin_codes(poses: F64) -> I64:
    """One integer per occupied bin (equal codes, same bin)."""
    k = bin_keys(poses)
    if len(k) == 0:
        return np.empty(0, dtype=np.int64)
    lo = k.min(axis=0)
    return _encode(k, lo, int(k[:, 1].max() - lo[1]) + 1)


def cluster_labels(poses: F64) -> tuple[I64, int]:
    """Each particle's cluster label and the number of clusters."""
    k = bin_keys(poses)
    if len(k) == 0:
        return np.empty(0, dtype=np.int64), 0
    lo = k.min(axis=0) - 1  # a margin of one bin keeps the neighbours' codes unique
    span_y = int(k[:, 1].max() - lo[1]) + 2
    uniq, inverse = np.unique(_encode(k, lo, span_y), return_inverse=True)
    ub = np.column_stack(
        [uniq // (span_y * _N_YAW) + lo[0], (uniq // _N_YAW) % span_y + lo[1], uniq % _N_YAW]
    )
    rows, cols = [], []
    idx = np.arange(len(uniq))
    for off in _OFFSETS:
        nb = ub + off
        nb[:, 2] %= _N_YAW
        code = _encode(nb, lo, span_y)
        pos = np.minimum(np.searchsorted(uniq, code), len(uniq) - 1)
        hit = uniq[pos] == code
        rows.append(idx[hit])
        cols.append(pos[hit])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(len(uniq), len(uniq)))
    n, labels = connected_components(graph, directed=False)
    return labels[inverse].astype(np.int64), int(n)


@dataclass(frozen=True, slots=True)
class Cluster:
    weight: float  # total weight of its particles
    mean: F64  # (3,) weighted mean, circular for the heading
    cov: F64  # (3, 3) weighted covariance (heading deviations wrapped about the mean)
    count: int  # particles


def weighted_pose_stats(poses: F64, weights: F64) -> tuple[F64, F64]:
    """Weighted mean (circular mean of the heading) and covariance of poses."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    p = np.asarray(poses, dtype=np.float64)
    yaw = math.atan2(float(w @ np.sin(p[:, 2])), float(w @ np.cos(p[:, 2])))
    mean = np.array([float(w @ p[:, 0]), float(w @ p[:, 1]), yaw])
    d = p - mean
    d[:, 2] = np.mod(d[:, 2] + math.pi, 2 * math.pi) - math.pi
    cov = (d * w[:, None]).T @ d
    return mean, 0.5 * (cov + cov.T)


def clusters(poses: F64, weights: F64) -> list[Cluster]:
    """Every cluster of the histogram, heaviest first."""
    labels, n = cluster_labels(poses)
    w = np.asarray(weights, dtype=np.float64)
    totals = np.bincount(labels, weights=w, minlength=n)
    out = []
    for c in np.argsort(-totals):
        sel = labels == c
        if totals[c] > 0.0:
            mean, cov = weighted_pose_stats(poses[sel], w[sel])
        else:
            mean, cov = weighted_pose_stats(poses[sel], np.ones(int(sel.sum())))
        out.append(Cluster(float(totals[c]), mean, cov, int(sel.sum())))
    return out


def best_cluster(poses: F64, weights: F64) -> Cluster:
    """The cluster with the largest total weight (nav2's published hypothesis)."""
    labels, n = cluster_labels(poses)
    w = np.asarray(weights, dtype=np.float64)
    c = int(np.argmax(np.bincount(labels, weights=w, minlength=n)))
    sel = labels == c
    ws = w[sel] if w[sel].sum() > 0 else np.ones(int(sel.sum()))
    mean, cov = weighted_pose_stats(poses[sel], ws)
    return Cluster(float(w[sel].sum()), mean, cov, int(sel.sum()))
