"""3D LiDAR odometry without an IMU: each frame registered to a local map (KISS-ICP's recipe).

Per frame: drop points outside [min_range, max_range]; predict the motion since the last frame
(constant velocity, or an IMU's rotation increment when given); deskew the sweep with that
motion; downsample twice (a fine frame for the map, a coarse one to register); ICP against
the voxel hash map with a correspondence threshold adapted to how wrong past predictions were;
then update the threshold, the map and the velocity.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from surveyor.mapping3d.adaptive_threshold import AdaptiveThreshold
from surveyor.mapping3d.deskew import deskew
from surveyor.mapping3d.lidar_odometry_options import LidarOdometryOptions
from surveyor.mapping3d.registration import RegistrationResult, align_points_to_map
from surveyor.mapping3d.se3_kernels import scale_motion, so3_exp
from surveyor.mapping3d.voxel_downsample import voxel_downsample
from surveyor.mapping3d.voxel_hash_map import VoxelHashMap


@dataclass(frozen=True)
class FrameDiagnostics:
    """What the registration of one frame did."""

    index: int
    iterations: int  # ICP iterations (0 for the first frame)
    threshold: float  # σ (m) the frame was registered with
    max_correspondence_distance: float  # m
    input_points: int  # points given
    frame_points: int  # deskewed, downsampled frame added to the map
    source_points: int  # points registered
    correspondences: int  # pairs of the last ICP iteration
    converged: bool
    deviation: float  # m: how far the estimate moved from the prediction
    map_voxels: int  # after the update
    seconds: float  # wall time of register_frame


def leveling_rotation(gravity: np.ndarray) -> np.ndarray:
    """The smallest rotation taking ``gravity`` (sensor frame, pointing down) onto -z."""
    u = np.asarray(gravity, dtype=np.float64)
    norm = float(np.linalg.norm(u))
    if u.shape != (3,) or norm == 0.0:
        raise ValueError(f"gravity must be a non-zero 3-vector, got {gravity!r}")
    u = u / norm
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(u, down)
    s, c = float(np.linalg.norm(axis)), float(np.dot(u, down))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return so3_exp(axis / s * math.atan2(s, c))


def _motion_reach(delta: np.ndarray, max_range: float) -> float:
    """Translation plus the largest displacement the rotation causes at ``max_range`` (m)."""
    c = min(1.0, max(-1.0, 0.5 * (float(np.trace(delta[:3, :3])) - 1.0)))
    return float(np.linalg.norm(delta[:3, 3])) + 2.0 * max_range * math.sin(math.acos(c) / 2)


class LidarOdometry:
    """``register_frame`` per sweep gives the sensor pose in the odometry frame (4x4)."""

    def __init__(self, options: LidarOdometryOptions | None = None) -> None:
        self.options = options or LidarOdometryOptions()
        o = self.options
        self.local_map = VoxelHashMap(o.voxel, o.max_points_per_voxel)
        self.threshold = AdaptiveThreshold(o.initial_threshold, o.min_motion, o.max_range)
        self.poses: list[np.ndarray] = []
        self.diagnostics: list[FrameDiagnostics] = []
        self.last_frame = np.zeros((0, 3))  # deskewed, downsampled, sensor frame
        self._delta = np.eye(4)  # motion over the last frame interval
        self._dt: float | None = None  # that interval (s), when stamps are given
        self._stamp: float | None = None
        self.sweep_motion: np.ndarray | None = None  # the last sweep's motion, when deskewed

    @property
    def last_pose(self) -> np.ndarray:
        return self.poses[-1] if self.poses else np.eye(4)

    def last_frame_in_odom(self) -> np.ndarray:
        """The last frame used, in the odometry frame (what a 3D map accumulates)."""
        p = self.last_pose
        return self.last_frame @ p[:3, :3].T + p[:3, 3]

    def register_frame(
        self,
        points: np.ndarray,
        times: np.ndarray | None = None,
        stamp: float | None = None,
        rotation_prior: np.ndarray | None = None,
        gravity: np.ndarray | None = None,
    ) -> np.ndarray:
        """Register one sweep; returns the sensor pose at ``stamp`` in the odometry frame.

        ``points`` (N, 3) in the sensor frame; ``times`` (N,) their offsets (s) from the stamp
        (deskewing needs them); ``stamp`` (s) scales the constant-velocity prediction when frame
        intervals vary; ``rotation_prior`` (3x3) the sensor's rotation since the last frame from
        an IMU, used instead of the constant-velocity rotation; ``gravity`` (3,) the direction
        of gravity in the sensor frame, which levels the first pose (ignored afterwards).
        """
        t0 = time.perf_counter()
        pts, times = self._in_range(points, times)
        delta = self._predicted_motion(stamp, rotation_prior)
        frame = self._deskewed(pts, times, delta, stamp)
        o = self.options
        frame = voxel_downsample(frame, o.voxel * o.frame_voxel_factor)
        source = voxel_downsample(frame, o.voxel * o.source_voxel_factor)
        prediction = self.last_pose @ delta
        if not self.poses:
            prediction = np.eye(4)
            if gravity is not None:
                prediction[:3, :3] = leveling_rotation(gravity)
        sigma = o.fixed_threshold or self.threshold.value
        max_dist = o.correspondence_factor * sigma
        result = self._register(source, prediction, sigma)
        pose = result.pose
        moved = np.linalg.solve(self.last_pose, pose)
        if self.poses and self._will_deskew(times):  # the map gets the sweep deskewed anew
            frame = self._deskewed(pts, times, moved, stamp)
            frame = voxel_downsample(frame, o.voxel * o.frame_voxel_factor)
        self.threshold.update(prediction, pose, _motion_reach(moved, o.max_range))
        self._advance(pose, stamp)
        self.local_map.update(frame @ pose[:3, :3].T + pose[:3, 3], pose[:3, 3], o.radius)
        self.last_frame = frame
        self.diagnostics.append(
            FrameDiagnostics(
                len(self.poses) - 1, result.iterations, sigma, max_dist, len(points), len(frame),
                len(source), result.correspondences, result.converged,
                self.threshold.deviation(prediction, pose), len(self.local_map),
                time.perf_counter() - t0,
            )
        )  # fmt: skip
        return pose.copy()

    def _register(self, source: np.ndarray, guess: np.ndarray, sigma: float) -> RegistrationResult:
        """ICP at σ; when too few points pair up (the prediction was far off, e.g. a sudden
        turn), once more from a wide threshold, refined at σ, kept if more points pair up."""
        o = self.options

        def icp(start: np.ndarray, s: float) -> RegistrationResult:
            return align_points_to_map(
                source, self.local_map, start, o.correspondence_factor * s,
                (o.kernel_factor * s) ** 2, o.max_iterations, o.convergence,
            )  # fmt: skip

        result = icp(guess, sigma)
        wide = max(sigma, o.initial_threshold)
        if self.local_map.empty or result.correspondences >= o.recovery_inliers * len(source):
            return result
        if wide <= sigma:
            return result
        coarse = icp(guess, wide)
        fine = icp(coarse.pose, sigma)
        if fine.correspondences <= result.correspondences:
            return result
        iterations = result.iterations + coarse.iterations + fine.iterations
        return RegistrationResult(fine.pose, iterations, fine.correspondences, fine.converged)

    def _in_range(
        self, points: np.ndarray, times: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise ValueError(f"points must be (N, 3), got shape {pts.shape}")
        pts = pts[:, :3]
        r = np.linalg.norm(pts, axis=1)
        keep = (r >= self.options.min_range) & (r <= self.options.max_range)
        if times is None:
            return np.ascontiguousarray(pts[keep]), None
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if t.shape[0] != pts.shape[0]:
            raise ValueError(f"{t.shape[0]} times for {pts.shape[0]} points")
        return np.ascontiguousarray(pts[keep]), t[keep]

    def _predicted_motion(
        self, stamp: float | None, rotation_prior: np.ndarray | None
    ) -> np.ndarray:
        """Motion since the last frame: the last one, rescaled to this interval when stamped."""
        delta = self._delta
        if stamp is not None and self._stamp is not None and self._dt:
            delta = scale_motion(self._delta, (stamp - self._stamp) / self._dt)
        if rotation_prior is not None:
            delta = delta.copy()
            delta[:3, :3] = np.asarray(rotation_prior, dtype=np.float64)
        return delta

    def _deskewed(
        self, pts: np.ndarray, times: np.ndarray | None, delta: np.ndarray, stamp: float | None
    ) -> np.ndarray:
        self.sweep_motion = None
        if not self.poses or not self._will_deskew(times):
            return pts
        sweep = delta
        span = float(times.max() - times.min())
        if stamp is not None and self._stamp is not None and stamp > self._stamp and span > 0:
            sweep = scale_motion(delta, span / (stamp - self._stamp))  # a sweep's worth of motion
        self.sweep_motion = sweep
        return deskew(pts, times, sweep)

    def deskew_as_last(self, points: np.ndarray, times: np.ndarray | None) -> np.ndarray:
        """``points`` of the last registered sweep at full resolution, deskewed with the motion
        that sweep's map update used (unchanged when it was not deskewed)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if self.sweep_motion is None or times is None or len(times) != len(pts):
            return pts
        return deskew(pts, times, self.sweep_motion)

    def _will_deskew(self, times: np.ndarray | None) -> bool:
        return self.options.deskew and times is not None and len(times) > 0

    def _advance(self, pose: np.ndarray, stamp: float | None) -> None:
        if self.poses:
            self._delta = np.linalg.solve(self.last_pose, pose)
            if stamp is not None and self._stamp is not None and stamp > self._stamp:
                self._dt = stamp - self._stamp
        self._stamp = stamp
        self.poses.append(pose)
