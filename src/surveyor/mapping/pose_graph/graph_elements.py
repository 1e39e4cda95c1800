"""What the 2D pose graph is made of: nodes (scans), submaps and the constraints between them.

Frames: a node has a *local* pose (from local SLAM) and a *global* pose (optimized); a
submap's global pose is the frame of its grid. A constraint says where a node sits in a
submap's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from surveyor.core.arrays import F64
from surveyor.mapping.submaps import Submap


@dataclass(slots=True)
class Node:
    stamp: float
    local_pose: F64
    global_pose: F64
    loop_points: F64  # returns thinned for loop-closure search (tracking frame)
    odometry: F64 | None  # odometry pose at the node's time, if any
    # First node after a gap in the log: the metres estimated travelled across it (0: no gap).
    # Its tie to the node before is weak, in proportion.
    gap_travel: float = 0.0
    # And the 1σ heading error per metre of the prediction across that gap (rad/m).
    gap_rotation_noise: float = 0.0
    trajectory: int = 0  # which trajectory of the graph (0: the first)
    frozen: bool = False  # loaded from a saved state and held fixed


@dataclass(slots=True)
class SubmapEntry:
    submap: Submap
    global_pose: F64
    node_ids: list[int] = field(default_factory=list)
    frozen: bool = False  # loaded from a saved state and held fixed


@dataclass(slots=True)
class Constraint:
    submap_id: int
    node_id: int
    relative: F64  # node in the submap frame
    translation_weight: float
    rotation_weight: float
    loop_closure: bool
    score: float = float("nan")


@dataclass(slots=True)
class TrajectoryLink:
    """A trajectory after the first: started with its pose relative to the graph unknown, and
    linked in by agreeing matches of its first nodes against the finished submaps."""

    trajectory: int
    first_node: int
    start_stamp: float
    linked_node: int | None = None  # the node whose match completed the agreeing group
    linked_stamp: float | None = None
    searches: int = 0  # wide searches until then (while unlinked: the count at the start)
