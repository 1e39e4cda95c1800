"""Navigation in the closed loop: BARN, the office with AMCL, the car with intermediate goals.

    .venv/bin/python benchmarks/bench_navigation.py --data ../shared/data [--only barn office car]

- BARN: the 30 worlds of ``navigation/barn/`` through ``surveyor barn``'s job (Jackal, no map,
  LiDAR only, 100 s, score per the protocol). Target (issue 15): success ≥ 90 %, mean score
  ≥ 0.30 (goal ≥ 0.40); ≥ 10× faster than real time.
- Office, AMCL in the loop: 20 random goals (seeded), each reachable on the world's map with
  0.6 m of clearance, driven one after the other from where the last run ended; the stack sees
  AMCL's pose on the rasterized map. Target: ≥ 19 reached, no collision.
- Car: the office's car route as intermediate goals, Hybrid-A* + Regulated Pure Pursuit + the
  50 Hz speed controller. Target: all reached, no command outside the limits.
Replaces the ``## Navigation (bench-navigation)`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_cli import load_average as _load
from results_file import write_section
from scipy import ndimage

from surveyor.navigation.grid_planner import PlanningError, plan_grid
from surveyor.navigation.static_layer import static_costmap
from surveyor.pipelines.barn_job import run_barn
from surveyor.pipelines.navigate_job import command_extremes
from surveyor.pipelines.navigate_loop import NavigationRequest, run_navigation
from surveyor.pipelines.navigation_stack import robot_spec
from surveyor.pipelines.navigation_world import load_world

SECTION = "## Navigation (bench-navigation)"


def bench_barn(data: Path, out: Path) -> dict[str, Any]:
    worlds = sorted(
        (data / "navigation" / "barn" / "worlds").glob("world_*.world"),
        key=lambda p: int(p.stem.split("_")[1]),
    )
    c0, w0 = time.process_time(), time.perf_counter()
    res = run_barn(worlds, out / "barn", products=False)
    res["cpu_seconds"] = time.process_time() - c0
    res["wall_total"] = time.perf_counter() - w0
    return res


def random_goals(n: int, seed: int, clearance: float = 0.6) -> list[np.ndarray]:
    """``n`` goals on free cells ≥ ``clearance`` from walls, reachable from the office start."""
    world = load_world("office")
    occ = world.occupancy
    assert occ is not None and world.start is not None
    free = occ.grid < 0.5
    dist = ndimage.distance_transform_edt(free) * occ.resolution
    cells = np.argwhere(dist >= clearance)
    costs = static_costmap(occ.grid, occ.resolution, occ.origin)
    rng = np.random.default_rng(seed)
    goals: list[np.ndarray] = []
    while len(goals) < n:
        iy, ix = cells[rng.integers(len(cells))]
        xy = np.array([occ.origin[0], occ.origin[1]]) + (np.array([ix, iy]) + 0.5) * occ.resolution
        try:
            plan_grid(costs, world.start[:2], xy)
        except PlanningError:
            continue  # outside the building, or walled off
        goals.append(np.array([xy[0], xy[1], np.nan]))
    return goals


def bench_office(n: int, seed: int) -> dict[str, Any]:
    world = load_world("office")
    goals = random_goals(n, seed)
    start = world.start
    rows = []
    for k, g in enumerate(goals):
        req = NavigationRequest(
            [g], robot="diff", pose_source="amcl", start=start, time_limit=200.0, seed=seed + k
        )
        run = run_navigation(req, world)
        ms = np.array(run.stack.navigator.stats.controller_seconds) * 1e3
        rows.append(
            {
                "goal": [round(float(g[0]), 2), round(float(g[1]), 2)],
                "status": run.status,
                "reason": run.reason,
                "time_s": run.seconds,
                "wall_s": run.wall_seconds,
                "clearance_m": run.min_clearance,
                "loc_error_m": float(np.hypot(*(run.truth[-1, 1:3] - run.estimate[-1, 1:3]))),
                "recoveries": run.stack.navigator.stats.recoveries,
                "ctrl_p50_ms": float(np.median(ms)) if len(ms) else float("nan"),
            }
        )
        start = run.truth[-1, 1:4].copy()
        print(f"  office goal {k}: {rows[-1]['status']} {run.seconds:.1f} s", flush=True)
    return {"rows": rows, "goals": goals}


def bench_car() -> dict[str, Any]:
    world = load_world("office")
    goals = [
        np.array([22.5, 10.1, 0.0]),
        np.array([24.7, 5.2, -np.pi / 2]),
        np.array([13.7, 4.5, np.pi]),
        np.array([4.0, 7.9, np.pi / 2]),
    ]
    req = NavigationRequest(
        goals, robot="ackermann", start=np.array([10.0, 10.1, 0.0]), time_limit=400.0
    )
    c0 = time.process_time()
    run = run_navigation(req, world)
    st = run.stack.navigator.stats
    reached = sum(e["event"] == "goal_reached" for e in st.events)
    return {
        "status": run.status,
        "reason": run.reason,
        "reached": reached,
        "goals": len(goals),
        "time_s": run.seconds,
        "wall_s": run.wall_seconds,
        "cpu_s": time.process_time() - c0,
        "clearance_m": run.min_clearance,
        "recoveries": st.recoveries,
        "extremes": command_extremes(run),
        "rate_hz": float(1.0 / np.median(np.diff(run.commands[:, 0]))),
        "limits": robot_spec("ackermann").car_limits().model_dump(),
    }


def _barn_text(r: dict[str, Any]) -> list[str]:
    rows = r["worlds"]
    sim = sum(w["time_s"] for w in rows)
    lines = [
        "BARN, 30 worlds (`navigation/barn/worlds/world_{0,10,...,290}.world`), Jackal, no map, "
        "270° LiDAR, pose from the simulator's truth, 100 s limit:",
        "",
        "| success | collision | timeout | mean score | target | real-time factor (wall) | (CPU) |",
        "|---:|---:|---:|---:|---|---:|---:|",
        f"| {100 * r['success_rate']:.0f} % | {100 * r['collision_rate']:.0f} % | "
        f"{100 * r['timeout_rate']:.0f} % | {r['mean_score']:.3f} | ≥ 90 %, ≥ 0.30 (goal 0.40) "
        f"| {sim / r['wall_total']:.1f}x | {sim / r['cpu_seconds']:.1f}x |",
        "",
        "| world | status | time (s) | t_opt (s) | score | least clearance (m) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for w in rows:
        clr = w["min_clearance_m"]
        lines.append(
            f"| {w['world']} | {w['status']} | {w['time_s']:.1f} | {w['t_opt_s']:.2f} | "
            f"{w['score']:.3f} | {'—' if clr is None else f'{clr:.3f}'} |"
        )
    return lines


def _office_text(r: dict[str, Any]) -> list[str]:
    rows = r["rows"]
    ok = sum(x["status"] == "succeeded" for x in rows)
    coll = sum(x["status"] == "collided" for x in rows)
    lines = [
        f"Office, AMCL in the loop, {len(rows)} random reachable goals (seed 7): **{ok} reached**,"
        f" {coll} collisions (target ≥ 19, none).",
        "",
        "| goal (x, y) | status | time (s) | least clearance (m) | AMCL error at the end (m) "
        "| recoveries | controller p50 (ms) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for x in rows:
        lines.append(
            f"| {x['goal'][0]:.2f}, {x['goal'][1]:.2f} | {x['status']} | {x['time_s']:.1f} | "
            f"{x['clearance_m']:.3f} | {x['loc_error_m']:.3f} | {x['recoveries']} | "
            f"{x['ctrl_p50_ms']:.2f} |"
        )
    return lines


def _car_text(r: dict[str, Any]) -> list[str]:
    e, lim = r["extremes"], r["limits"]
    return [
        f"Car (Ackermann, min turning radius {lim['wheelbase'] / np.tan(lim['max_steering']):.2f}"
        f" m) through the office's corridor and rooms, {r['goals']} goals: {r['status']}, "
        f"{r['reached']} reached in {r['time_s']:.1f} s, least clearance "
        f"{r['clearance_m']:.3f} m, {r['recoveries']} recoveries; commands at "
        f"{r['rate_hz']:.1f} Hz. Largest command values against the limits: steering "
        f"{e['steering']:.3f} / {lim['max_steering']:.3f} rad, steering rate "
        f"{e['steering_rate']:.3f} / {lim['max_steering_rate']:.3f} rad/s, acceleration "
        f"{e['acceleration']:.3f} / {lim['max_accel']:.3f} m/s², speed {e['speed']:.3f} / "
        f"{lim['max_speed']:.3f} m/s. Wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s.",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/out/navigation"))
    ap.add_argument("--only", nargs="*", default=["barn", "office", "car"])
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    load0 = _load()
    parts: list[str] = []
    if "barn" in args.only:
        parts += _barn_text(bench_barn(args.data, args.out)) + [""]
    if "office" in args.only:
        parts += _office_text(bench_office(20, 7)) + [""]
    if "car" in args.only:
        parts += _car_text(bench_car()) + [""]
    head = [
        f"Command: `make bench-navigation` (`benchmarks/bench_navigation.py --data {args.data}`)  ",
        f"Date: {dt.date.today()}; Python {platform.python_version()}, {os.cpu_count()} cores "
        f"(shared: 1-min load average {load0} at the start, {_load()} at the end). The "
        "simulator is kinematic (commands within acceleration and steering-rate limits, exact "
        "arcs, no wheel slip or contact physics); BARN figures are therefore not those of the "
        "challenge's Gazebo runs.",
        "",
    ]
    text = "\n".join(head + parts)
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
