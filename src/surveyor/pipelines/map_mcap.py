"""The viewing products of a mapping run: ``map.png`` with the trajectory, axes and a scale bar,
and ``run.mcap`` for Foxglove / ``ros2 bag``. Shared by graph SLAM
(:mod:`~surveyor.pipelines.map_job`) and the comparison baselines
(:mod:`~surveyor.pipelines.baseline_map_job`), so every ``surveyor map`` method writes them alike.

``run.mcap`` (ROS 2 CDR, standard schemas, by :class:`~surveyor.io.ros2_mcap_writer.
Ros2McapWriter`):

=================  ===========================  ==============================================
topic              type                         what
=================  ===========================  ==============================================
``/map``           ``nav_msgs/OccupancyGrid``   the final map, once, at the first scan (latched)
``/tf_static``     ``tf2_msgs/TFMessage``       tracking frame → scanner (the mount at the first
                                                scan), once
``/trajectory``    ``nav_msgs/Path``            the final trajectory (tracking frame in the map),
                                                once, at the first scan
``/tf``            ``tf2_msgs/TFMessage``       map → tracking frame at every scan, final poses
``/scan``          ``sensor_msgs/LaserScan``    every scan the trajectory has a pose for
=================  ===========================  ==============================================
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.arrays import F64
from surveyor.core.messages import LaserScan, Message, PosePath, TransformStamped
from surveyor.core.trajectory import Trajectory
from surveyor.io.map_files import OccupancyMap
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, occupancy_grid_message
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.pipelines.products import Products


class ScanKeeper:
    """Passes a message stream on, keeping the LaserScans of one topic (for ``/scan``)."""

    def __init__(self, topic: str, enabled: bool = True) -> None:
        self.topic = topic
        self.enabled = enabled
        self.scans: list[LaserScan] = []

    def wrap(self, stream: Iterable[tuple[str, Message]]) -> Iterator[tuple[str, Message]]:
        for topic, msg in stream:
            if self.enabled and topic == self.topic and isinstance(msg, LaserScan):
                self.scans.append(msg)
            yield topic, msg


def write_map_views(
    products: Products,
    cfg: MapConfig,
    trajectory: Trajectory | list[Trajectory],
    scan_poses: Trajectory | None,
    grid: ProbabilityGrid,
    scans: list[LaserScan],
) -> None:
    """``map.png`` with overlays (``output.map_overlays``, when a PNG is written) and
    ``run.mcap`` (``output.write_mcap``) of any mapping method: ``trajectory`` (the tracking
    frame) and ``scan_poses`` (the scanner) per scan, ``grid`` the map as written to
    ``map.pgm``, ``scans`` what a :class:`ScanKeeper` kept. Several trajectories (one per
    log): each drawn on ``map.png``, no ``run.mcap`` (their times may overlap)."""
    parts = trajectory if isinstance(trajectory, list) else [trajectory]
    if sum(len(t) for t in parts) == 0:
        return
    occ = occupancy_of(grid)
    if cfg.output.write_png and cfg.output.map_overlays:
        from surveyor.viz.map_overlay import OverlayPath, plot_map_overlay

        names = (
            ["trajectory"] if len(parts) == 1 else [f"trajectory {k}" for k in range(len(parts))]
        )
        paths = [OverlayPath(n, t.se2()[:, :2]) for n, t in zip(names, parts, strict=True)]
        plot_map_overlay(products.path("map.png"), occ, paths)
    if cfg.output.write_mcap and isinstance(trajectory, Trajectory) and scan_poses is not None:
        frame = cfg.input.tracking_frame
        write_map_mcap(products.path("run.mcap"), occ, trajectory, scan_poses, scans, frame)
        products.record("run.mcap")


def occupancy_of(grid: ProbabilityGrid) -> OccupancyMap:
    """The map as written to ``map.pgm`` (unknown cells NaN)."""
    origin = (float(grid.origin[0]), float(grid.origin[1]), 0.0)
    return OccupancyMap(grid.probabilities(unknown=float("nan")), grid.resolution, origin)


def matched_scans(stamps: F64, scans: list[LaserScan]) -> list[LaserScan | None]:
    """Per trajectory stamp, the kept scan of that stamp (nearest within 1 ms), else None."""
    if not scans:
        return [None] * len(stamps)
    kept = np.array([s.stamp for s in scans])
    order = np.argsort(kept, kind="stable")
    ks = kept[order]
    i = np.clip(np.searchsorted(ks, stamps), 1, max(len(ks) - 1, 1))
    lo = np.clip(i - 1, 0, len(ks) - 1)
    hi = np.clip(i, 0, len(ks) - 1)
    best = np.where(np.abs(ks[lo] - stamps) <= np.abs(ks[hi] - stamps), lo, hi)
    ok = np.abs(ks[best] - stamps) <= 1e-3
    return [scans[order[b]] if good else None for b, good in zip(best, ok, strict=True)]


def write_map_mcap(
    path: Path,
    occ: OccupancyMap,
    trajectory: Trajectory,
    scan_poses: Trajectory,
    scans: list[LaserScan],
    tracking_frame: str = "base_link",
) -> None:
    """``run.mcap`` of a mapping run (the table in the module's doc)."""
    stamps, poses = trajectory.stamps, trajectory.se2()
    mounts = se2.compose(se2.inverse(poses), scan_poses.se2())  # the scanner in tracking frame
    per_scan = matched_scans(stamps, scans)
    laser = next((s.frame_id for s in per_scan if s is not None), "laser")
    t0 = float(stamps[0])
    with Ros2McapWriter(path) as w:
        w.write("/map", occupancy_grid_message(occ.grid, occ.resolution, occ.origin, t0))
        w.write("/tf_static", [_tf(t0, tracking_frame, laser, mounts[0], static=True)])
        w.write("/trajectory", PosePath(t0, "map", stamps, poses))
        for t, p, scan in zip(stamps, poses, per_scan, strict=True):
            w.write("/tf", _tf(float(t), "map", tracking_frame, p))
            if scan is not None:
                w.write("/scan", scan)


def _tf(t: float, parent: str, child: str, p: F64, static: bool = False) -> TransformStamped:
    q = se3.yaw_to_quat(float(p[2]))
    return TransformStamped(t, parent, child, np.array([p[0], p[1], 0.0]), q, static)
