"""``surveyor navigate``: drive a simulated robot to goals and write what happened.

Products: ``report.json`` (status succeeded / collided / timeout / failed and why, time, path
length, least clearance, plans, replans, recoveries, controller time per step, the events),
``path.png`` (obstacles, the last costmap, plans, the driven path, footprint snapshots, a scale
bar) and ``run.mcap`` (/scan, /tf, /costmap, /plan, /cmd_vel) that Foxglove opens.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.errors import SurveyorError
from surveyor.core.messages import LaserScan, PoseArray, TransformStamped, Twist
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, occupancy_grid_message
from surveyor.navigation.costmap import NO_INFORMATION
from surveyor.pipelines.navigate_loop import NavigationRequest, NavigationRun, run_navigation
from surveyor.pipelines.navigation_world import NavigationWorld, load_world
from surveyor.pipelines.products import Products


def path_length(truth: np.ndarray) -> float:
    if len(truth) < 2:
        return 0.0
    return float(np.hypot(*np.diff(truth[:, 1:3], axis=0).T).sum())


def navigation_report(
    request: NavigationRequest, world: NavigationWorld, run: NavigationRun
) -> dict[str, Any]:
    st = run.stack.navigator.stats
    ms = np.array(st.controller_seconds) * 1e3
    return {
        "world": world.name,
        "robot": request.robot,
        "pose_source": request.pose_source,
        "map_given": bool(request.use_map and world.occupancy is not None),
        "start": [float(v) for v in run.truth[0, 1:]] if len(run.truth) else None,
        "goals": [[float(v) for v in g] for g in request.goals],
        "goals_reached": int(sum(e["event"] == "goal_reached" for e in st.events)),
        "status": run.status,
        "reason": run.reason,
        "time_s": round(run.seconds, 3),
        "time_limit_s": request.time_limit,
        "path_length_m": round(path_length(run.truth), 3),
        "min_clearance_m": None if not np.isfinite(run.min_clearance) else run.min_clearance,
        "plans": st.plans,
        "replans": st.replans,
        "planning_failures": st.planning_failures,
        "recoveries": st.recoveries,
        "controller_ms_p50": float(np.median(ms)) if len(ms) else None,
        "controller_ms_p95": float(np.percentile(ms, 95)) if len(ms) else None,
        "commands": len(run.commands),
        "command_extremes": command_extremes(run),
        "command_rate_hz": _rate(run.commands[:, 0]) if len(run.commands) > 2 else None,
        "events": st.events,
        "wall_seconds": run.wall_seconds,
        "real_time_factor": run.seconds / run.wall_seconds if run.wall_seconds > 0 else None,
        "options": request.options.model_dump(),
    }


def command_extremes(run: NavigationRun) -> dict[str, float] | None:
    """The largest command values and rates sent to the robot: a car's speed, steering angle,
    steering rate and acceleration; a differential drive's speed, yaw rate, acceleration."""
    c = run.commands
    if len(c) < 2:
        return None
    dt = np.diff(c[:, 0])
    ok = dt > 0
    rate = np.abs(np.diff(c[:, 1:], axis=0))[ok] / dt[ok, None]
    second = "steering" if run.stack.spec.car else "yaw_rate"
    out = {
        "speed": float(np.abs(c[:, 1]).max()),
        second: float(np.abs(c[:, 2]).max()),
        "acceleration": float(rate[:, 0].max()) if len(rate) else 0.0,
    }
    out[f"{second}_rate"] = float(rate[:, 1].max()) if len(rate) else 0.0
    return out


def _rate(stamps: np.ndarray) -> float:
    d = np.diff(stamps)
    d = d[d > 0]
    return float(1.0 / np.median(d)) if len(d) else 0.0


def navigate(
    world_spec: str, request: NavigationRequest, out_dir: str | Path, progress: Any = None
) -> dict[str, Any]:
    """Load the world, drive, write the products; returns the report. A world or request that
    cannot be run still leaves a report.json saying why (status ``error``), then raises."""
    products = Products(out_dir)
    try:
        world = load_world(world_spec, request.options.resolution)
        run = run_navigation(request, world, progress)
    except SurveyorError as e:
        products.report({"world": world_spec, "status": "error", "reason": str(e)})
        raise
    report = navigation_report(request, world, run)
    write_navigation_products(products, world, run, report)
    return report


def write_navigation_products(
    products: Products, world: NavigationWorld, run: NavigationRun, report: dict[str, Any]
) -> None:
    from surveyor.viz.navigation_plot import plot_navigation

    plot_navigation(
        world.obstacles.segments,
        world.obstacles.circles,
        run.stack.costmap.master,
        [p for _, p in run.plans],
        run.truth,
        run.stack.spec.footprint,
        [np.asarray(g) for g in report["goals"]],
        products.path("path.png"),
        title=_title(report),
    )
    products.record("path.png")
    _write_mcap(products, run)
    products.report(report)


def _title(r: dict[str, Any]) -> str:
    return f"{r['world']}, {r['robot']}: {r['status']} in {r['time_s']:.1f} s"


def _costmap_message(run: NavigationRun, stamp: float) -> Any:
    cm = run.stack.costmap.master
    c = cm.costs.astype(np.float64)
    grid = np.where(cm.costs == NO_INFORMATION, np.nan, np.minimum(c, 254.0) / 254.0)
    return occupancy_grid_message(grid, cm.resolution, (*cm.origin, 0.0), stamp)


def _write_mcap(products: Products, run: NavigationRun) -> None:
    sim = run.sim
    lidar = sim.lidar
    angle_min = float(sim.beam_angles[0])
    inc = float(sim.beam_angles[1] - sim.beam_angles[0]) if len(sim.beam_angles) > 1 else 0.0
    mount = np.asarray(lidar.offset, float)
    with Ros2McapWriter(products.path("run.mcap")) as w:
        w.write(
            "/tf_static",
            TransformStamped(
                0.0, "base_link", "laser", np.array([*mount[:2], 0.0]), _quat(mount[2]), static=True
            ),
        )
        for (t, x, y, yaw), (_, ranges) in zip(run.truth, run.scans, strict=True):
            w.write(
                "/tf", TransformStamped(t, "map", "base_link", np.array([x, y, 0.0]), _quat(yaw))
            )
            w.write(
                "/scan",
                LaserScan(
                    t,
                    "laser",
                    angle_min,
                    inc,
                    ranges.astype(np.float32),
                    lidar.min_range,
                    lidar.max_range,
                ),
            )
        for t, v, s in run.commands:
            w.write(
                "/cmd_vel", Twist(t, "base_link", np.array([v, 0.0, 0.0]), np.array([0.0, 0.0, s]))
            )
        for t, plan in run.plans:
            poses = plan if plan.shape[1] == 3 else _with_headings(plan)
            w.write("/plan", PoseArray(t, "map", poses))
        w.write("/costmap", _costmap_message(run, float(run.seconds)))
    products.record("run.mcap")


def _quat(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw)])


def _with_headings(xy: np.ndarray) -> np.ndarray:
    d = np.diff(xy, axis=0, append=xy[-1:] + (xy[-1:] - xy[-2:-1] if len(xy) > 1 else 0))
    return np.column_stack([xy, np.arctan2(d[:, 1], d[:, 0])])
