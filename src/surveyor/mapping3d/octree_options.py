"""Options of the occupancy octree: OctoMap's parameters and defaults (``OcTree``)."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator


def logodds(p: float) -> float:
    """log(p / (1 - p)): the value an octree cell stores for probability ``p``."""
    return math.log(p / (1.0 - p))


class OctreeOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    resolution: float = Field(
        0.1,
        gt=0.0,
        description="Edge of a finest cell (m); the tree covers 65536 cells per axis, so "
        "±3276.8 m at 0.1 m. OctoMap has no default; 0.1 m is what its examples use.",
    )
    prob_hit: float = Field(
        0.7,
        gt=0.5,
        lt=1.0,
        description="Probability that a cell holding a scan's endpoint is occupied: its "
        "log-odds is added to that cell once per scan (OctoMap's probHit).",
    )
    prob_miss: float = Field(
        0.4,
        gt=0.0,
        lt=0.5,
        description="Probability that a cell a ray passes through is occupied: its log-odds "
        "(negative) is added to each cell crossed, once per scan (OctoMap's probMiss).",
    )
    clamping_min: float = Field(
        0.1192,
        gt=0.0,
        lt=1.0,
        description="Lowest probability a cell keeps (OctoMap's clampingThresMin): a cell "
        "seen free many times can still turn occupied after a few hits, and equal clamped "
        "neighbours let the tree prune.",
    )
    clamping_max: float = Field(
        0.971,
        gt=0.0,
        lt=1.0,
        description="Highest probability a cell keeps (OctoMap's clampingThresMax), so a "
        "moved obstacle is cleared after a few misses.",
    )
    occupancy_threshold: float = Field(
        0.5,
        gt=0.0,
        lt=1.0,
        description="A cell whose probability is at or above this is occupied, below it "
        "free (OctoMap's occupancyThres); cells never observed are unknown.",
    )
    max_range: float = Field(
        -1.0,
        description="Longest ray inserted (m); -1 means no limit. A point farther away "
        "clears free space up to this range and marks no cell occupied (OctoMap's maxrange).",
    )

    @model_validator(mode="after")
    def _ordered(self) -> OctreeOptions:
        if not self.clamping_min < self.occupancy_threshold < self.clamping_max:
            raise ValueError("need clamping_min < occupancy_threshold < clamping_max")
        if self.max_range == 0.0 or (self.max_range < 0.0 and self.max_range != -1.0):
            raise ValueError("max_range is a positive range in m, or -1 for none")
        return self
