"""Drive a terrain world's route and stream 3D sensor messages, with exact ground truth.

Topics (defaults): ``/points`` PointCloud (spinning LiDAR, per-point ``times`` offsets from
the stamp, ``ring``, ``intensity``), ``/scan_tilted`` LaserScan (the tilted planar LiDAR),
``/imu`` Imu, ``/tf_static`` base_link → lidar, laser_tilted, imu once at the start.

Times: the run starts at true time ``clock.start_time``; header stamps are true times (a
sweep's stamp is its first firing, a tilted scan's its first beam). The log time handed to
the sink is when a recorder would get the message: the end of a sweep or scan, the sample time
of an IMU reading. Ground truth is stamped with true times: ``lidar_truth`` is the spinning
LiDAR's pose in the world at each sweep stamp, ``base_truth`` base_link's at the same stamps.

``labels[k]`` holds one label per point of the k-th ``/points`` message, in point order (0
ground, 1 obstacle). ``observed_keys`` are the voxels (``occupancy_resolution``) holding the
noise-free endpoint of some ``/points`` ray: the observable part of the true occupancy.

Random numbers: one independent stream per sensor, spawned from ``seed``; the world and the
route have none.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.arrays import F64, I64
from surveyor.core.messages import Imu, LaserScan, PointCloud, TransformStamped
from surveyor.core.trajectory import Trajectory
from surveyor.sim.config3d import Sim3dConfig
from surveyor.sim.imu3d import imu3d_samples
from surveyor.sim.lidar3d import spinning_sweeps, tilted_geometry, tilted_ranges, tilted_rotation
from surveyor.sim.occupancy3d import pack_keys, unpack_keys
from surveyor.sim.simulate import Item, MessageSink
from surveyor.sim.terrain_drive import TerrainMotion, drive_terrain
from surveyor.sim.terrain_world import TerrainWorld

Event = tuple[float, int, str, Item]  # (log time, stream priority, topic, message)
TILTED_PER_BATCH = 80
IMU_PER_BATCH = 2000


@dataclass(slots=True)
class Sim3dResult:
    world: str
    seed: int
    config: Sim3dConfig
    motion: TerrainMotion  # truth at the sampling rate, times from 0
    lidar_truth: Trajectory  # spinning LiDAR in the world at each sweep stamp
    base_truth: Trajectory  # base_link in the world at each sweep stamp
    labels: list[NDArray[np.uint8]] = field(default_factory=list)  # one per /points message
    observed_keys: I64 = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    counts: dict[str, int] = field(default_factory=dict)
    points: int = 0  # points in all sweeps
    ground_points: int = 0

    @property
    def duration(self) -> float:
        return self.motion.duration

    @property
    def path_length(self) -> float:
        return float(self.motion.distance[-1])


@dataclass(slots=True)
class _Accumulator:
    """What the sweep stream leaves behind besides the messages."""

    resolution: float
    labels: list[NDArray[np.uint8]] = field(default_factory=list)
    packed: I64 = field(default_factory=lambda: np.zeros(0, np.int64))
    points: int = 0
    ground: int = 0
    _pending: list[I64] = field(default_factory=list)

    def add(self, endpoints: F64) -> None:
        """Note the voxels of noise-free endpoints (merged in rounds: unions are costly)."""
        keys = np.floor(endpoints / self.resolution).astype(np.int64)
        self._pending.append(np.unique(pack_keys(keys)))
        if len(self._pending) >= 16:
            self.merge()

    def merge(self) -> I64:
        if self._pending:
            self.packed = np.unique(np.concatenate([self.packed, *self._pending]))
            self._pending = []
        return self.packed


def _every(duration: float, rate: float, length: float) -> F64:
    """Start times ``k / rate`` of samples lasting ``length`` that end by ``duration``."""
    n = int(np.floor((duration - length) * rate + 1e-9)) + 1
    return np.arange(max(n, 0)) / rate


def _static_tfs(cfg: Sim3dConfig, stamp: float) -> list[TransformStamped]:
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    tilted_q = se3.matrix_to_quat(tilted_rotation(cfg.tilted))
    return [
        TransformStamped(
            stamp, "base_link", cfg.lidar.frame_id, np.array(cfg.lidar.offset), ident, True
        ),
        TransformStamped(
            stamp,
            "base_link",
            cfg.tilted.frame_id,
            np.array(cfg.tilted.offset),
            tilted_q.reshape(4),
            True,
        ),
        TransformStamped(
            stamp, "base_link", cfg.imu.frame_id, np.array(cfg.imu.offset), ident, True
        ),
    ]


def _sweep_events(
    world: TerrainWorld,
    motion: TerrainMotion,
    cfg: Sim3dConfig,
    stamps: F64,
    rng: np.random.Generator,
    acc: _Accumulator,
) -> Iterator[Event]:
    lc = cfg.lidar
    t0 = cfg.clock.start_time
    for i in range(0, len(stamps), cfg.sweeps_per_batch):
        batch = spinning_sweeps(world, motion, lc, stamps[i : i + cfg.sweeps_per_batch], rng)
        ends = [sw.endpoints for sw in batch]
        if ends:
            acc.add(np.vstack(ends))
        for sw in batch:
            acc.labels.append(sw.labels)
            acc.points += len(sw.labels)
            acc.ground += int(np.count_nonzero(sw.labels == 0))
            msg = PointCloud(
                stamp=t0 + sw.stamp,
                frame_id=lc.frame_id,
                points=sw.points,
                intensity=sw.intensity,
                ring=sw.ring,
                times=sw.times,
            )
            yield t0 + sw.stamp + 1.0 / lc.rate, 3, lc.topic, msg


def _tilted_events(
    world: TerrainWorld, motion: TerrainMotion, cfg: Sim3dConfig, rng: np.random.Generator
) -> Iterator[Event]:
    tc = cfg.tilted
    t0 = cfg.clock.start_time
    ang, _, offsets = tilted_geometry(tc)
    scan_time = 1.0 / tc.rate
    stamps = _every(motion.duration, tc.rate, scan_time)
    inc = float(ang[1] - ang[0]) if len(ang) > 1 else 0.0
    for i in range(0, len(stamps), TILTED_PER_BATCH):
        batch = stamps[i : i + TILTED_PER_BATCH]
        ranges = tilted_ranges(world, motion, tc, batch, rng)
        for t, r in zip(batch, ranges, strict=True):
            scan = LaserScan(
                stamp=t0 + t,
                frame_id=tc.frame_id,
                angle_min=float(ang[0]),
                angle_increment=inc,
                ranges=r,
                range_min=tc.min_range,
                range_max=tc.max_range,
                time_increment=float(offsets[1] - offsets[0]) if len(offsets) > 1 else 0.0,
                scan_time=scan_time,
            )
            yield t0 + t + scan_time, 2, tc.topic, scan


def _imu_events(
    motion: TerrainMotion, cfg: Sim3dConfig, rng: np.random.Generator
) -> Iterator[Event]:
    ic = cfg.imu
    t0 = cfg.clock.start_time
    times = _every(motion.duration, ic.rate, 0.0)
    for i in range(0, len(times), IMU_PER_BATCH):
        batch = times[i : i + IMU_PER_BATCH]
        gyro, accel = imu3d_samples(motion, ic, batch, rng)
        for t, g, a in zip(batch, gyro, accel, strict=True):
            yield t0 + t, 1, ic.topic, Imu(t0 + t, ic.frame_id, g, a, None)


def _truth(motion: TerrainMotion, cfg: Sim3dConfig, stamps: F64) -> tuple[Trajectory, Trajectory]:
    t = cfg.clock.start_time + stamps
    lidar = motion.matrices_at(stamps, np.asarray(cfg.lidar.offset))
    return Trajectory.from_matrices(t, lidar), Trajectory.from_matrices(
        t, motion.matrices_at(stamps)
    )


def lidar_trajectory(motion: TerrainMotion, cfg: Sim3dConfig, rate: float = 100.0) -> Trajectory:
    """The spinning LiDAR's true pose at ``rate`` over the whole run (true time stamps): for
    truth at any instant of a sweep (e.g. its end, where some odometry puts its poses)."""
    t = _every(motion.duration, rate, 0.0)
    mats = motion.matrices_at(t, np.asarray(cfg.lidar.offset))
    return Trajectory.from_matrices(cfg.clock.start_time + t, mats)


def _streams(
    world: TerrainWorld,
    motion: TerrainMotion,
    cfg: Sim3dConfig,
    rngs: Sequence[np.random.Generator],
    stamps: F64,
    acc: _Accumulator,
) -> list[Iterator[Event]]:
    t0 = cfg.clock.start_time
    streams: list[Iterator[Event]] = [iter([(t0, 0, "/tf_static", _static_tfs(cfg, t0))])]
    if cfg.imu.enabled:
        streams.append(_imu_events(motion, cfg, rngs[2]))
    if cfg.tilted.enabled:
        streams.append(_tilted_events(world, motion, cfg, rngs[1]))
    if cfg.lidar.enabled:
        streams.append(_sweep_events(world, motion, cfg, stamps, rngs[0], acc))
    return streams


def simulate3d(
    world: TerrainWorld,
    config: Sim3dConfig | None = None,
    seed: int = 0,
    sink: MessageSink | None = None,
) -> Sim3dResult:
    """Drive ``world``'s route, stream every message to ``sink`` in log-time order, return truth."""
    cfg = config or Sim3dConfig()
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
    motion = drive_terrain(world, cfg.vehicle, cfg.duration)
    stamps = _every(motion.duration, cfg.lidar.rate, 1.0 / cfg.lidar.rate)
    if not cfg.lidar.enabled:
        stamps = stamps[:0]
    acc = _Accumulator(cfg.occupancy_resolution)
    counts: Counter[str] = Counter()
    for log_time, _, topic, msg in heapq.merge(*_streams(world, motion, cfg, rngs, stamps, acc)):
        counts[topic] += 1
        if sink is not None:
            sink.write(topic, msg, log_time)
    lidar_truth, base_truth = _truth(motion, cfg, stamps)
    return Sim3dResult(
        world=world.name,
        seed=seed,
        config=cfg,
        motion=motion,
        lidar_truth=lidar_truth,
        base_truth=base_truth,
        labels=acc.labels,
        observed_keys=unpack_keys(acc.merge()),
        counts=dict(counts),
        points=acc.points,
        ground_points=acc.ground,
    )
