"""``surveyor map3d INPUT -o DIR``: a 3D terrain map (OctoMap octree), the accumulated cloud and
the LiDAR trajectory from point clouds.

INPUT is a bag/MCAP with PointCloud2 (and IMU if any), a KITTI sequence folder (``*.bin``, or
its ``velodyne/`` folder) or a ``surveyor sim --world terrain`` output. Writes ``map.bt``,
``cloud.ply``, ``trajectory.tum``, ``terrain_top.png``, ``terrain_view.png``, ``config.yaml`` and
``report.json``. The job is :func:`surveyor.pipelines.map3d_job.run_map3d`; this module parses
and prints.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from surveyor.cli.common import (
    SET_HELP,
    cli_errors,
    interrupted,
    job_progress,
    log_input,
    out_folder,
    say,
    say_prefixed,
    stop_on_signal,
)

if TYPE_CHECKING:
    from surveyor.pipelines.map3d_job import Map3dRun

InputArg = Annotated[
    Path,
    typer.Argument(
        metavar="INPUT", help="Bag/MCAP with PointCloud2, KITTI folder, or sim 3D output."
    ),
]
OutOpt = Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="Output folder.")]
PosesOpt = Annotated[
    Path | None,
    typer.Option(
        "--poses",
        metavar="TUM",
        help="Place scans at this LiDAR trajectory (interpolated at each scan stamp) "
        "instead of running LiDAR odometry.",
    ),
]
ConfigOpt = Annotated[Path | None, typer.Option(metavar="FILE", help="YAML config file.")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)]
TopicOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="PointCloud2 topic.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress bar.")]


def _summary(run: Map3dRun, out: Path) -> None:
    r = run.report
    read = r.get("records_read", {})
    skipped = r.get("skipped", {})
    say(
        f"{r['scans_mapped']} scans mapped ({sum(read.values())} records read, "
        f"{sum(skipped.values())} skipped); {r['points_mapped']} points, "
        f"{100 * r['ground_fraction']:.0f} % ground; {r['distance_m']:.1f} m travelled; "
        f"{r['scans_per_second']:.1f} scans/s, {r['real_time_factor']:.2f}x real time"
    )
    for reason, n in skipped.items():
        say(f"skipped {n}: {reason}", style="yellow")
    for p in r.get("problems", [])[:5]:
        say_prefixed("skipped: ", p, "yellow")
    o = r["octree"]
    say(
        f"octree {o['resolution_m']} m: {o['leaves']} leaves, {o['occupied_leaves']} occupied; "
        f"cloud {r['cloud_points']} points"
    )
    if r.get("interrupted"):
        say("interrupted: the products hold the scans mapped until the stop", style="yellow")
    say(f"wrote {out}/: " + ", ".join(sorted(p.name for p in out.iterdir())))


def register(app: typer.Typer) -> None:
    @app.command("map3d")
    def map3d_cmd(
        input_: InputArg,
        out: OutOpt,
        poses: PosesOpt = None,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        cloud_topic: TopicOpt = None,
        quiet: QuietOpt = False,
    ) -> None:
        """Map 3D point clouds into an OctoMap terrain map, a cloud and a LiDAR trajectory."""
        from surveyor.core.config import load_config
        from surveyor.io.tum import read_tum
        from surveyor.mapping3d.map3d_config import Map3dConfig
        from surveyor.pipelines.map3d_job import run_map3d

        started = time.perf_counter()
        with cli_errors(), interrupted(out, started, "3D mapping"):
            sets = list(set_ or []) + ([f"input.cloud_topic={cloud_topic}"] if cloud_topic else [])
            src = log_input(input_)
            out_folder(out)
            cfg = load_config(Map3dConfig, config, sets)
            traj = read_tum(poses) if poses is not None else None
            with (
                stop_on_signal("writing what was mapped") as stop,
                job_progress("map3d", "scans", quiet) as bar,
            ):
                task = bar.add_task("", total=None, rtf="")
                t0 = time.perf_counter()

                def progress(phase: str, done: int, total: int, log_s: float) -> None:
                    wall = time.perf_counter() - t0
                    rtf = f"{log_s / wall:5.2f}x real time" if wall > 0 and log_s > 0 else ""
                    bar.update(
                        task,
                        description=phase,
                        completed=done,
                        total=total if total > 0 else None,
                        rtf=rtf,
                    )

                run = run_map3d(src, out, cfg, traj, progress, stop)
        _summary(run, out)
