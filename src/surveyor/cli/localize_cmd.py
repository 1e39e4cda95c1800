"""``surveyor localize MAP LOG -o DIR``: the robot's poses in a known map."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from surveyor.cli.common import cli_errors, job_progress, log_input, rtf_progress, say
from surveyor.core.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np


def parse_pose(text: str) -> np.ndarray:
    """``x,y,yaw`` (m, m, rad) as a pose."""
    import numpy as np

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(f"--initial-pose {text!r}: expected x,y,yaw (numbers)") from None
    if len(values) != 3 or not np.all(np.isfinite(values)):
        raise ConfigError(f"--initial-pose {text!r}: expected x,y,yaw (three finite numbers)")
    return np.array(values)


def register(app: typer.Typer) -> None:
    @app.command("localize")
    def localize_cmd(
        map_path: Annotated[
            Path, typer.Argument(metavar="MAP", help="map.yaml or a `surveyor map` output folder.")
        ],
        log: Annotated[
            Path,
            typer.Argument(metavar="LOG", help="ROS 1/2 bag, MCAP, CARMEN log or sim output."),
        ],
        out: Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="Output folder.")],
        initial_pose: Annotated[
            str | None,
            typer.Option(
                metavar="X,Y,YAW", help="Known start pose x,y,yaw (m, m, rad) in the map frame."
            ),
        ] = None,
        global_: Annotated[
            bool, typer.Option("--global", help="Global localization: no initial pose.")
        ] = False,
        method: Annotated[
            str, typer.Option(metavar="METHOD", help="amcl or frozen (the saved SLAM map).")
        ] = "amcl",
        set_: Annotated[
            list[str] | None,
            typer.Option(
                "--set",
                metavar="KEY=VALUE",
                help="An option of the method, key=value (AMCL's, or the frozen method's, "
                "e.g. correction_filter.gate_probability=0.999); repeat for several.",
            ),
        ] = None,
        start: Annotated[
            float | None,
            typer.Option(metavar="S", help="Use the log from this many seconds after its start."),
        ] = None,
        end: Annotated[
            float | None,
            typer.Option(metavar="S", help="Use the log up to this many seconds after its start."),
        ] = None,
        quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    ) -> None:
        """Localize the robot of LOG in MAP: trajectory.tum, fused.tum, report.json,
        localization.png and run.mcap in the output folder."""
        from surveyor.core.config import load_config
        from surveyor.localization.amcl_options import AmclOptions
        from surveyor.localization.frozen_map import FrozenMapOptions
        from surveyor.pipelines.localize_job import LocalizationInput, localize_log

        with cli_errors():
            if method not in ("amcl", "frozen"):
                raise ConfigError(f"--method {method!r}: amcl or frozen")
            if (initial_pose is None) == (not global_):
                raise ConfigError("give either --initial-pose x,y,yaw or --global")
            overrides = list(set_ or [])
            request = LocalizationInput(
                map_path,
                log_input(log),
                method,  # type: ignore[arg-type]
                None if initial_pose is None else parse_pose(initial_pose),
                global_,
                load_config(AmclOptions, None, overrides if method == "amcl" else []),
                load_config(FrozenMapOptions, None, overrides if method == "frozen" else []),
                start=start,
                end=end,
            )
            with job_progress("localizing", "scans", quiet) as bar:
                task = bar.add_task("reading the log", total=None, rtf="")
                progress = rtf_progress(bar, task, digits=1, every=25, description=method)
                result = localize_log(request, out, progress)
            r = result.report
            for w in result.warnings:
                say(f"warning: {w}", style="yellow")
            say(
                f"{r['scans_localized']} of {r['scans_read']} scans localized ({method}); "
                f"{r['wall_seconds']:.1f} s wall, {r['real_time_factor']:.1f}x real time"
            )
            say(f"trajectory: {out / 'trajectory.tum'}; report: {out / 'report.json'}")
