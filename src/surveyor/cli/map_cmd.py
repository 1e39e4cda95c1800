"""``surveyor map INPUT -o DIR``: 2D SLAM over a log, writing map, trajectory and report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, job_progress, log_input, rtf_progress, say
from surveyor.core.config import load_config
from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.map_job import map_log
from surveyor.pipelines.profiles import AUTO, ProfileChoice


def register(app: typer.Typer) -> None:
    @app.command("map")
    def map_cmd(
        log: Annotated[Path, typer.Argument(help="ROS 1/2 bag, MCAP, CARMEN log or sim output.")],
        out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")],
        config: Annotated[Path | None, typer.Option(help="YAML config file.")] = None,
        set_: Annotated[
            list[str] | None,
            typer.Option("--set", help="Override key.path=value (repeat for several)."),
        ] = None,
        profile: Annotated[
            str,
            typer.Option(
                help="Profile: auto (chosen from the log), none, or a name "
                "(surveyor config profiles)."
            ),
        ] = AUTO,
        scan_topic: Annotated[str | None, typer.Option(help="LaserScan topic.")] = None,
        odom_topic: Annotated[str | None, typer.Option(help="Odometry topic.")] = None,
        no_odometry: Annotated[
            bool, typer.Option("--no-odometry", help="Laser-only mapping.")
        ] = False,
        quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
    ) -> None:
        """Build an occupancy-grid map and an optimized trajectory from LOG."""
        with cli_errors():
            overrides = list(set_ or [])
            if scan_topic:
                overrides.append(f"input.scan_topic={scan_topic}")
            if odom_topic:
                overrides.append(f"input.odom_topic={odom_topic}")
            if no_odometry:
                overrides.append("input.use_odometry=false")
            log = log_input(log)  # a `surveyor sim` output folder: its sim.mcap
            cfg = load_config(MapConfig, config, overrides)
            with job_progress("mapping", "scans", quiet) as bar:
                task = bar.add_task("reading the log", total=None, rtf="")
                progress = rtf_progress(bar, task, digits=1, every=25, description="matching scans")

                def on_phase(name: str) -> None:
                    bar.update(task, description=name)

                def on_profile(choice: ProfileChoice) -> None:
                    say(choice.summary())

                result = map_log(log, out, cfg, progress, profile, on_profile, on_phase)
            r = result.report
            for w in result.warnings:
                say(f"warning: {w}", style="yellow")
            skipped = sum(r["messages_skipped"].values())  # type: ignore[union-attr]
            say(
                f"{r['scans_used']} scans → {r['nodes']} nodes, {r['submaps']} submaps, "
                f"{r['loop_closure_constraints']} loop closures; {skipped} messages skipped; "
                f"{r['wall_seconds']:.1f} s wall, {r['real_time_factor']:.1f}x real time"
            )
            say(
                f"map: {out / 'map.yaml'} (+ map.pgm, map.png); trajectory: "
                f"{out / 'trajectory.tum'} (+ scan_poses.tum, the scanner's); "
                f"report: {out / 'report.json'}"
            )
