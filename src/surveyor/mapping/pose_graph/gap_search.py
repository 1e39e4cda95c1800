"""Loop-closure search after a gap in the log.

Across a gap (local_slam.gap_seconds) a node is tied to the ones before only by the prediction,
whose error grows with the distance predicted (pose_graph.gap_*_noise per metre). The first
nodes after it are searched against the finished submaps in a radius and a window widened by
three times that error, so the part after the gap can be put back where it belongs. Where
that error is beyond the ordinary loop-closure window (``max_window``), the ordinary searches
that follow could never put the part in place: the nodes after such a gap are searched this way
until the part is linked, as after a trajectory's start. The estimate
can sit nearer other submaps than its own, so the nodes share every submap in that radius
between them, nearest first, and their matches are kept only when several agree on the one rigid
motion that puts the part after the gap in place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

GAP_SUBMAPS_FACTOR = 4  # times max_submaps_per_node searched per node after a gap
# A new trajectory's start, relative to the graph, is unknown: searched as if after a gap this
# long (m), i.e. in every finished submap and at any heading, and tied to the node before it by
# an edge of next to no weight.
UNKNOWN_TRAVEL = 1e4
START_NODES_FACTOR = 10


@dataclass
class GapSearch:
    nodes: int  # nodes after a gap searched this way
    translation_noise: float  # m per metre predicted (pose_graph.gap_translation_noise)
    rotation_noise: float = 0.0  # rad per metre predicted across the last gap
    left: int = 0  # nodes still to search after the last gap
    distance: float = 0.0  # m predicted across the last gap
    searches: int = 0  # searches made this way
    count: int = 0  # gaps so far: the agreement group of the matches after the last one
    taken: int = 0  # nodes searched since the last gap
    first_node: int = 0  # the first node after the last gap
    # (linear m, angular rad) half-widths of the ordinary loop-closure search
    max_window: tuple[float, float] = (math.inf, math.inf)

    def gap(self, distance: float, rotation_noise: float) -> None:
        """A node after a gap across which ``distance`` m were predicted, the heading with a
        1σ error of ``rotation_noise`` rad per metre."""
        self.rotation_noise = rotation_noise
        self.distance = max(distance, 1.0)
        self.count += 1
        self.taken = 0
        # A trajectory's start, or a gap the ordinary window cannot cover, may take longer to
        # recognise: searched until linked, for at most START_NODES_FACTOR times as many nodes.
        self.left = self.nodes * (START_NODES_FACTOR if self.beyond_ordinary_window() else 1)

    def beyond_ordinary_window(self) -> bool:
        """Whether the gap's 3σ error exceeds the ordinary search's window."""
        lin, ang = self.max_window
        return (
            self.distance >= UNKNOWN_TRAVEL
            or 3.0 * self.position_error() > lin
            or 3.0 * self.rotation_noise * self.distance > ang
        )

    def take(self) -> bool:
        """Whether the node being added is one of those after a gap (counts it off)."""
        if self.left <= 0:
            return False
        self.left -= 1
        self.taken += 1
        return True

    def pick(self, candidates: NDArray[np.intp], per_node: int) -> NDArray[np.intp]:
        """The submaps the current node searches: ``per_node`` of ``candidates`` (nearest
        first) at a time, each node after the gap the next ones, round and round, so the
        nodes together cover all of them."""
        n = len(candidates)
        if n <= per_node:
            return candidates
        start = ((self.taken - 1) * per_node) % n
        return candidates[(start + np.arange(per_node)) % n]

    def position_error(self) -> float:
        """1σ position error after the gap (m): the distance error, plus the sideways error of
        a heading error growing along the way (rotation noise × d² / 2), which dominates over
        tens of metres."""
        d = self.distance
        return self.translation_noise * d + 0.5 * self.rotation_noise * d * d

    def radius(self, base: float) -> float:
        """Node–submap distance searched: ``base`` plus three times the gap's position error."""
        return base + 3.0 * self.position_error()

    def window(self, linear: float, angular: float) -> tuple[float, float]:
        """The (linear, angular) half-widths ``linear``, ``angular`` widened the same way."""
        return (
            linear + 3.0 * self.position_error(),
            min(math.pi, angular + 3.0 * self.rotation_noise * self.distance),
        )
