"""Run a robot through a world and stream its sensor messages, with exact ground truth.

Times: the simulation runs on a true clock that starts at ``clock.start_time``. Messages are
handed to the sink with their true time as log time (what a recorder would see); a sensor's
header stamps are its true sample times plus its ``clock.offsets`` entry, so a sensor with a
wrong clock can be simulated without changing what really happened. Ground truth is stamped with
true times.

Topics (defaults): ``/scan`` LaserScan, ``/odom`` Odometry (odom → base_link, also on ``/tf``),
``/wheel_ticks`` WheelState with encoder ticks (differential drive) or ``/wheel_state`` with
speed + steering (Ackermann), ``/imu`` Imu, ``/gps/fix`` NavSatFix (when enabled),
``/tf_static`` base_link → laser, imu (and gps) once at the start.

Random numbers: one independent stream per sensor, spawned from ``seed``, so switching one
sensor on or off does not change the others' noise; one more places the random obstacles.

Unmapped obstacles (``obstacles``, ``random_obstacles``, ``people``) are seen by the LiDAR only;
the world, hence a map of a plain run, does not have them. A kidnap (``kidnap``) teleports the
robot once: see :mod:`surveyor.sim.kidnap`.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.arrays import F64
from surveyor.core.messages import (
    Imu,
    LaserScan,
    Message,
    NavSatFix,
    Odometry,
    TransformStamped,
    WheelState,
)
from surveyor.core.trajectory import Trajectory
from surveyor.sim.config import SimConfig
from surveyor.sim.geometry import min_distance_to_segments
from surveyor.sim.gps import gps_fixes
from surveyor.sim.imu import imu_samples
from surveyor.sim.kidnap import KidnapEvent, drive_kidnapped
from surveyor.sim.lidar import beam_angles, scan_ranges
from surveyor.sim.obstacles import ObstaclePlacement, place_obstacles
from surveyor.sim.robots import Motion, drive
from surveyor.sim.route import route_path
from surveyor.sim.wheels import WheelMeasurements, measure_wheels, ticks_at
from surveyor.sim.worlds import World

Item = Message | Sequence[TransformStamped]
Event = tuple[float, int, str, Item]  # (true time, stream priority, topic, message)

SCANS_PER_BATCH = 200


class MessageSink(Protocol):
    def write(self, topic: str, message: Item, log_time: float | None = None) -> None: ...


@dataclass(slots=True)
class SimResult:
    world: str
    seed: int
    config: SimConfig
    motion: Motion  # integration-rate truth, times from 0
    truth: Trajectory  # base_link in map at the integration rate, true time stamps
    scan_truth: Trajectory  # base_link in map at each scan's true time (no lidar: = truth)
    odometry: Trajectory  # wheel odometry (odom frame) at its true sample times
    counts: dict[str, int] = field(default_factory=dict)
    duration: float = 0.0
    path_length: float = 0.0
    min_wall_clearance: float = float("inf")
    warnings: list[str] = field(default_factory=list)
    # the unmapped obstacles the LiDAR saw
    obstacles: ObstaclePlacement = field(default_factory=lambda: ObstaclePlacement([], {}, {}))
    min_obstacle_clearance: float = float("inf")
    kidnap: KidnapEvent | None = None
    car_route: bool = False  # driven on the world's car route (Ackermann)


def _rates_times(duration: float, rate: float) -> F64:
    n = int(np.floor(duration * rate + 1e-9)) + 1
    return np.arange(n) / rate


def _static_tfs(cfg: SimConfig, stamp: float) -> list[TransformStamped]:
    sensors = []
    if cfg.lidar.enabled:
        sensors.append((cfg.lidar.frame_id, cfg.lidar.offset, 0.0))
    if cfg.imu.enabled:
        sensors.append((cfg.imu.frame_id, cfg.imu.offset, 0.0))
    if cfg.gps.enabled:
        x, y, z = cfg.gps.offset
        sensors.append((cfg.gps.frame_id, (x, y, 0.0), z))
    out = []
    for frame, (x, y, yaw), z in sensors:
        q = se3.yaw_to_quat(yaw)
        out.append(TransformStamped(stamp, "base_link", frame, np.array([x, y, z]), q, True))
    return out


def _lidar_events(
    motion: Motion, segments: F64, cfg: SimConfig, rng: np.random.Generator, times: F64
) -> Iterator[Event]:
    lc = cfg.lidar
    t0 = cfg.clock.start_time
    angle_min, inc = beam_angles(lc)
    scan_time = 1.0 / lc.rate
    time_inc = scan_time / lc.beams if lc.motion_distortion else 0.0
    for i in range(0, len(times), SCANS_PER_BATCH):
        batch = times[i : i + SCANS_PER_BATCH]
        ranges = scan_ranges(motion, segments, lc, batch, rng)
        for t, r in zip(batch, ranges, strict=True):
            scan = LaserScan(
                stamp=t0 + t + cfg.clock.offsets.lidar,
                frame_id=lc.frame_id,
                angle_min=angle_min,
                angle_increment=inc,
                ranges=r,
                range_min=lc.min_range,
                range_max=lc.max_range,
                time_increment=time_inc,
                scan_time=scan_time,
            )
            yield t0 + t, 6, lc.topic, scan


def _odometry_events(cfg: SimConfig, meas: WheelMeasurements) -> Iterator[Event]:
    oc = cfg.odometry
    t0 = cfg.clock.start_time
    quats = se3.yaw_to_quat(meas.odom[:, 2])
    for j, t in enumerate(meas.times):
        stamp = t0 + t + cfg.clock.offsets.odometry
        pos = np.array([meas.odom[j, 0], meas.odom[j, 1], 0.0])
        odom = Odometry(
            stamp=stamp,
            frame_id=oc.frame_id,
            child_frame_id=oc.child_frame_id,
            position=pos,
            orientation=quats[j],
            linear_velocity=np.array([meas.odom_v[j], 0.0, 0.0]),
            angular_velocity=np.array([0.0, 0.0, meas.odom_w[j]]),
        )
        yield t0 + t, 1, oc.topic, odom
        if oc.publish_tf:
            tf = TransformStamped(stamp, oc.frame_id, oc.child_frame_id, pos, quats[j])
            yield t0 + t, 2, "/tf", [tf]


def _wheel_events(cfg: SimConfig, meas: WheelMeasurements, duration: float) -> Iterator[Event]:
    oc = cfg.odometry
    t0 = cfg.clock.start_time
    times = _rates_times(duration, oc.wheels_rate or oc.rate)
    stamps = t0 + times + cfg.clock.offsets.wheels
    if cfg.robot.kind == "diff_drive":
        topic = oc.wheels_topic or "/wheel_ticks"
        ticks = ticks_at(meas, times, cfg.robot, oc.ticks_per_rev).astype(np.int64)
        for t, s, (lt, rt) in zip(times, stamps, ticks, strict=True):
            yield (
                t0 + t,
                3,
                topic,
                WheelState(s, "base_link", left_ticks=int(lt), right_ticks=int(rt)),
            )
    else:
        assert meas.speed is not None and meas.steering is not None
        topic = oc.wheels_topic or "/wheel_state"
        # speed holds over the interval it was measured on; steering is a sampled angle
        k = np.clip(np.ceil(times * oc.rate - 1e-9).astype(np.int64), 0, len(meas.times) - 1)
        steer = np.interp(times, meas.times, meas.steering)
        for t, s, v, d in zip(times, stamps, meas.speed[k], steer, strict=True):
            yield t0 + t, 3, topic, WheelState(s, "base_link", speed=float(v), steering=float(d))


def _imu_events(
    motion: Motion, cfg: SimConfig, rng: np.random.Generator, duration: float
) -> Iterator[Event]:
    ic = cfg.imu
    t0 = cfg.clock.start_time
    times = _rates_times(duration, ic.rate)
    gyro, acc = imu_samples(motion, ic, times, rng)
    for t, g, a in zip(times, gyro, acc, strict=True):
        msg = Imu(t0 + t + cfg.clock.offsets.imu, ic.frame_id, g, a, None)
        yield t0 + t, 4, ic.topic, msg


def _gps_events(
    motion: Motion, cfg: SimConfig, rng: np.random.Generator, duration: float
) -> Iterator[Event]:
    gc = cfg.gps
    t0 = cfg.clock.start_time
    times = _rates_times(duration, gc.rate)
    lla, cov, ok = gps_fixes(motion, gc, times, rng)
    for t, (lat, lon, alt), good in zip(times, lla, ok, strict=True):
        if good:
            fix = NavSatFix(t0 + t + cfg.clock.offsets.gps, gc.frame_id, lat, lon, alt, 0, cov)
            yield t0 + t, 5, gc.topic, fix


def _drive(world: World, cfg: SimConfig) -> tuple[Motion, KidnapEvent | None]:
    """The true motion along ``world``'s route (the one this robot drives), kidnap included."""
    lap = world.route_length()
    extra = lap if cfg.kidnap is None else 1.5 * lap  # a kidnap may skip half a lap ahead
    length = None if cfg.duration is None else cfg.duration * cfg.robot.speed + extra
    path = route_path(world, length)
    if cfg.kidnap is None:
        return drive(path, world.start_pose, cfg.robot, cfg.duration), None
    return drive_kidnapped(
        path, world.start_pose, cfg.robot, cfg.duration, cfg.kidnap, lap, world.closed
    )


def _scan_times(cfg: SimConfig, duration: float) -> F64:
    if not cfg.lidar.enabled:
        return np.zeros(0)
    times = _rates_times(duration, cfg.lidar.rate)
    if cfg.lidar.motion_distortion:  # a rotating scan must end before the motion does
        last_beam = (cfg.lidar.beams - 1) / (cfg.lidar.beams * cfg.lidar.rate)
        times = times[times + last_beam <= duration + 1e-9]
    return times


def _streams(
    cfg: SimConfig,
    motion: Motion,
    meas: WheelMeasurements,
    segments: F64,
    scan_times: F64,
    rngs: Sequence[np.random.Generator],
) -> list[Iterator[Event]]:
    rng_lidar, _, rng_imu, rng_gps = rngs
    duration = motion.duration
    t0 = cfg.clock.start_time
    streams: list[Iterator[Event]] = [iter([(t0, 0, "/tf_static", _static_tfs(cfg, t0))])]
    if cfg.odometry.enabled:
        streams.append(_odometry_events(cfg, meas))
        if cfg.odometry.wheels_enabled:
            streams.append(_wheel_events(cfg, meas, duration))
    if cfg.imu.enabled:
        streams.append(_imu_events(motion, cfg, rng_imu, duration))
    if cfg.gps.enabled:
        streams.append(_gps_events(motion, cfg, rng_gps, duration))
    if cfg.lidar.enabled:
        streams.append(_lidar_events(motion, segments, cfg, rng_lidar, scan_times))
    return streams


def _warnings(
    world: World,
    cfg: SimConfig,
    duration: float,
    clearances: tuple[float, float],
    placement: ObstaclePlacement,
) -> list[str]:
    walls, obstacles = clearances
    out = []
    if walls < 0.25:
        out.append(
            f"the {cfg.robot.kind} robot came within {walls:.2f} m of a wall "
            f"(it cannot follow the {world.name} route closely; its ground truth still holds)"
        )
    if obstacles < 0.25:
        out.append(f"the robot came within {obstacles:.2f} m of an unmapped obstacle")
    for key, n in placement.missing().items():
        out.append(f"{n} of {placement.requested[key]} {key} found no free place: skipped")
    if cfg.duration is not None and duration + 1e-9 < cfg.duration:
        out.append(f"stopped at {duration:.1f} s of the requested {cfg.duration:.1f} s")
    return out


def simulate(
    world: World, config: SimConfig | None = None, seed: int = 0, sink: MessageSink | None = None
) -> SimResult:
    """Drive ``world``'s route, stream every message to ``sink`` in time order, return truth."""
    cfg = config or SimConfig()
    # spawned children depend on their index only: the sensor streams are those of 4 children
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]
    driven = world.for_robot(cfg.robot.kind)
    motion, kidnap = _drive(driven, cfg)
    keep_clear = None if cfg.kidnap is None or cfg.kidnap.to is None else cfg.kidnap.to[:2]
    placement = place_obstacles(driven, cfg, rngs[4], keep_clear)
    segments = np.vstack([world.segments, placement.segments()])
    duration = motion.duration
    t0 = cfg.clock.start_time

    scan_times = _scan_times(cfg, duration)
    meas = measure_wheels(motion, cfg.robot, cfg.odometry, rngs[1])
    streams = _streams(cfg, motion, meas, segments, scan_times, rngs[:4])
    counts: Counter[str] = Counter()
    for log_time, _, topic, msg in heapq.merge(*streams, key=lambda e: (e[0], e[1])):
        counts[topic] += 1
        if sink is not None:
            sink.write(topic, msg, log_time)

    truth = Trajectory.from_se2(t0 + motion.t, motion.pose)
    gt_times = scan_times if cfg.lidar.enabled else motion.t
    scan_truth = Trajectory.from_se2(t0 + gt_times, motion.pose_at(gt_times))
    odometry = Trajectory.from_se2(t0 + meas.times, meas.odom)
    clearance = float(min_distance_to_segments(motion.pose[:, :2], world.segments).min())
    obstacle_clearance = float(
        min_distance_to_segments(motion.pose[:, :2], placement.segments()).min()
    )
    clearances = (clearance, obstacle_clearance)
    return SimResult(
        world=world.name,
        seed=seed,
        config=cfg,
        motion=motion,
        truth=truth,
        scan_truth=scan_truth,
        odometry=odometry,
        counts=dict(counts),
        duration=duration,
        path_length=float(motion.distance[-1]),
        min_wall_clearance=clearance,
        warnings=_warnings(world, cfg, duration, clearances, placement),
        obstacles=placement,
        min_obstacle_clearance=obstacle_clearance,
        kidnap=kidnap,
        car_route=driven is not world,
    )


def odometry_in_map(result: SimResult) -> F64:
    """Odometry poses ``(N, 3)`` expressed in the map frame (odom anchored at the start pose)."""
    start = result.motion.pose[0]
    return se2.compose(start, result.odometry.se2())
