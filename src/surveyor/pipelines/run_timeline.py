"""A light recorder of a mapping run over time: per-scan cost, resident memory, map size.

Every ``every`` scans it takes one sample: scans matched, log seconds, wall and CPU seconds
since the start, the resident set size, the graph's counts and the bytes the map holds (submap
grids, the loop-closure matchers' precomputed grids, the nodes' points and scans, the scans kept
for the refinement). The report carries it as columns (``report.json``'s ``timeline``), so the
per-scan cost over a long run and whether memory grows with the map, and only with it, can be
read off afterwards. A sample costs a few array ``nbytes`` sums (the append-only lists are
summed incrementally), far below one scan's matching.
"""

from __future__ import annotations

import os
import resource
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from surveyor.mapping.map_builder import MapBuilder

DEFAULT_EVERY = 100  # scans between samples

T = TypeVar("T")

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def resident_bytes() -> int:
    """The process's resident set size now (Linux ``/proc``), else its peak so far."""
    try:
        with open("/proc/self/statm", "rb") as f:
            return int(f.read().split()[1]) * _PAGE
    except (OSError, IndexError, ValueError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(peak) * 1024  # kB on Linux


class _AppendOnlyBytes:
    """Running sum of ``nbytes`` over a list that only grows (items never change size)."""

    def __init__(self) -> None:
        self.count = 0
        self.total = 0

    def update(self, items: Sequence[T], nbytes: Callable[[T], int]) -> int:
        for item in items[self.count :]:
            self.total += nbytes(item)
        self.count = len(items)
        return self.total


class RunTimeline:
    """Samples a :class:`MapBuilder` every ``every`` scans (0: never); call it with (scans,
    log seconds) after each scan."""

    COLUMNS = (
        "scans",
        "log_seconds",
        "wall_seconds",
        "cpu_seconds",
        "rss_bytes",
        "nodes",
        "submaps",
        "constraints",
        "optimization_seconds",
        "loop_closure_searches",
        "submap_grid_bytes",
        "matcher_grid_bytes",
        "node_bytes",
        "scan_bytes",
    )

    def __init__(self, builder: MapBuilder | None = None, every: int = DEFAULT_EVERY) -> None:
        self.builder = builder
        self.every = max(0, int(every))
        self.rows: list[tuple[float, ...]] = []
        self._wall0 = time.perf_counter()
        self._cpu0 = time.process_time()
        self._nodes = _AppendOnlyBytes()
        self._node_scans = _AppendOnlyBytes()
        self._scan_hits = _AppendOnlyBytes()
        self._last = 0
        self.finish_wall_seconds: float | None = None  # at the end of the final phase
        self.finish_rss_bytes: int | None = None

    def __call__(self, scans: int, log_seconds: float) -> None:
        if self.every and scans - self._last >= self.every:
            self.sample(scans, log_seconds)

    def sample(self, scans: int, log_seconds: float) -> None:
        self._last = scans
        wall = time.perf_counter() - self._wall0
        cpu = time.process_time() - self._cpu0
        self.rows.append((scans, log_seconds, wall, cpu, resident_bytes(), *self._map_sizes()))

    def sample_end(self) -> None:
        """The last sample: every scan matched (after the builder's ``drain``)."""
        if self.every and self.builder is not None:
            st = self.builder.scan_stamps
            self.sample(len(self.builder.scan_mounts), st[-1] - st[0] if st else 0.0)

    def finished(self) -> None:
        """The end of the final optimization, refinement and rendering (no scans matched)."""
        self.finish_wall_seconds = time.perf_counter() - self._wall0
        self.finish_rss_bytes = resident_bytes()

    def _map_sizes(self) -> tuple[float, ...]:
        b = self.builder
        if b is None:
            return (0,) * 9
        g = b.graph
        grids = sum(e.submap.grid.values.nbytes for e in g.submaps)
        matchers = sum(m.grids.levels.nbytes for m in g.builder._matchers.values())
        nodes = self._nodes.update(g.nodes, lambda n: n.loop_points.nbytes)
        scans = self._node_scans.update(b.node_scans, lambda r: r.hits.nbytes + r.misses.nbytes)
        scans += self._scan_hits.update(b.scan_hits, lambda h: h.nbytes)
        return (
            len(g.nodes),
            len(g.submaps),
            len(g.constraints),
            float(sum(g.optimization_seconds)),
            g.builder.searched,
            grids,
            matchers,
            nodes,
            scans,
        )

    def to_report(self) -> dict[str, object] | None:
        """Columns (one list per quantity, one entry per sample) for ``report.json``; None
        when not recording."""
        if not self.every:
            return None
        cols = {name: [row[k] for row in self.rows] for k, name in enumerate(self.COLUMNS)}
        return {
            "every_scans": self.every,
            "finish_wall_seconds": self.finish_wall_seconds,
            "finish_rss_bytes": self.finish_rss_bytes,
            **cols,
        }
