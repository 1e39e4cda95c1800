"""Submaps of local SLAM and the pair of active submaps scans are inserted into.

Follows Cartographer's ``ActiveSubmaps2D``: a new submap is started whenever the newest one has
received ``num_range_data`` scans, every scan goes into both active submaps, and the older one
is finished (frozen, grid cropped to its observed cells) once it holds ``2 * num_range_data``
scans — i.e. when the newer one is half full. Scan matching uses the older (more complete) one.

A submap's grid is expressed directly in the local SLAM frame (axis aligned); ``local_pose`` is
``(x, y, 0)`` at the sensor origin of its first scan, which is the frame the pose graph uses.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter, RangeDataInserterOptions


class SubmapsOptions(BaseModel):
    """Cartographer's ``TRAJECTORY_BUILDER_2D.submaps`` defaults."""

    model_config = ConfigDict(extra="forbid")

    num_range_data: int = Field(90, ge=1)
    resolution: float = Field(0.05, gt=0.0)
    # Cells of the initial grid (it grows as needed); Cartographer also starts at 100 x 100.
    initial_num_cells: int = Field(100, ge=2)
    range_data_inserter: RangeDataInserterOptions = Field(default_factory=RangeDataInserterOptions)


class Submap:
    """One submap: its origin in the local frame, its grid and how many scans went in."""

    __slots__ = ("local_pose", "grid", "num_range_data", "finished", "index")

    def __init__(self, origin: F64, grid: ProbabilityGrid, index: int = 0) -> None:
        o = np.asarray(origin, dtype=np.float64)
        self.local_pose = np.array([o[0], o[1], 0.0])
        self.grid = grid
        self.num_range_data = 0
        self.finished = False
        self.index = index  # order of creation within its ActiveSubmaps

    def insert(
        self,
        inserter: RangeDataInserter,
        hits: F64,
        origin: F64,
        misses: F64 | None = None,
    ) -> None:
        if self.finished:
            raise RuntimeError(f"submap {self.index} is finished; it takes no more range data")
        inserter.insert(self.grid, hits, origin, misses)
        self.num_range_data += 1

    def finish(self) -> None:
        """Freeze and crop to the observed cells."""
        if not self.finished:
            self.grid = self.grid.cropped()
            self.finished = True


class ActiveSubmaps:
    """The (at most) two submaps currently receiving scans."""

    def __init__(self, options: SubmapsOptions | None = None) -> None:
        self.options = options or SubmapsOptions()
        self.inserter = RangeDataInserter(self.options.range_data_inserter)
        self.submaps: list[Submap] = []
        self.num_created = 0

    @property
    def matching_submap(self) -> Submap | None:
        """The submap new scans are matched against (the older active one)."""
        return self.submaps[0] if self.submaps else None

    def insert(self, hits: F64, origin: F64, misses: F64 | None = None) -> list[Submap]:
        """Insert a scan (points in the local frame, sensor origin) into both active submaps.

        Returns the submaps it went into (oldest first); the first may have just finished.
        """
        return self.insert_parts([(hits, origin, misses)])

    def insert_parts(self, parts: Sequence[tuple[F64, F64, F64 | None]]) -> list[Submap]:
        """Insert one scan made of parts ``(hits, origin, misses)``, each part's rays cast from
        its own origin (accumulated range data); counts as one scan, the last part's origin
        starts a new submap."""
        n = self.options.num_range_data
        if not self.submaps or self.submaps[-1].num_range_data == n:
            self._add_submap(np.asarray(parts[-1][1], dtype=np.float64)[:2])
        for submap in self.submaps:
            for hits, origin, misses in parts[:-1]:
                self.inserter.insert(submap.grid, hits, origin, misses)
            submap.insert(self.inserter, *parts[-1])
        inserted = list(self.submaps)
        if self.submaps[0].num_range_data == 2 * n:
            self.submaps[0].finish()
        return inserted

    def restart(self) -> None:
        """Finish the active submaps and start afresh with the next scan: after a gap in the
        log the pose is too uncertain to add to what was built before it."""
        for submap in self.submaps:
            if submap.num_range_data > 0:
                submap.finish()
        self.submaps = []

    def _add_submap(self, origin: F64) -> None:
        if len(self.submaps) >= 2:
            # The older one is finished by now (it received 2 * num_range_data); drop it.
            self.submaps.pop(0)
        grid = ProbabilityGrid.centered(
            self.options.resolution, origin, self.options.initial_num_cells
        )
        self.submaps.append(Submap(origin, grid, self.num_created))
        self.num_created += 1
