"""Terrain mapping while the scans come in (seed 000 §4.2): every 3D scan is placed at the pose
the odometry (or a given trajectory) has for that scan's own stamp, its ground points are marked,
and it is inserted into one occupancy octree and one accumulated cloud at once — no second pass
over the log.

The pose of a scan is never "the latest pose": with LiDAR odometry it is the registration of
that very scan; with a given trajectory (``poses``) it is the trajectory interpolated at the
scan's stamp (seed 000 §4.2.1), and with per-point times each point is placed at the pose of its
own time. A scan whose stamp the trajectory does not cover is refused
(:class:`PoseUnavailable`), never placed at a neighbour's pose.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.errors import SurveyorError, TransformError
from surveyor.core.messages import Imu, LaserScan, PointCloud, TransformStamped
from surveyor.core.trajectory import Trajectory
from surveyor.core.transform_tree import TransformTree
from surveyor.mapping3d.cloud_accumulator import CloudAccumulator
from surveyor.mapping3d.imu_prior import ImuPrior
from surveyor.mapping3d.lidar_odometry import LidarOdometry
from surveyor.mapping3d.map3d_config import Map3dConfig
from surveyor.mapping3d.octree import OccupancyOctree
from surveyor.sensors.cloud_to_scan import VirtualScanOptions, cloud_to_scan
from surveyor.sensors.ground_removal import ground_mask
from surveyor.sensors.point_filters import voxel_filter_indices

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
LEVEL_FRAME = "lidar_level"  # the virtual scans' frame: at the LiDAR, level, its heading
TIME_BINS = 32  # per-point times are placed at the pose of one of this many sweep slices


class PoseUnavailable(SurveyorError):
    """The given trajectory has no pose at a scan's stamp."""


@dataclass(slots=True)
class ScanOutcome:
    pose: F64  # (4, 4) sensor in map at the scan stamp
    points: int  # points placed
    ground: int  # of which ground
    inserted: int  # points inserted into the octree (one per octree cell)
    ground_mask: NDArray[np.bool_]  # (N,) per input point: True for ground
    scan2d: LaserScan | None = None  # the non-ground points as a level LaserScan


@dataclass
class MapperStats:
    scans: int = 0
    points: int = 0
    ground_points: int = 0
    inserted_points: int = 0
    registration_iterations: list[int] = field(default_factory=list)


class TerrainMapper:
    """Poses, ground marking, octree and cloud for a stream of scans (see the module doc)."""

    def __init__(self, cfg: Map3dConfig, poses: Trajectory | None = None) -> None:
        self.cfg = cfg
        self.octree = OccupancyOctree(cfg.octree)
        self.cloud = CloudAccumulator(cfg.terrain.cloud_voxel)
        self.given = poses.sorted() if poses is not None else None
        self.odometry = None if poses is not None else LidarOdometry(cfg.odometry)
        self.imu = ImuPrior() if cfg.input.use_imu else None
        self.mounts = TransformTree()
        self._imu_frame = ""
        self.imu_mount = ""  # how the IMU's rotations were turned into the LiDAR's
        self.stamps: list[float] = []
        self.poses: list[F64] = []
        self.stats = MapperStats()

    def add_imu(self, msg: Imu) -> None:
        """An IMU sample: its gyro turns into the rotation prior of the next registration."""
        if self.imu is not None:
            self.imu.add(msg)
            self._imu_frame = self._imu_frame or msg.frame_id

    def add_transform(self, tf: TransformStamped) -> None:
        """A static transform of the log: the mounts that turn the IMU's rotations into the
        LiDAR's."""
        if tf.static:
            with contextlib.suppress(TransformError):  # a loop or self-edge: not a mount
                self.mounts.add(tf)

    def _resolve_imu_mount(self, lidar_frame: str) -> None:
        """Once, at the first scan: the LiDAR ← IMU rotation from the static transforms (the
        identity, said so in ``imu_mount``, when the log has no path between the frames)."""
        if self.imu is None or self.imu_mount or not self._imu_frame or not lidar_frame:
            return
        try:
            self.imu.r_li = self.mounts.lookup(lidar_frame, self._imu_frame)[:3, :3]
            self.imu_mount = f"{self._imu_frame} → {lidar_frame} from the static transforms"
        except TransformError:
            self.imu_mount = f"{self._imu_frame} → {lidar_frame}: no transform, identity assumed"

    def add_scan(
        self, stamp: float, points: F32, times: F64 | None = None, frame_id: str = ""
    ) -> ScanOutcome:
        """Place, mark and insert one scan (sensor-frame points, all finite, in ``frame_id``)."""
        pts = np.asarray(points, np.float32).reshape(-1, 3)
        self._resolve_imu_mount(frame_id)
        if self.given is not None:
            pose, world = self._given_pose(stamp, pts, times)
        else:
            pose, world = self._registered(stamp, pts, times)
        ground = self._ground(pose, world)
        origin = pose[:3, 3]
        keep = voxel_filter_indices(world, self.cfg.octree.resolution)
        rng = self.cfg.terrain.insert_max_range
        ends = self._ray_ends(world[keep], origin, ground[keep])
        self.octree.insert_scan(
            world[keep], origin, max_range=rng if rng > 0 else None, ray_ends=ends
        )
        every = self.cfg.terrain.prune_every
        if every > 0 and (self.stats.scans + 1) % every == 0:
            self.octree.prune()  # memory: free space collapses into coarse leaves
        self.cloud.add(world, ground.astype(np.uint8))
        self.stamps.append(float(stamp))
        self.poses.append(pose)
        s = self.stats
        s.scans += 1
        s.points += len(world)
        s.ground_points += int(ground.sum())
        s.inserted_points += len(keep)
        scan = self._scan2d(stamp, pose, world, ground)
        return ScanOutcome(pose, len(world), int(ground.sum()), len(keep), ground, scan)

    def _registered(self, stamp: float, pts: F32, times: F64 | None) -> tuple[F64, F32]:
        assert self.odometry is not None
        prior = self.imu.rotation_since(stamp) if self.imu is not None else None
        pose = self.odometry.register_frame(pts, times, stamp, rotation_prior=prior)
        self.stats.registration_iterations.append(self.odometry.diagnostics[-1].iterations)
        frame = self.odometry.deskew_as_last(pts, times)  # full resolution, at the stamp
        return pose, se3.transform_points(pose, frame).astype(np.float32)

    def _given_pose(self, stamp: float, pts: F32, times: F64 | None) -> tuple[F64, F32]:
        assert self.given is not None
        poses, ok = self.given.at(np.array([stamp]), max_gap=self.cfg.terrain.max_pose_gap)
        if not ok[0]:
            raise PoseUnavailable(f"no pose at stamp {stamp:.6f} in the given trajectory")
        pose = poses[0]
        if times is None or not len(times):
            return pose, se3.transform_points(pose, pts).astype(np.float32)
        # each slice of the sweep at the pose of its own time
        lo, hi = float(times.min()), float(times.max())
        edges = np.linspace(lo, hi, TIME_BINS + 1)
        slot = np.clip(np.searchsorted(edges, times, side="right") - 1, 0, TIME_BINS - 1)
        mids = stamp + 0.5 * (edges[:-1] + edges[1:])
        at, got = self.given.at(mids, max_gap=self.cfg.terrain.max_pose_gap)
        at[~got] = pose
        out = np.empty((len(pts), 3), np.float32)
        for k in np.unique(slot):  # ≤ TIME_BINS batches, not a loop over points
            sel = slot == k
            out[sel] = se3.transform_points(at[k], pts[sel])
        return pose, out

    def _scan2d(
        self, stamp: float, pose: F64, world: F32, ground: NDArray[np.bool_]
    ) -> LaserScan | None:
        """The non-ground points in a level frame at the sensor (its yaw, no roll or pitch:
        what a planar scanner on a level mount would see), as a LaserScan."""
        o = self.cfg.scan2d
        if not o.enabled:
            return None
        yaw = float(np.arctan2(pose[1, 0], pose[0, 0]))
        c, s_ = np.cos(yaw), np.sin(yaw)
        d = np.asarray(world, np.float64) - pose[:3, 3]
        level = np.column_stack([c * d[:, 0] + s_ * d[:, 1], -s_ * d[:, 0] + c * d[:, 1], d[:, 2]])
        opt = VirtualScanOptions(
            z_min=o.z_min,
            z_max=o.z_max,
            angle_increment=math.radians(o.angle_increment_deg),
            range_max=o.range_max,
        )
        cloud = PointCloud(stamp, LEVEL_FRAME, level.astype(np.float32))
        return cloud_to_scan(cloud, opt, LEVEL_FRAME, keep=~ground)

    def _ray_ends(self, pts: F32, origin: F64, ground: NDArray[np.bool_]) -> F32 | None:
        """Where each free-space ray stops. A ray to a ground point skims the ground before
        it: over the last ``res / sin(elevation)`` metres it is within one cell of the surface,
        and clearing those cells would erase ground that other scans hit (OctoMap's grazing
        erosion); those rays stop short by that much (at most ``ground_guard_max`` m). Rays to
        other points run to their endpoint, as in OctoMap."""
        t = self.cfg.terrain
        if t.ground_guard_max <= 0 or not ground.any():
            return None
        d = np.asarray(pts, np.float64) - origin
        r = np.linalg.norm(d, axis=1)
        sin_elev = np.abs(d[:, 2]) / np.maximum(r, 1e-9)
        res = self.cfg.octree.resolution
        short = np.where(
            ground, np.minimum(res / np.maximum(sin_elev, 1e-6), t.ground_guard_max), 0.0
        )
        scale = np.clip(1.0 - short / np.maximum(r, 1e-9), 0.0, 1.0)
        return (origin + d * scale[:, None]).astype(np.float32)

    def _ground(self, pose: F64, world: F32) -> NDArray[np.bool_]:
        """Ground points of a scan, judged in a frame at the sensor with z along gravity."""
        g = self.cfg.ground
        if not g.enabled or not len(world):
            return np.zeros(len(world), bool)
        level = np.asarray(world, np.float64) - pose[:3, 3]
        return ground_mask(level, g.removal)

    def trajectory(self) -> Trajectory:
        """The sensor pose at every scan's stamp."""
        if not self.poses:
            return Trajectory(np.empty(0), np.empty((0, 3)), np.empty((0, 4)))
        return Trajectory.from_matrices(np.asarray(self.stamps), np.stack(self.poses))
