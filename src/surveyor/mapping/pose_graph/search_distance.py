"""How far apart a node and a submap are in the pose graph, for sizing loop-closure searches.

Cartographer searches every loop-closure candidate in the same ±7 m / ±30° window, sized for the
first revisit after a long loop. Most candidates are nothing like that: the node was just tied to
the submap by a loop closure a few metres back, or the submap was built a few metres ago, and the
optimized poses already place the scan within decimetres. The window a search needs is the drift
the relative estimate can have accumulated since the two were last tied together, and that grows
with the distance travelled between them along the graph.

The graph here: the trajectory as a chain of nodes (edge cost = distance travelled between them),
plus a zero-cost edge between a node and the middle node of a submap for every loop closure that
has been through an optimization (the optimized poses honour it). A submap is "at" its middle
node: its members relate to its grid precisely, but drift between consecutive submaps must still
add up along the chain, so a submap cannot be a free hub for all its members. Distances are the
shortest paths from every submap's middle node (scipy's Dijkstra, cut off where the window stops
growing), refreshed after each optimization and when a submap finishes.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from surveyor.core.arrays import F64


class SearchWindowOptions(BaseModel):
    """Loop-closure search window as a function of graph distance ``d`` (metres travelled).

    ``linear = min(max, min_linear + linear_per_meter·d)``, likewise for the angle; the maxima
    are the branch-and-bound matcher's own windows. ``adaptive=False`` always uses the maxima
    (Cartographer).
    """

    model_config = ConfigDict(extra="forbid")

    adaptive: bool = True
    min_linear: float = Field(1.0, gt=0.0)
    linear_per_meter: float = Field(0.1, ge=0.0)
    min_angular: float = Field(math.radians(10.0), gt=0.0)
    angular_per_meter: float = Field(math.radians(0.5), ge=0.0)


def window_for(
    distance: float, options: SearchWindowOptions, max_linear: float, max_angular: float
) -> tuple[float, float]:
    """(linear, angular) half-widths for a candidate ``distance`` metres away in the graph."""
    if not options.adaptive or not math.isfinite(distance):
        return max_linear, max_angular
    lin = min(max_linear, options.min_linear + options.linear_per_meter * distance)
    ang = min(max_angular, options.min_angular + options.angular_per_meter * distance)
    return lin, ang


def saturation_distance(
    options: SearchWindowOptions, max_linear: float, max_angular: float
) -> float:
    """Graph distance from which both windows are at their maxima (searching farther is moot)."""
    d = 0.0
    if options.linear_per_meter > 0:
        d = max(d, (max_linear - options.min_linear) / options.linear_per_meter)
    if options.angular_per_meter > 0:
        d = max(d, (max_angular - options.min_angular) / options.angular_per_meter)
    return max(d, 0.0)


class GraphDistances:
    """Cached node ↔ submap graph distances (see the module docstring)."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self._travel: list[float] = []
        # submap → (distances from its middle node to every node known then, nodes known)
        self._rows: dict[int, tuple[F64, int]] = {}
        # submap → (the graph of the last full refresh, its middle node, nodes then): rows not
        # asked for yet
        self._pending: dict[int, tuple[csr_matrix, int, int]] = {}

    def add_node(self, step: float) -> None:
        """Append the next node, ``step`` metres after the previous one."""
        self._travel.append((self._travel[-1] if self._travel else 0.0) + step)

    def travel(self, node: int) -> float:
        return self._travel[node]

    def refresh(
        self,
        submap_anchor: dict[int, int],
        ties: list[tuple[int, int]],
        only: list[int] | None = None,
    ) -> None:
        """Recompute: ``submap_anchor`` maps submap → its middle node, ``ties`` are (node,
        submap) loop closures the current poses honour. ``only``: just these submaps' rows (a
        submap that just finished), keeping the others — they stay valid until ties change.

        A full refresh only keeps the graph: each submap's row is computed from it the first
        time a search asks (a long run has hundreds of submaps, and a periodic solve's refresh
        of them all cost more than the solve); the answer is the same as computing it here."""
        n = len(self._travel)
        sids = sorted(submap_anchor) if only is None else [s for s in only if s in submap_anchor]
        if only is None:
            self._rows = {}
            self._pending = {}
        if n == 0 or not sids:
            return
        g = self._graph(n, submap_anchor, ties)
        if only is None:
            self._pending = {s: (g, submap_anchor[s], n) for s in sids}
            return
        for s in sids:
            self._pending.pop(s, None)
            self._rows[s] = (self._row(g, submap_anchor[s]), n)

    def _graph(
        self, n: int, submap_anchor: dict[int, int], ties: list[tuple[int, int]]
    ) -> csr_matrix:
        """The travel chain of the first ``n`` nodes plus the honoured ties, as a sparse graph."""
        t = np.asarray(self._travel[:n])
        # Zero-cost edges need a positive weight in a sparse graph: use a negligible one.
        steps = np.maximum(np.diff(t), 1e-9)
        rows = [np.arange(n - 1)]
        cols = [np.arange(1, n)]
        wts = [steps]
        tie = np.array(
            [(nd, submap_anchor[s]) for nd, s in ties if s in submap_anchor and nd < n],
            dtype=np.int64,
        ).reshape(-1, 2)
        if len(tie):
            rows.append(tie[:, 0])
            cols.append(tie[:, 1])
            wts.append(np.full(len(tie), 1e-9))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        # A sparse matrix sums duplicate entries; a tie parallel to a chain step must win instead.
        lo, hi = np.minimum(r, c), np.maximum(r, c)
        order = np.lexsort((w, hi, lo))
        lo, hi, w = lo[order], hi[order], w[order]
        first = np.ones(len(lo), dtype=bool)
        first[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
        return coo_matrix((w[first], (lo[first], hi[first])), shape=(n, n)).tocsr()

    def _row(self, g: csr_matrix, anchor: int) -> F64:
        return dijkstra(g, directed=False, indices=[anchor], limit=self.limit)[0]

    def _entry(self, submap: int) -> tuple[F64, int] | None:
        entry = self._rows.get(submap)
        if entry is None and submap in self._pending:
            g, anchor, n = self._pending.pop(submap)
            entry = self._rows[submap] = (self._row(g, anchor), n)
        return entry

    def distance(self, node: int, submap: int, anchor: int) -> float:
        """Graph distance between ``node`` and ``submap`` (whose middle node is ``anchor``)."""
        t = self._travel
        direct = abs(t[node] - t[anchor])
        entry = self._entry(submap)
        if entry is None:
            return direct
        dist, known = entry
        if node < known:
            return min(direct, float(dist[node]))
        # Nodes added since the refresh: only the chain leads to them.
        via = float(dist[known - 1]) + t[node] - t[known - 1]
        return min(direct, via)
