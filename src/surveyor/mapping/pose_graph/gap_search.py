"""Loop-closure search after a gap in the log.

Across a gap (local_slam.gap_seconds) a node is tied to the ones before only by the prediction,
whose error grows with the distance predicted (pose_graph.gap_*_noise per metre). The first
nodes after it are searched against the finished submaps in a radius and a window widened by
three times that error, so the part after the gap can be put back where it belongs; the usual
agreement test still decides which matches are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

GAP_SUBMAPS_FACTOR = 4  # times max_submaps_per_node searched per node after a gap


@dataclass
class GapSearch:
    nodes: int  # nodes after a gap searched this way
    translation_noise: float  # m per metre predicted (pose_graph.gap_translation_noise)
    rotation_noise: float  # rad per metre predicted (pose_graph.gap_rotation_noise)
    left: int = 0  # nodes still to search after the last gap
    distance: float = 0.0  # m predicted across the last gap
    searches: int = 0  # searches made this way

    def gap(self, distance: float) -> None:
        """A node after a gap across which ``distance`` m were predicted."""
        self.left = self.nodes
        self.distance = max(distance, 1.0)

    def take(self) -> bool:
        """Whether the node being added is one of those after a gap (counts it off)."""
        if self.left <= 0:
            return False
        self.left -= 1
        return True

    def radius(self, base: float) -> float:
        """Node–submap distance searched: ``base`` plus three times the gap's position error."""
        return base + 3.0 * self.translation_noise * self.distance

    def window(self, linear: float, angular: float) -> tuple[float, float]:
        """The (linear, angular) half-widths ``linear``, ``angular`` widened the same way."""
        return (
            linear + 3.0 * self.translation_noise * self.distance,
            min(math.pi, angular + 3.0 * self.rotation_noise * self.distance),
        )
