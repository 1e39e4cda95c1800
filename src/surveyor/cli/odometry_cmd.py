"""``surveyor odometry INPUT -o DIR``: wheel-only, IMU-aided and EKF/UKF-fused trajectories.

Writes ``wheel.tum``, ``imu_aided.tum`` (with an IMU), ``fused.tum`` (odom frame, no GPS),
``fused_gps.tum`` (only with ``--fuse-gps``: the global filter, ENU frame), ``config.yaml`` and
``report.json``. With ``--gps`` each trajectory is compared with the log's GPS track (seed 002
§3.3: ENU about the first good fix, SE(2)-aligned) and ``odometry.png`` is drawn. The job is
:func:`surveyor.pipelines.odometry_job.run_odometry`; this module parses and prints.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from surveyor.cli.common import (
    SET_HELP,
    cli_errors,
    console,
    job_progress,
    log_input,
    out_folder,
    rtf_progress,
    say,
    say_prefixed,
)

if TYPE_CHECKING:
    from surveyor.pipelines.odometry_job import OdometryRun

LogArg = Annotated[
    Path, typer.Argument(metavar="LOG", help="ROS 1/2 bag, MCAP or sim output folder.")
]
OutOpt = Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="Output folder.")]
GpsOpt = Annotated[
    bool, typer.Option("--gps", help="Compare with the log's GPS; draw odometry.png.")
]
FuseGpsOpt = Annotated[
    bool, typer.Option("--fuse-gps", help="Also run the global filter with GPS (fused_gps.tum).")
]
FilterOpt = Annotated[
    str | None,
    typer.Option("--filter", metavar="KIND", help="ekf or ukf (default: config, ekf)."),
]
ConfigOpt = Annotated[Path | None, typer.Option(metavar="FILE", help="YAML config file.")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)]
OdomTopicOpt = Annotated[
    str | None, typer.Option(metavar="TOPIC", help="Odometry or WheelState topic.")
]
ImuTopicOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="Imu topic.")]
GpsTopicOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="NavSatFix topic.")]
PoseTopicOpt = Annotated[
    str | None, typer.Option(metavar="TOPIC", help="Absolute pose topic for the global filter.")
]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress bar.")]


def overrides(
    set_: list[str] | None,
    fuse_gps: bool,
    topics: dict[str, str | None],
    filter_kind: str | None,
) -> list[str]:
    """The ``--set`` overrides plus those the shorthand options stand for."""
    out = list(set_ or [])
    for key, value in (
        ("input.odom_topic", topics.get("odom")),
        ("input.imu_topic", topics.get("imu")),
        ("input.gps_topic", topics.get("gps")),
        ("input.pose_topic", topics.get("pose")),
        ("filter.kind", filter_kind),
    ):
        if value:
            out.append(f"{key}={value}")
    if fuse_gps:
        out.append("fuse.gps=true")
    return out


def _summary(run: OdometryRun, out: Path) -> None:
    from rich.table import Table
    from rich.text import Text

    from surveyor.pipelines.odometry_job import NOT_INDEPENDENT

    result, comparisons, rep = run.result, run.comparisons, run.result.report()
    read = rep.get("messages_read", {})
    skipped = sum(result.skipped.values())
    say(
        f"{sum(read.values())} messages read ({', '.join(f'{t} {n}' for t, n in read.items())}); "
        f"{skipped} skipped; {rep['wall_seconds']:.1f} s wall, "
        f"{rep['real_time_factor']:.0f}x real time; filter {result.filter_kind}"
    )
    for name, kinds in rep["gate_rejections"].items():
        rej = {k: n for k, n in kinds.items() if n}
        if rej:
            say(f"{name} filter gate rejected: " + ", ".join(f"{n} {k}" for k, n in rej.items()))
    for p in result.problems[:5]:
        say_prefixed("skipped: ", p, "yellow")
    if comparisons:
        table = Table(title="error vs. GPS (m)")
        for col in ("estimate", "mean", "max", "std", "fixes"):
            table.add_column(col, justify="left" if col == "estimate" else "right")
        for name, c in comparisons.items():
            s = c.summary()
            table.add_row(
                Text(name + (" *" if name == "fused_with_gps" else "")),
                f"{s['mean_m']:.3f}",
                f"{s['max_m']:.3f}",
                f"{s['std_m']:.3f}",
                str(s["fixes"]),
            )
        console.print(table)
        if "fused_with_gps" in comparisons:
            say(f"* {NOT_INDEPENDENT}")
    say(f"wrote {out}/: " + ", ".join(sorted(p.name for p in out.iterdir())))


def register(app: typer.Typer) -> None:
    @app.command("odometry")
    def odometry_cmd(
        log: LogArg,
        out: OutOpt,
        gps: GpsOpt = False,
        fuse_gps: FuseGpsOpt = False,
        filter_kind: FilterOpt = None,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        odom_topic: OdomTopicOpt = None,
        imu_topic: ImuTopicOpt = None,
        gps_topic: GpsTopicOpt = None,
        pose_topic: PoseTopicOpt = None,
        quiet: QuietOpt = False,
    ) -> None:
        """Fuse wheel odometry and IMU (EKF/UKF, chi-squared gated) over LOG; compare with GPS."""
        from surveyor.core.config import load_config
        from surveyor.odometry.fusion_config import FusionConfig
        from surveyor.pipelines.odometry_job import run_odometry

        with cli_errors():
            topics = {"odom": odom_topic, "imu": imu_topic, "gps": gps_topic, "pose": pose_topic}
            sets = overrides(set_, fuse_gps, topics, filter_kind)
            log = log_input(log)
            out_folder(out)  # before the log is read
            cfg = load_config(FusionConfig, config, sets)
            with job_progress("odometry", "messages", quiet) as bar:
                task = bar.add_task("", total=None, rtf="")
                run = run_odometry(log, out, cfg, gps, rtf_progress(bar, task))
        _summary(run, out)
