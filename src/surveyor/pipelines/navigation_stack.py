"""The navigation stack for one robot, composed from its parts (Nav2's roles as a builder).

- a differential drive (``diff``, ``jackal``): global costmap → cost-aware A* → DWB, recoveries
  spin / back up / wait;
- a car (``ackermann``): global costmap → Hybrid-A* at the car's turning radius → Regulated
  Pure Pursuit, whose (v, w) the speed controller turns into 50 Hz speed and steering;
  recoveries three-point turn / back up / wait.

One layered costmap serves planner and controller: scans mark and clear it; its inflation uses
the footprint's inscribed radius, so a costmap cost reads as in Nav2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.navigation.control_types import (
    AckermannCommand,
    AckermannLimits,
    DiffDriveLimits,
    PoseCost,
    VelocityCommand,
)
from surveyor.navigation.costmap import INSCRIBED, NO_INFORMATION, Costmap
from surveyor.navigation.dwb import DwbController, DwbOptions
from surveyor.navigation.footprint import footprint_cost, rectangle_footprint
from surveyor.navigation.goal_checker import GoalChecker, GoalCheckerOptions
from surveyor.navigation.grid_planner import GridPlannerOptions, plan_grid
from surveyor.navigation.hybrid_astar import HybridAStarOptions, HybridAStarPlanner
from surveyor.navigation.inflation import InflationOptions
from surveyor.navigation.layered_costmap import LayeredCostmap, LayeredCostmapOptions
from surveyor.navigation.navigator import (
    Behaviour,
    ControlOutput,
    Navigator,
    NavigatorOptions,
    PlannedPath,
)
from surveyor.navigation.obstacle_layer import ObstacleLayerOptions
from surveyor.navigation.pure_pursuit import PurePursuitOptions, RegulatedPurePursuit
from surveyor.navigation.recovery import BackUp, Spin, ThreePointTurn, Wait
from surveyor.sim.closed_loop_config import ClosedLoopRobot, hokuyo_ust10lx, jackal_robot
from surveyor.sim.config import LidarConfig, RobotConfig

RobotName = Literal["diff", "jackal", "ackermann"]


@dataclass(frozen=True, slots=True)
class RobotSpec:
    name: RobotName
    robot: ClosedLoopRobot  # what the simulator drives
    lidar: LidarConfig
    footprint: F64  # (N, 2) robot frame

    @property
    def car(self) -> bool:
        return self.robot.drive.kind == "ackermann"

    def diff_limits(self) -> DiffDriveLimits:
        d = self.robot.drive
        return DiffDriveLimits(
            max_v=d.speed,
            min_v=-self.robot.max_reverse_speed,
            max_w=d.max_yaw_rate,
            acc_lim_v=d.max_accel,
            acc_lim_w=d.max_yaw_accel,
        )

    def car_limits(self) -> AckermannLimits:
        d = self.robot.drive
        return AckermannLimits(
            wheelbase=d.wheelbase,
            max_speed=d.speed,
            max_steering=d.max_steering,
            max_steering_rate=d.max_steering_rate,
            max_accel=d.max_accel,
        )


def robot_spec(name: RobotName) -> RobotSpec:
    """The robots ``surveyor navigate`` knows: the simulator's differential drive, the BARN
    Jackal, and its car (base_link on the rear axle)."""
    if name == "jackal":
        r = jackal_robot()
        return RobotSpec(name, r, hokuyo_ust10lx(), rectangle_footprint(r.length, r.width))
    if name == "ackermann":
        drive = RobotConfig(kind="ackermann", speed=1.5, max_accel=1.0)
        # a 1.6 × 0.9 m car whose rear axle is 0.3 m ahead of its back
        r = ClosedLoopRobot(
            drive=drive, max_reverse_speed=0.8, length=1.6, width=0.9, footprint_offset=0.5
        )
        lidar = LidarConfig(beams=720, max_range=20.0, offset=(1.0, 0.0, 0.0))
        return RobotSpec(name, r, lidar, rectangle_footprint(1.6, 0.9, 0.5))
    drive = RobotConfig(kind="diff_drive", speed=0.8, max_accel=1.0, max_yaw_rate=1.5)
    r = ClosedLoopRobot(drive=drive, max_reverse_speed=0.3, length=0.5, width=0.4)
    lidar = LidarConfig(beams=360, max_range=15.0, offset=(0.15, 0.0, 0.0))
    return RobotSpec("diff", r, lidar, rectangle_footprint(0.5, 0.4))


class StackOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    # how often (Hz) the stack reads a scan, updates the costmap and commands the robot
    control_rate: float = Field(10.0, gt=0.0)
    # costmap cell size (m) when no static map gives one
    resolution: float = Field(0.05, gt=0.0)
    # inflation beyond the inscribed radius (m) and its decay (1/m), as Nav2's inflation layer
    inflation_radius: float = Field(0.55, gt=0.0)
    cost_scaling_factor: float = Field(3.0, gt=0.0)
    # ranges (m) within which scans mark and clear obstacles (Nav2: 2.5 / 3.0); a costmap
    # update re-inflates the area they reach, so they set most of its cost
    obstacle_max_range: float = Field(4.0, gt=0.0)
    raytrace_max_range: float = Field(5.0, gt=0.0)
    # unknown cells are free for planning (no map given: the robot finds out as it goes)
    allow_unknown: bool = True
    # the cost weight of both planners: higher keeps paths away from obstacles
    cost_weight: float = Field(2.0, ge=0.0)
    goal_xy_tolerance: float = Field(0.25, gt=0.0)
    # seconds between a car's Hybrid-A* replans: a search costs tens of times a 2D one, and a
    # car's path through a known map changes little (the 2D planner uses navigator's period)
    car_replan_period: float = Field(5.0, gt=0.0)
    navigator: NavigatorOptions = Field(default_factory=NavigatorOptions)
    dwb: DwbOptions = Field(default_factory=DwbOptions)
    pure_pursuit: PurePursuitOptions = Field(default_factory=PurePursuitOptions)
    hybrid_astar: HybridAStarOptions = Field(default_factory=HybridAStarOptions)


def make_costmap(
    spec: RobotSpec, options: StackOptions, static: Costmap | None, bounds: tuple[float, ...]
) -> LayeredCostmap:
    """The global costmap: the static map's geometry, or ``bounds`` (x0, y0, x1, y1) without."""
    x0, y0, x1, y1 = bounds
    lo = ObstacleLayerOptions(
        obstacle_max_range=options.obstacle_max_range,
        raytrace_max_range=options.raytrace_max_range,
    )
    return LayeredCostmap(
        LayeredCostmapOptions(
            resolution=options.resolution,
            width=x1 - x0,
            height=y1 - y0,
            origin=(x0, y0),
            footprint=[tuple(p) for p in spec.footprint],
            obstacle_layers={"obstacles": lo},
            inflation=InflationOptions(
                inflation_radius=options.inflation_radius,
                cost_scaling_factor=options.cost_scaling_factor,
            ),
        ),
        static,
    )


def circumscribed_cost(
    inscribed: float, circumscribed: float, inflation_radius: float, scaling: float
) -> int:
    """The inflation's cost at the circumscribed radius: below it, no lethal cell is within
    that radius of the cell (0 when the inflation does not reach that far: no shortcut)."""
    if circumscribed > inflation_radius:
        return 0
    if circumscribed <= inscribed:
        return INSCRIBED
    return int((INSCRIBED - 1) * math.exp(-scaling * (circumscribed - inscribed)))


def _car_goal(planner: HybridAStarPlanner, start: F64, goal: F64) -> F64:
    """A car's goal pose: the given heading, or (NaN: any heading) the collision-free one of
    every 30° nearest the bearing from the start."""
    if math.isfinite(goal[2]):
        return goal
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    offsets = sorted(np.radians(np.arange(-180, 180, 30)), key=abs)
    for d in offsets:
        pose = np.array([goal[0], goal[1], math.remainder(bearing + d, 2 * math.pi)])
        if not planner.collides(pose):
            return pose
    return np.array([goal[0], goal[1], bearing])  # every heading collides: the planner says so


class _Dwb:
    def __init__(self, dwb: DwbController) -> None:
        self.dwb = dwb

    def set_plan(self, path: PlannedPath) -> None:
        self.dwb.set_plan(path.poses[:, :2])

    def compute(self, pose: F64, velocity: F64) -> ControlOutput:
        r = self.dwb.compute(pose, VelocityCommand(float(velocity[0]), float(velocity[1])))
        return ControlOutput(r.command, r.feasible)


class _Rpp:
    def __init__(self, rpp: RegulatedPurePursuit) -> None:
        self.rpp = rpp

    def set_plan(self, path: PlannedPath) -> None:
        self.rpp.set_plan(path.poses, path.directions)

    def compute(self, pose: F64, velocity: F64) -> ControlOutput:
        r = self.rpp.compute(pose, float(velocity[0]))
        return ControlOutput(r.velocity, r.status != "collision_ahead", r.status == "arrived")


class NavigationStack:
    """Costmap, planner, controller, recoveries and navigator of one robot."""

    def __init__(self, spec: RobotSpec, costmap: LayeredCostmap, options: StackOptions) -> None:
        self.spec = spec
        self.costmap = costmap
        self.options = options
        self.pose_cost: PoseCost = self._pose_cost
        self._last_pose = np.zeros(3)
        # one cell more: a lethal cell's square can overlap the footprint with its centre a
        # half diagonal outside it, and the inflation's distances are between cell centres
        self._circumscribed_cost = circumscribed_cost(
            costmap.inscribed_radius,
            costmap.circumscribed_radius + costmap.master.resolution,
            options.inflation_radius,
            options.cost_scaling_factor,
        )
        if spec.car:
            limits = spec.car_limits()
            rpp_opts = options.pure_pursuit.model_copy(
                update={
                    "desired_speed": min(options.pure_pursuit.desired_speed, limits.max_speed),
                    # to read the inflation's costs back as distances
                    "inscribed_radius": costmap.inscribed_radius,
                    "inflation_cost_scaling_factor": options.cost_scaling_factor,
                    "control_period": 1.0 / options.control_rate,
                }
            )
            controller: _Dwb | _Rpp = _Rpp(RegulatedPurePursuit(limits, self.pose_cost, rpp_opts))
            stop: VelocityCommand | AckermannCommand = VelocityCommand(0.0, 0.0)
        else:
            dwb_opts = options.dwb.model_copy(update={"control_period": 1.0 / options.control_rate})
            controller = _Dwb(DwbController(spec.diff_limits(), self.pose_cost, dwb_opts))
            stop = VelocityCommand(0.0, 0.0)
        nav_opts = options.navigator
        if spec.car:
            nav_opts = nav_opts.model_copy(update={"replan_period": options.car_replan_period})
        self.navigator = Navigator(
            self._plan,
            controller,
            GoalChecker(GoalCheckerOptions(xy_tolerance=options.goal_xy_tolerance)),
            self._recoveries,
            self._clear,
            stop,
            nav_opts,
        )

    def _pose_cost(self, poses: F64) -> np.ndarray:
        """The cost under the footprint at each pose. A pose whose centre cost is below the
        inflation's cost at the circumscribed radius has no lethal cell within that radius, so
        its footprint cannot touch one: only the others get the full footprint check (the
        shortcut of Nav2's collision checkers)."""
        master = self.costmap.master
        unknown = 0 if self.options.allow_unknown else NO_INFORMATION
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        centre = master.cost_at(p[:, :2], outside=NO_INFORMATION)
        if unknown == 0:
            centre = np.where(centre == NO_INFORMATION, np.uint8(0), centre)
        out = centre.copy()
        need = centre >= self._circumscribed_cost
        if need.any():
            out[need] = footprint_cost(master, p[need], self.spec.footprint, unknown_cost=unknown)
        return out

    def _plan(self, start: F64, goal: F64) -> PlannedPath:
        o = self.options
        master = self.costmap.master
        if self.spec.car:
            r = self.spec.robot
            hopts = o.hybrid_astar.model_copy(
                update={
                    "min_turning_radius": self.spec.car_limits().min_turning_radius,
                    "length": r.length,
                    "width": r.width,
                    "rear_axle_offset": r.length / 2 - r.footprint_offset,
                    "allow_unknown": o.allow_unknown,
                    "cost_weight": o.cost_weight,
                }
            )
            planner = HybridAStarPlanner(master, hopts)
            hp = planner.plan(start, _car_goal(planner, start, goal))
            # The planner flags the motion from each pose to the next; the controller wants the
            # motion that reaches each pose.
            d = hp.directions.astype(np.float64)
            reaching = np.concatenate([d[:1], d[:-1]]) if len(d) else d
            return PlannedPath(hp.poses, reaching)
        gp = plan_grid(
            master,
            start[:2],
            goal[:2],
            GridPlannerOptions(allow_unknown=o.allow_unknown, cost_weight=o.cost_weight),
        )
        return PlannedPath(gp.points)

    def _recoveries(self) -> list[Behaviour]:
        if self.spec.car:
            lim = self.spec.car_limits()
            return [ThreePointTurn(lim, self.pose_cost), Wait(2.0)]
        lim = self.spec.diff_limits()
        return [
            Spin(math.pi / 2, lim, self.pose_cost),
            BackUp(0.3, 0.15, lim, self.pose_cost),
            Wait(2.0),
        ]

    def _clear(self) -> None:
        """Nav2's clear-costmap recovery: forget obstacles seen beyond 1.5 m of the robot (the
        scans see them again if they are there)."""
        self.costmap.clear(self._last_pose, 1.5, outside=True)

    def remember_pose(self, pose: F64) -> None:
        self._last_pose = np.asarray(pose, float).copy()
