"""The 3D mapping job (``surveyor map3d``): point clouds in; an occupancy octree, the accumulated
cloud, the LiDAR trajectory, pictures and a report out.

The steps: open the input (:class:`~surveyor.pipelines.cloud_source.CloudSource`: a bag/MCAP
with PointCloud2 and maybe IMU, a KITTI folder, a ``surveyor sim`` 3D output); feed every cloud
and IMU sample, in log order, to a :class:`~surveyor.mapping3d.terrain_mapping.TerrainMapper`
(pose by LiDAR odometry or from ``poses``, ground marked, octree and cloud updated as the scan
arrives); then write ``map.bt`` (OctoMap binary), ``cloud.ply`` (x y z + ground flag),
``trajectory.tum`` (one row per scan: the LiDAR's pose), ``terrain_top.png``,
``terrain_view.png``, ``scan2d.mcap`` (the non-ground points of every scan as a level
LaserScan on ``/scan``, for ``surveyor map``), ``config.yaml`` and ``report.json`` last. A stop
request (Ctrl-C once) ends the reading and writes what was mapped so far.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.errors import InputError
from surveyor.core.messages import Imu, LaserScan, TransformStamped
from surveyor.core.trajectory import Trajectory
from surveyor.io.octomap_bt import OctreeLeaves, write_bt
from surveyor.io.ply_files import write_ply
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.mapping3d.map3d_config import Map3dConfig
from surveyor.mapping3d.terrain_mapping import PoseUnavailable, ScanOutcome, TerrainMapper
from surveyor.pipelines.cloud_source import CloudFrame, CloudSource
from surveyor.pipelines.products import Products

# progress(phase, done, total, log_seconds): total ≤ 0 when unknown
Progress = Callable[[str, int, int, float], None]
# observer(frame, outcome): every mapped scan, e.g. for an evaluation against labels
Observer = Callable[[CloudFrame, ScanOutcome], None]
MAX_LISTED_PROBLEMS = 20


@dataclass
class Map3dRun:
    mapper: TerrainMapper
    report: dict[str, Any]
    products: Products


def _feed(
    src: CloudSource,
    mapper: TerrainMapper,
    progress: Progress | None,
    stop: Callable[[], bool] | None,
    observer: Observer | None = None,
) -> tuple[float, float, bool]:
    """Every item of ``src`` into ``mapper``; (first stamp, last stamp, interrupted)."""
    total = src.total_clouds
    first = last = None
    done = 0
    for item in src.items():
        if isinstance(item, Imu):
            mapper.add_imu(item)
            continue
        if isinstance(item, TransformStamped):
            mapper.add_transform(item)
            continue
        first = item.stamp if first is None else first
        last = item.stamp
        try:
            outcome = mapper.add_scan(item.stamp, item.points, item.times, item.frame_id)
        except PoseUnavailable as e:
            src.report.skip("no pose for the scan", item.record, str(e))
        else:
            if observer is not None:
                observer(item, outcome)
        done += 1
        if progress is not None:
            progress("mapping", done, total, (last - first))
        if stop is not None and stop():
            return first, last, True
    return (first or 0.0), (last or 0.0), False


def map_clouds(
    path: str | Path,
    cfg: Map3dConfig | None = None,
    poses: Trajectory | None = None,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    observer: Observer | None = None,
) -> tuple[TerrainMapper, dict[str, Any]]:
    """Map the clouds of ``path`` (see the module doc); the mapper and the run's report."""
    cfg = cfg or Map3dConfig()
    t0 = time.perf_counter()
    i = cfg.input
    with CloudSource(path, i.cloud_topic, i.imu_topic, i.use_imu) as src:
        mapper = TerrainMapper(cfg, poses)
        first, last, interrupted = _feed(src, mapper, progress, stop, observer)
        rep = src.report
        report: dict[str, Any] = {
            "input": str(path),
            "input_kind": src.kind,
            "cloud_topic": src.cloud_topic,
            "imu_topic": src.imu_topic,
            "pose_source": "given trajectory" if poses is not None else "lidar odometry",
            "imu_mount": mapper.imu_mount or None,
            "records_read": dict(rep.read),
            "skipped": dict(rep.skipped),
            "problems": list(rep.problems[:MAX_LISTED_PROBLEMS]),
        }
    if mapper.stats.scans == 0:
        raise InputError(str(path), "no usable point cloud (see the skipped counts)")
    wall = time.perf_counter() - t0
    s = mapper.stats
    report |= {
        "interrupted": interrupted,
        "scans_mapped": s.scans,
        "points_mapped": s.points,
        "ground_fraction": s.ground_points / max(s.points, 1),
        "points_inserted": s.inserted_points,
        "log_seconds": last - first,
        "wall_seconds_mapping": wall,
        "scans_per_second": s.scans / max(wall, 1e-9),
        "real_time_factor": (last - first) / max(wall, 1e-9),
        "distance_m": mapper.trajectory().path_length(),
    }
    if s.registration_iterations:
        it = np.asarray(s.registration_iterations)
        report["registration_iterations_mean"] = float(it.mean())
        report["registration_iterations_max"] = int(it.max())
    return mapper, report


def write_products(
    out_dir: str | Path,
    mapper: TerrainMapper,
    cfg: Map3dConfig,
    report: dict[str, Any],
    source: str,
    progress: Progress | None = None,
) -> Products:
    """``map.bt``, ``cloud.ply``, ``trajectory.tum``, the pictures, config and report."""
    products = Products(out_dir)
    tree = mapper.octree
    traj = mapper.trajectory()
    step = 0

    def phase(name: str) -> None:
        nonlocal step
        step += 1
        if progress is not None:
            progress(f"writing {name}", step, 5, 0.0)

    phase("trajectory.tum")
    products.trajectory(traj, "trajectory.tum", header=f"{source}: LiDAR pose at each scan stamp")
    phase("map.bt")
    tree.prune()
    leaves = OctreeLeaves(tree.resolution, *tree.leaves())
    write_bt(products.path("map.bt"), leaves, tree.threshold_log)
    products.record("map.bt")
    phase("cloud.ply")
    pts, ground = mapper.cloud.cloud()
    write_ply(products.path("cloud.ply"), pts, {"ground": ground})
    products.record("cloud.ply")
    phase("pictures")
    _pictures(products, mapper, traj, source)
    phase("report.json")
    products.config(cfg)
    occ, _ = tree.occupied_centers()
    bounds = tree.bounds()
    report["octree"] = {
        "resolution_m": cfg.octree.resolution,
        "leaves": tree.num_leaves,
        "occupied_leaves": int(len(occ)),
        "bounds_m": None if bounds is None else [[float(v) for v in b] for b in bounds],
        "memory_mb": tree.memory_bytes / 1e6,
    }
    report["cloud_points"] = int(len(pts))
    return products


def _pictures(products: Products, mapper: TerrainMapper, traj: Trajectory, source: str) -> None:
    from surveyor.viz.terrain_views import plot_terrain_views

    centers, sizes = mapper.octree.occupied_centers()
    cell = float(sizes.min()) if len(sizes) else mapper.cfg.octree.resolution
    plot_terrain_views(
        products.path("terrain_top.png"),
        products.path("terrain_view.png"),
        centers,
        cell,
        traj.positions,
        title=f"{source}: terrain height",
    )
    products.record("terrain_top.png")
    products.record("terrain_view.png")


def run_map3d(
    path: str | Path,
    out_dir: str | Path,
    cfg: Map3dConfig | None = None,
    poses: Trajectory | None = None,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    observer: Observer | None = None,
) -> Map3dRun:
    """Map ``path`` and write the products into ``out_dir`` (see the module doc)."""
    cfg = cfg or Map3dConfig()
    t0 = time.perf_counter()
    scans: list[LaserScan] = []

    def observe(frame: CloudFrame, outcome: ScanOutcome) -> None:
        if outcome.scan2d is not None:
            scans.append(outcome.scan2d)
        if observer is not None:
            observer(frame, outcome)

    mapper, report = map_clouds(path, cfg, poses, progress, stop, observe)
    products = write_products(
        out_dir, mapper, cfg, report, f"surveyor map3d {Path(path).name}", progress
    )
    if scans:
        with Ros2McapWriter(products.path("scan2d.mcap")) as w:
            # the scans' frame is at the robot (the LiDAR, level): base_link for the 2D stack
            tf = TransformStamped(
                scans[0].stamp, "base_link", scans[0].frame_id, np.zeros(3),
                np.array([0.0, 0.0, 0.0, 1.0]), static=True,
            )  # fmt: skip
            w.write("/tf_static", [tf])
            for scan in scans:
                w.write("/scan", scan)
        products.record("scan2d.mcap")
        report["scan2d_scans"] = len(scans)
    report["wall_seconds_total"] = time.perf_counter() - t0
    report["products"] = [p.name for p in products.written] + ["report.json"]
    products.report(report, newline=True)
    return Map3dRun(mapper, report, products)
