"""The closed loop: the simulator steps the robot, the navigation stack sees only the simulated
LiDAR and the pose from the chosen source (ground truth, wheel odometry, or AMCL on the world's
map), and commands the robot. No files here: :mod:`surveyor.pipelines.navigate_job` writes them.

Rates: physics at ``physics_rate`` (50 Hz), the stack at its ``control_rate`` (10 Hz). A car's
(v, w) commands pass the speed controller, which sends speed and steering at 50 Hz within the
car's acceleration and steering-rate limits (seed 002's speed_controller node).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.localization.amcl import Amcl, ScanObservation
from surveyor.localization.amcl_options import AmclOptions
from surveyor.navigation.layered_costmap import Observation
from surveyor.navigation.speed_controller import SpeedController
from surveyor.navigation.static_layer import StaticLayerOptions, static_costmap
from surveyor.pipelines.navigation_stack import (
    NavigationStack,
    RobotName,
    StackOptions,
    make_costmap,
    robot_spec,
)
from surveyor.pipelines.navigation_world import NavigationWorld
from surveyor.sim.closed_loop import ClosedLoopSim

PoseSource = Literal["truth", "odom", "amcl"]
Progress = Callable[[float, float], None]  # simulated seconds done, time limit


@dataclass
class NavigationRequest:
    goals: list[F64]  # (x, y, yaw); yaw NaN: any heading
    robot: RobotName = "diff"
    pose_source: PoseSource = "truth"
    start: F64 | None = None  # None: the world's default start
    time_limit: float = 300.0  # s of simulated time
    seed: int = 0
    use_map: bool = True  # the robot is given the world's map (static layer, AMCL)
    options: StackOptions = field(default_factory=StackOptions)
    physics_rate: float = 50.0


@dataclass
class NavigationRun:
    status: str  # succeeded / collided / timeout / failed
    reason: str
    seconds: float  # simulated time until the end
    truth: F64  # (N, 4) t, x, y, yaw at each control step
    estimate: F64  # (N, 4) the pose the stack used
    commands: F64  # (M, 3) t, first and second command value as sent to the robot
    scans: list[tuple[float, np.ndarray]]  # (t, ranges) at each control step
    plans: list[tuple[float, F64]]  # (t, plan poses) at each (re)plan
    min_clearance: float  # m, the footprint's least distance to an obstacle (along beams)
    stack: NavigationStack
    sim: ClosedLoopSim
    wall_seconds: float = 0.0


def _footprint_reach(sim: ClosedLoopSim, footprint: F64) -> F64:
    """Per beam, the distance from the laser to the footprint's edge along it (0 if outside)."""
    mount = np.asarray(sim.lidar.offset, float)
    fp = se2.transform_points(se2.inverse(mount), footprint)  # footprint in the laser frame
    ang = sim.beam_angles
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    a, b = fp, np.roll(fp, -1, axis=0)
    e = b - a
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (a[None, :, 0] * e[None, :, 1] - a[None, :, 1] * e[None, :, 0]) / den
        u = (a[None, :, 0] * d[:, None, 1] - a[None, :, 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t >= 0) & (u >= 0) & (u <= 1)
    reach = np.where(ok, t, 0.0).max(axis=1)
    return reach


class _Localizer:
    """The pose the stack sees: truth, odometry, or AMCL's map ← odom correction ∘ odometry."""

    def __init__(self, source: PoseSource, world: NavigationWorld, sim: ClosedLoopSim) -> None:
        self.source = source
        self.sim = sim
        self.amcl: Amcl | None = None
        self.correction = np.zeros(3)
        if source == "amcl":
            if world.occupancy is None:
                raise ConfigError("--pose-source amcl needs a world with a map")
            self.amcl = Amcl(world.occupancy, AmclOptions())
            self.amcl.set_pose(sim.pose, np.array([0.05, 0.05, 0.02]))
            self.correction = se2.compose(sim.pose, se2.inverse(sim.odom_pose))

    def pose(self, ranges: np.ndarray) -> F64:
        if self.source == "truth":
            return self.sim.pose
        odom = self.sim.odom_pose
        if self.amcl is None:
            return odom
        mount = np.asarray(self.sim.lidar.offset, float)
        obs = ScanObservation(
            mount[:2],
            float(mount[2]),
            self.sim.beam_angles,
            np.where(np.isfinite(ranges), ranges, np.nan).astype(np.float64),
            self.sim.lidar.max_range,
            self.sim.lidar.min_range,
        )
        if self.amcl.update(odom, obs):
            est, _ = self.amcl.estimate()
            self.correction = se2.compose(est, se2.inverse(odom))
        return se2.compose(self.correction, odom)


def _observation(sim: ClosedLoopSim, pose: F64, ranges: np.ndarray) -> Observation:
    mount = np.asarray(sim.lidar.offset, float)
    laser = se2.compose(pose, mount)
    hit = np.isfinite(ranges) & (ranges >= sim.lidar.min_range)
    r = np.where(hit, ranges, sim.lidar.max_range)
    ang = laser[2] + sim.beam_angles
    ends = np.stack([laser[0] + r * np.cos(ang), laser[1] + r * np.sin(ang)], axis=1)
    return Observation(ends, laser[:2], ~hit)


def build(
    request: NavigationRequest, world: NavigationWorld
) -> tuple[ClosedLoopSim, NavigationStack]:
    spec = robot_spec(request.robot)
    start = request.start if request.start is not None else world.start
    if start is None:
        raise ConfigError(f"world {world.name!r} has no default start: give --start x,y,yaw")
    sim = ClosedLoopSim.from_world(
        world.obstacles, spec.robot, spec.lidar, 1.0 / request.physics_rate, request.seed, start
    )
    o = request.options
    static = None
    if request.use_map and world.occupancy is not None:
        occ = world.occupancy
        static = static_costmap(
            occ.grid, occ.resolution, occ.origin, StaticLayerOptions(track_unknown=False)
        )
    costmap = make_costmap(spec, o, static, world.bounds)
    return sim, NavigationStack(spec, costmap, o)


def run_navigation(
    request: NavigationRequest, world: NavigationWorld, progress: Progress | None = None
) -> NavigationRun:
    """Drive to the goals; stops at success, a collision, a failed goal or the time limit."""
    import time

    wall0 = time.perf_counter()
    sim, stack = build(request, world)
    spec = stack.spec
    loc = _Localizer(request.pose_source, world, sim)
    nav = stack.navigator
    nav.set_goals(request.goals)
    per_control = max(1, round(request.physics_rate / request.options.control_rate))
    dt_control = per_control / request.physics_rate
    speed_ctl = SpeedController(spec.car_limits(), start=0.0) if spec.car else None
    reach = _footprint_reach(sim, spec.footprint)
    truth, est, cmds, scans, plans = [], [], [], [], []
    clearance = math.inf
    status, reason = "timeout", f"time limit {request.time_limit:.0f} s"
    last_plan_count = -1
    while sim.time < request.time_limit - 1e-9:
        t = sim.time
        ranges = sim.scan()
        true_r = sim.true_ranges()
        near = np.isfinite(true_r)
        if near.any():
            clearance = min(clearance, float((true_r[near] - reach[near]).min()))
        pose = loc.pose(ranges)
        stack.costmap.update(pose, [_observation(sim, pose, ranges)])
        stack.remember_pose(pose)
        step = nav.step(t, pose, sim.velocity, dt_control)
        n_plans = nav.stats.plans + nav.stats.replans
        if n_plans != last_plan_count and nav.path is not None:
            plans.append((t, nav.path.poses.copy()))
            last_plan_count = n_plans
        truth.append([t, *sim.pose])
        est.append([t, *pose])
        scans.append((t, ranges.copy()))
        if step.status == "succeeded":
            status, reason = "succeeded", ""
            break
        if step.status == "failed":
            status, reason = "failed", step.reason
            break
        _drive(sim, step.command, speed_ctl, per_control, t, cmds)
        if sim.collided():
            status, reason = "collided", f"collision at {sim.collision_time:.2f} s"
            break
        if progress is not None:
            progress(sim.time, request.time_limit)
    return NavigationRun(
        status,
        reason,
        sim.time,
        np.array(truth).reshape(-1, 4),
        np.array(est).reshape(-1, 4),
        np.array(cmds).reshape(-1, 3),
        scans,
        plans,
        clearance,
        stack,
        sim,
        time.perf_counter() - wall0,
    )


def _drive(
    sim: ClosedLoopSim,
    command: object,
    speed_ctl: SpeedController | None,
    steps: int,
    t: float,
    cmds: list[list[float]],
) -> None:
    """Hold a differential drive's (v, w) for the control period, or pass a car's through the
    speed controller at its own 50 Hz."""
    v = float(getattr(command, "v", getattr(command, "speed", 0.0)))
    w = float(getattr(command, "w", 0.0))
    if speed_ctl is None:
        for _ in range(steps):
            sim.step((v, w))
        cmds.append([t, v, w])
        return
    from surveyor.navigation.control_types import VelocityCommand

    speed_ctl.receive(t, VelocityCommand(v, w))
    for _ in range(steps):
        out = speed_ctl.advance(sim.time)
        if out:
            stamp, ack = out[-1]
            cmds.extend([s, a.speed, a.steering] for s, a in out)
            sim.step((ack.speed, ack.steering))
        else:
            last = speed_ctl.last_sent
            sim.step((last.speed, last.steering))
