"""``surveyor barn``: the BARN protocol on Gazebo worlds (Perille et al. 2020, the BARN Challenge).

A Jackal starts at (-2, 3) facing +y and must reach (-2, 13), 10 m ahead through the world's
cylinders, within 100 s and without touching one; it is given no map and perceives the
cylinders only through its simulated 270° LiDAR (the stack never reads the world file). A run
succeeds within 1 m of the goal. Its score is :func:`surveyor.eval.barn_score.run_score` with
t_opt from the world's reference path (``path_files/path_N.npy`` beside ``worlds/``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.errors import InputError
from surveyor.eval.barn_score import optimal_time, reference_length, run_score, summarise
from surveyor.io.barn_files import read_barn_path
from surveyor.pipelines.navigate_job import navigation_report, write_navigation_products
from surveyor.pipelines.navigate_loop import NavigationRequest, run_navigation
from surveyor.pipelines.navigation_stack import StackOptions
from surveyor.pipelines.navigation_world import load_world
from surveyor.pipelines.products import Products

BARN_START = np.array([-2.0, 3.0, math.pi / 2])
BARN_GOAL = np.array([-2.0, 13.0, np.nan])
BARN_TIME_LIMIT = 100.0
BARN_GOAL_RADIUS = 1.0

WorldDone = Callable[[dict[str, Any]], None]


def barn_path_file(world_file: Path) -> Path:
    """``.../worlds/world_N.world`` → ``.../path_files/path_N.npy``."""
    m = re.fullmatch(r"world_(\d+)\.world", world_file.name)
    if m is None:
        raise InputError(str(world_file), "a BARN world is named world_N.world")
    return world_file.parent.parent / "path_files" / f"path_{m.group(1)}.npy"


def barn_request(options: StackOptions | None = None, seed: int = 0) -> NavigationRequest:
    opts = (options or StackOptions()).model_copy(update={"goal_xy_tolerance": BARN_GOAL_RADIUS})
    return NavigationRequest(
        [BARN_GOAL],
        robot="jackal",
        pose_source="truth",
        start=BARN_START,
        time_limit=BARN_TIME_LIMIT,
        seed=seed,
        use_map=False,
        options=opts,
    )


def run_world(world_file: Path, out_dir: Path | None, request: NavigationRequest) -> dict[str, Any]:
    """One BARN world: its status, time, score (and its products in ``out_dir``)."""
    path = read_barn_path(barn_path_file(world_file))
    t_opt = optimal_time(reference_length(BARN_START, path, BARN_GOAL))
    world = load_world(str(world_file), request.options.resolution)
    run = run_navigation(request, world)
    score = run_score(run.status == "succeeded", run.seconds, t_opt)
    row = {
        "world": world_file.stem,
        "status": run.status,
        "reason": run.reason,
        "time_s": round(run.seconds, 2),
        "t_opt_s": round(t_opt, 3),
        "score": round(score, 4),
        "min_clearance_m": None if not math.isfinite(run.min_clearance) else run.min_clearance,
        "recoveries": run.stack.navigator.stats.recoveries,
        "wall_seconds": round(run.wall_seconds, 2),
    }
    if out_dir is not None:
        report = navigation_report(request, world, run) | {"barn": row}
        write_navigation_products(Products(out_dir / world_file.stem), world, run, report)
    return row


def run_barn(
    world_files: Sequence[Path],
    out_dir: Path,
    options: StackOptions | None = None,
    products: bool = True,
    done: WorldDone | None = None,
) -> dict[str, Any]:
    """Every world in turn; writes ``barn.json`` (per world and the summary) into ``out_dir``."""
    request = barn_request(options)
    rows = []
    for f in world_files:
        row = run_world(Path(f), out_dir if products else None, request)
        rows.append(row)
        if done is not None:
            done(row)
    s = summarise([r["status"] for r in rows], [r["score"] for r in rows])
    sim_s = sum(r["time_s"] for r in rows)
    wall = sum(r["wall_seconds"] for r in rows)
    result = {
        "worlds": rows,
        "mean_score": s.mean_score,
        "success_rate": s.success_rate,
        "collision_rate": s.collision_rate,
        "timeout_rate": s.timeout_rate,
        "real_time_factor": sim_s / wall if wall > 0 else None,
        "options": request.options.model_dump(),
    }
    Products(out_dir).report(result, "barn.json")
    return result
