"""The products of a localization run: ``trajectory.tum`` (base_link in the map frame, one row
per scan), ``fused.tum`` (the global EKF), ``localization.png`` (map, trajectory, particle
snapshots, scale bar), ``run.mcap`` for Foxglove (``/map``, ``/amcl_pose``,
``/particle_cloud``, ``/tf``) and, last, ``report.json``."""

from __future__ import annotations

from typing import Any

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.arrays import F64
from surveyor.core.messages import (
    Odometry,
    PoseArray,
    PoseWithCovarianceStamped,
    TransformStamped,
)
from surveyor.core.trajectory import Trajectory
from surveyor.io.map_files import OccupancyMap
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, occupancy_grid_message
from surveyor.localization.amcl_stream import AmclStream
from surveyor.localization.frozen_map import FrozenMapLocalizer
from surveyor.odometry.fusion_run import FusionResult
from surveyor.pipelines.products import Products

Runner = AmclStream | FrozenMapLocalizer


def write_localization_products(
    products: Products,
    occupancy: OccupancyMap,
    traj: Trajectory,
    fused: FusionResult | None,
    runner: Runner,
    odometry: Trajectory | None,
    report: dict[str, Any],
) -> None:
    products.trajectory(traj, "trajectory.tum")
    mounts = _mounts(runner, len(traj))
    if mounts is not None:  # the scanner's poses: what benchmarks of laser poses score
        scanner = Trajectory.from_se2(traj.stamps, se2.compose(traj.se2(), mounts))
        products.trajectory(scanner, "scan_poses.tum")
    if fused is not None and fused.fused_global is not None and len(fused.fused_global):
        products.trajectory(fused.fused_global, "fused.tum")
    snapshots = _snapshots(runner)
    from surveyor.viz.localization_plot import plot_localization

    plot_localization(
        occupancy,
        traj.se2(),
        None,
        snapshots,
        products.path("localization.png"),
        title=f"{report['method']}: {report['input']}",
    )
    products.record("localization.png")
    _write_mcap(products, occupancy, traj, runner, odometry, snapshots)
    products.report(report)


def _mounts(runner: Runner, n: int) -> F64 | None:
    if isinstance(runner, AmclStream):
        m = np.array(runner.track.mounts).reshape(-1, 3)
    else:
        poses, ok = runner.poses()
        m = runner.scan_mount_poses()[: len(ok)][ok]
    return m if len(m) == n else None


def _snapshots(runner: Runner) -> list[tuple[str, F64]]:
    if isinstance(runner, AmclStream):
        return [(s.label, s.particles) for s in runner.track.snapshots]
    return []


def _write_mcap(
    products: Products,
    occupancy: OccupancyMap,
    traj: Trajectory,
    runner: Runner,
    odometry: Trajectory | None,
    snapshots: list[tuple[str, F64]],
) -> None:
    poses, stamps = traj.se2(), traj.stamps
    with Ros2McapWriter(products.path("run.mcap")) as w:
        w.write(
            "/map",
            occupancy_grid_message(
                occupancy.grid, occupancy.resolution, occupancy.origin, float(stamps[0])
            ),
        )
        covs = _covariances(runner)
        for t, p, c in zip(stamps, poses, covs, strict=True):
            w.write("/amcl_pose", PoseWithCovarianceStamped(float(t), "map", p, c))
        if isinstance(runner, AmclStream):
            for snap in runner.track.snapshots:
                w.write("/particle_cloud", PoseArray(snap.stamp, "map", snap.particles))
        for tf in _transforms(stamps, poses, odometry):
            w.write("/tf", tf)
    products.record("run.mcap")


def _covariances(runner: Runner) -> list[F64]:
    """Per pose: AMCL's particle covariance, or the frozen method's constraint spread (NaN
    before it has three constraints: not known)."""
    if isinstance(runner, AmclStream):
        return list(runner.track.covariances)
    unknown = np.full((3, 3), np.nan)
    return [unknown if c is None else c for c in runner.scan_spreads]


def _transforms(stamps: F64, poses: F64, odometry: Trajectory | None) -> list[TransformStamped]:
    """map → odom and odom → base_link at each scan (REP 105); map → base_link when the log
    has no odometry poses."""
    out = []
    odom_at = None
    if odometry is not None and len(odometry):
        mats, ok = odometry.at(stamps, max_gap=1.0)
        odom_at = np.where(ok[:, None], se3.se3_to_se2(mats), np.nan)
    for i, (t, p) in enumerate(zip(stamps, poses, strict=True)):
        if odom_at is None or not np.all(np.isfinite(odom_at[i])):
            out.append(_tf(float(t), "map", "base_link", p))
            continue
        out.append(_tf(float(t), "map", "odom", se2.compose(p, se2.inverse(odom_at[i]))))
        out.append(_tf(float(t), "odom", "base_link", odom_at[i]))
    return out


def _tf(t: float, parent: str, child: str, p: F64) -> TransformStamped:
    return TransformStamped(
        t, parent, child, np.array([p[0], p[1], 0.0]), se3.yaw_to_quat(float(p[2]))
    )


def odometry_trajectory(messages: list[tuple[str, Any]]) -> Trajectory | None:
    """The odometry poses of the kept messages (None when they are wheel states)."""
    odo = [m for _, m in messages if isinstance(m, Odometry)]
    if not odo:
        return None
    return Trajectory.from_se2(np.array([m.stamp for m in odo]), np.array([m.pose2d for m in odo]))
