"""Loop closures accepted only in agreeing groups (ours, like SLAM Toolbox's chains).

Each candidate says how far the node's estimate is off (its correction). A wrong match in a
look-alike place gives a random correction within the search window; true matches of nearby
nodes in one group (by default against the same submap) agree on it. Candidates wait until
those of ``min_agreeing`` different nodes agree within the tolerances (one scan matched in
overlapping submaps is one piece of evidence, not several), and are then accepted together.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.pose_graph.graph_elements import Constraint


@dataclass
class ClosureAgreement:
    min_agreeing: int  # candidates that must agree (1 = accept every one)
    translation: float  # m within which corrections agree
    rotation: float  # rad within which corrections agree
    pending: dict[Hashable, list[tuple[Constraint, F64]]] = field(default_factory=dict)

    def offer(self, key: Hashable, c: Constraint, correction: F64) -> list[Constraint]:
        """The candidates accepted now (``c`` and those of its group agreeing with it), or
        none: ``c`` then waits in its group."""
        pending = self.pending.setdefault(key, [])
        agree = [
            k
            for k, (_, corr) in enumerate(pending)
            if np.hypot(*(corr[:2] - correction[:2])) <= self.translation
            and abs(se2.wrap_angle(corr[2] - correction[2])) <= self.rotation
        ]
        nodes = {c.node_id, *(pending[k][0].node_id for k in agree)}
        if len(nodes) < self.min_agreeing:
            pending.append((c, correction))
            return []
        accepted = [pending.pop(k)[0] for k in sorted(agree, reverse=True)]
        return [*accepted, c]
