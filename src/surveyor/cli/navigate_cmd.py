"""``surveyor navigate WORLD --goal x,y[,yaw] -o DIR`` and ``surveyor barn WORLDS... -o DIR``:
drive a simulated robot with the navigation stack in the loop."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, interrupted, make_console, out_folder, say
from surveyor.core.errors import ConfigError

out_console = make_console()
ROBOTS = ("diff", "jackal", "ackermann")
POSE_SOURCES = ("truth", "odom", "amcl")


# ``--set KEY=VALUE`` of both commands: an option of the navigation stack (StackOptions).
SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", metavar="KEY=VALUE", help="a stack option; repeat for several"),
]


def parse_goal(text: str, what: str = "--goal") -> list[float]:
    """``x,y`` or ``x,y,yaw`` (m, m, rad); a missing yaw is NaN (any heading)."""
    try:
        v = [float(s) for s in text.split(",")]
    except ValueError:
        raise ConfigError(f"{what} {text!r}: expected x,y or x,y,yaw (numbers)") from None
    if len(v) not in (2, 3) or not all(math.isfinite(a) for a in v):
        raise ConfigError(f"{what} {text!r}: expected x,y or x,y,yaw (finite numbers)")
    return v if len(v) == 3 else [*v, math.nan]


def navigate(
    world: Annotated[
        str, typer.Argument(metavar="WORLD", help="built-in world, a map .yaml or an SDF .world")
    ],
    goal: Annotated[str, typer.Option(metavar="X,Y[,YAW]", help="the final goal (m, rad)")],
    out: Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="output folder")],
    via: Annotated[
        list[str] | None,
        typer.Option(metavar="X,Y[,YAW]", help="an intermediate goal, in order; repeat"),
    ] = None,
    start: Annotated[
        str | None, typer.Option(metavar="X,Y,YAW", help="start pose (default: the world's)")
    ] = None,
    robot: Annotated[str, typer.Option(metavar="NAME", help="diff, jackal or ackermann")] = "diff",
    pose_source: Annotated[
        str, typer.Option(metavar="SOURCE", help="truth, odom or amcl (on the world's map)")
    ] = "truth",
    no_map: Annotated[
        bool, typer.Option("--no-map", help="give the robot no map: it sees only its LiDAR")
    ] = False,
    time_limit: Annotated[float, typer.Option(metavar="S", help="simulated seconds")] = 300.0,
    seed: Annotated[int, typer.Option(metavar="N", help="sensor noise seed")] = 0,
    overrides: SetOption = None,
) -> None:
    """Drive to the goals: report.json, path.png and run.mcap in the output folder."""
    t0 = time.perf_counter()
    with cli_errors(), interrupted(out, t0, "the run was not finished"):
        import numpy as np

        from surveyor.core.config import load_config
        from surveyor.pipelines.navigate_job import navigate as run
        from surveyor.pipelines.navigate_loop import NavigationRequest
        from surveyor.pipelines.navigation_stack import StackOptions

        if robot not in ROBOTS:
            raise ConfigError(f"--robot {robot!r}: one of {', '.join(ROBOTS)}")
        if pose_source not in POSE_SOURCES:
            raise ConfigError(f"--pose-source {pose_source!r}: one of {', '.join(POSE_SOURCES)}")
        goals = [np.array(parse_goal(g, "--via")) for g in via or []]
        goals.append(np.array(parse_goal(goal)))
        start_pose = None
        if start is not None:
            s = parse_goal(start, "--start")
            if not math.isfinite(s[2]):
                raise ConfigError(f"--start {start!r}: expected x,y,yaw")
            start_pose = np.array(s)
        request = NavigationRequest(
            goals,
            robot=robot,  # type: ignore[arg-type]
            pose_source=pose_source,  # type: ignore[arg-type]
            start=start_pose,
            time_limit=time_limit,
            seed=seed,
            use_map=not no_map,
            options=load_config(StackOptions, None, list(overrides or [])),
        )
        report = run(world, request, out_folder(out))
        line = (
            f"{report['status']}: {report['goals_reached']} of {len(goals)} goals in "
            f"{report['time_s']:.1f} s, {report['path_length_m']:.1f} m driven, "
            f"{report['replans']} replans, {report['recoveries']} recoveries"
        )
        say(line + (f" ({report['reason']})" if report["reason"] else ""), out=out_console)
        say(f"report: {out / 'report.json'}; picture: {out / 'path.png'}", out=out_console)
        if report["status"] != "succeeded":
            raise typer.Exit(1)


def barn(
    worlds: Annotated[list[Path], typer.Argument(metavar="WORLD_FILES", help="BARN .world files")],
    out: Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="output folder")],
    products: Annotated[
        bool, typer.Option("--products/--no-products", help="per-world report, path.png, mcap")
    ] = True,
    overrides: SetOption = None,
) -> None:
    """Run the BARN protocol on each world; print a table and the mean score; barn.json."""
    t0 = time.perf_counter()
    with cli_errors(), interrupted(out, t0, "the benchmark was not finished"):
        from surveyor.core.config import load_config
        from surveyor.pipelines.barn_job import run_barn
        from surveyor.pipelines.navigation_stack import StackOptions

        opts = load_config(StackOptions, None, list(overrides or []))
        say(f"{'world':<12} {'status':<10} {'time (s)':>8} {'score':>6}", out=out_console)

        def row(r: dict[str, object]) -> None:
            say(
                f"{r['world']!s:<12} {r['status']!s:<10} {r['time_s']:>8.1f} {r['score']:>6.3f}",
                out=out_console,
            )

        res = run_barn(worlds, out_folder(out), opts, products, row)
        say(
            f"mean score {res['mean_score']:.3f}; success {100 * res['success_rate']:.0f} %, "
            f"collision {100 * res['collision_rate']:.0f} %, "
            f"timeout {100 * res['timeout_rate']:.0f} %; {res['real_time_factor']:.1f}x real time",
            out=out_console,
        )
        say(f"results: {out / 'barn.json'}", out=out_console)


def register(app: typer.Typer) -> None:
    app.command("navigate", help="Drive a simulated robot to goals with the navigation stack.")(
        navigate
    )
    app.command("barn", help="The BARN navigation benchmark on Gazebo worlds.")(barn)
