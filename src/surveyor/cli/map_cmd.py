"""``surveyor map INPUT -o DIR``: 2D SLAM over a log, writing map, trajectory and report."""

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
    rtf_progress,
    say,
    start_phase,
    stop_on_signal,
)

if TYPE_CHECKING:
    from surveyor.pipelines.map_job import MappingResult
    from surveyor.pipelines.profiles import ProfileChoice

LogArg = Annotated[
    list[Path],
    typer.Argument(
        metavar="LOG...",
        help="ROS 1/2 bag, MCAP, CARMEN log or sim output; several: one trajectory each, "
        "all in one map (trajectory_K.tum, scan_poses_K.tum per log, K from 0).",
    ),
]
OutOpt = Annotated[Path, typer.Option("-o", "--out", metavar="DIR", help="Output folder.")]
ConfigOpt = Annotated[Path | None, typer.Option(metavar="FILE", help="YAML config file.")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)]
ProfileOpt = Annotated[
    str,
    typer.Option(
        metavar="NAME",
        help="Profile: auto (chosen from the log), none, or a name (surveyor config profiles).",
    ),
]
ScanTopicOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="LaserScan topic.")]
OdomTopicOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="Odometry topic.")]
NoOdometryOpt = Annotated[bool, typer.Option("--no-odometry", help="Laser-only mapping.")]
NoImuOpt = Annotated[
    bool,
    typer.Option(
        "--no-imu",
        help="Ignore the IMU (= --set input.fuse_imu=false "
        "--set local_slam.use_imu_gravity_alignment=false).",
    ),
]
MethodOpt = Annotated[
    str,
    typer.Option(
        metavar="NAME",
        help="graph: graph SLAM with loop closure (the default); hector: Hector-SLAM-style "
        "scan-to-map matching on a multi-resolution grid, no loop closure, no odometry (a "
        "baseline; --set hector.KEY=VALUE for its options, e.g. hector.use_odometry_guess=true); "
        "odometry: the odometry poses, scans inserted at them (a baseline).",
    ),
]
SplitOpt = Annotated[
    int,
    typer.Option(
        metavar="N",
        min=1,
        help="Cut the log into N trajectories of equal duration, mapped into one map: no "
        "odometry across the cuts, start poses unknown (= --set input.split=N).",
    ),
]
AddToOpt = Annotated[
    Path | None,
    typer.Option(
        "--add-to",
        metavar="DIR",
        help="Add the log(s) to the map of an earlier `surveyor map` folder: its trajectories "
        "(DIR/state.npz) are held fixed, each log is a new trajectory linked into them; the joint "
        "map, state and the new trajectories go to -o.",
    ),
]
ResumeOpt = Annotated[
    Path | None,
    typer.Option(
        "--resume",
        metavar="DIR",
        help="Go on with a run of LOG stopped part way (Ctrl-C, SIGTERM) whose products are in "
        "DIR: its map is held fixed and the rest of LOG, from the first scan it did not read, "
        "is mapped into it as a new trajectory; all goes to -o.",
    ),
]
StartPoseOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--start-pose",
        metavar="K=X,Y,YAW",
        help="Trajectory K (the K-th log from 0, or --split part) starts at X,Y,YAW (m, m, "
        "rad) in the frame of trajectory 0's start, when known; repeat for several (= "
        "input.start_poses). Unknown starts are searched for.",
    ),
]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress bar.")]
NoMcapOpt = Annotated[bool, typer.Option("--no-mcap", help="Do not write run.mcap.")]
PlainMapOpt = Annotated[
    bool, typer.Option("--plain-map", help="map.png without trajectory, axes and scale bar.")
]


def register(app: typer.Typer) -> None:
    @app.command("map")
    def map_cmd(
        log: LogArg,
        out: OutOpt,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        profile: ProfileOpt = "auto",
        scan_topic: ScanTopicOpt = None,
        odom_topic: OdomTopicOpt = None,
        no_odometry: NoOdometryOpt = False,
        no_imu: NoImuOpt = False,
        method: MethodOpt = "graph",
        split: SplitOpt = 1,
        add_to: AddToOpt = None,
        resume: ResumeOpt = None,
        start_pose: StartPoseOpt = None,
        quiet: QuietOpt = False,
        no_mcap: NoMcapOpt = False,
        plain_map: PlainMapOpt = False,
    ) -> None:
        """Build an occupancy-grid map and an optimized trajectory from LOG (or from several
        logs, one trajectory each, linked into one map)."""
        started = time.perf_counter()
        with cli_errors(), interrupted(out, started, "the map was not finished"):
            overrides = list(set_ or [])
            if scan_topic:
                overrides.append(f"input.scan_topic={scan_topic}")
            if odom_topic:
                overrides.append(f"input.odom_topic={odom_topic}")
            if no_odometry:
                overrides.append("input.use_odometry=false")
            if no_imu:
                overrides += ["input.fuse_imu=false", "local_slam.use_imu_gravity_alignment=false"]
            if split > 1:
                overrides.append(f"input.split={split}")
            if no_mcap:
                overrides.append("output.write_mcap=false")
            if plain_map:
                overrides.append("output.map_overlays=false")
            logs = [log_input(p) for p in log]
            if add_to is not None and resume is not None:
                raise typer.BadParameter("--add-to and --resume: one or the other")
            for item in start_pose or []:
                overrides.append(start_pose_override(item))
            result = _run(logs, out, config, overrides, profile, quiet, method, add_to, resume)
            _summary(result, out)
        if result.report.get("interrupted"):
            raise typer.Exit(130)  # everything of what was read is written, but not the whole log


def start_pose_override(item: str) -> str:
    """``K=X,Y,YAW`` as the ``--set`` of input.start_poses.K (a one-line error otherwise)."""
    key, _, value = item.partition("=")
    parts = value.split(",")
    if not key.strip().isdigit() or len(parts) != 3:
        raise typer.BadParameter(f"--start-pose {item!r}: expected K=X,Y,YAW, e.g. 1=2.0,0.5,1.57")
    try:
        x, y, yaw = (float(p) for p in parts)
    except ValueError:
        raise typer.BadParameter(f"--start-pose {item!r}: X,Y,YAW must be numbers") from None
    return f"input.start_poses.{int(key)}=[{x!r}, {y!r}, {yaw!r}]"


def _run(
    log: list[Path],
    out: Path,
    config: Path | None,
    overrides: list[str],
    profile: str,
    quiet: bool,
    method: str = "graph",
    add_to: Path | None = None,
    resume: Path | None = None,
) -> MappingResult:
    from surveyor.core.config import load_config
    from surveyor.core.errors import ConfigError
    from surveyor.mapping.hector_slam import HectorOptions
    from surveyor.mapping.map_config import MapConfig
    from surveyor.pipelines.map_job import map_log
    from surveyor.pipelines.odometry_led_trial import TRIAL_PHASE

    hector_sets = [o.removeprefix("hector.") for o in overrides if o.startswith("hector.")]
    if hector_sets and method != "hector":
        raise ConfigError("--set hector.KEY=VALUE applies to --method hector only")
    hector = load_config(HectorOptions, None, hector_sets)
    overrides = [o for o in overrides if not o.startswith("hector.")]
    cfg = load_config(MapConfig, config, overrides)
    with job_progress("mapping", "scans", quiet) as bar:
        task = bar.add_task("reading the log", total=None, rtf="")
        matching = [rtf_progress(bar, task, digits=1, every=25, description="matching scans")]

        def progress(done: int, total: int, log_seconds: float) -> None:
            matching[0](done, total, log_seconds)

        def on_phase(name: str) -> None:
            if name == TRIAL_PHASE:  # the log read again: its own count and real-time factor
                what = f"{TRIAL_PHASE}: matching scans"
                matching[0] = rtf_progress(bar, task, digits=1, every=25, description=what)
            start_phase(bar, task, name)

        def on_profile(choice: ProfileChoice) -> None:
            say(choice.summary())

        with stop_on_signal("mapping what was read and writing every product") as stop:
            return map_log(
                log,
                out,
                cfg,
                progress,
                profile,
                on_profile,
                on_phase,
                method=method,
                hector=hector,
                stop=stop,
                add_to=add_to,
                resume=resume,
            )


def _summary(result: MappingResult, out: Path) -> None:
    r = result.report
    for w in result.warnings:
        say(f"warning: {w}", style="yellow")
    skipped = sum(r["messages_skipped"].values())  # type: ignore[union-attr]
    if r["method"] != "graph":
        say(
            f"{r['method']}: {r['scans_used']} scans ({r['scans_inserted']} inserted into the "
            "map); "
            f"{skipped} messages skipped; {r['wall_seconds']:.1f} s wall, "
            f"{r['real_time_factor']:.1f}x real time"
        )
    else:
        say(
            f"{r['scans_used']} scans → {r['nodes']} nodes, {r['submaps']} submaps, "
            f"{r['loop_closure_constraints']} loop closures; {skipped} messages skipped; "
            f"{r['wall_seconds']:.1f} s wall, {r['real_time_factor']:.1f}x real time"
        )
    stopped = r.get("interrupted")
    if stopped:
        say(
            f"interrupted: mapped {stopped['log']} up to the scan stamped "  # type: ignore[index]
            f"{stopped['last_scan_stamp']} ({stopped['scans_read']} scans read); every "  # type: ignore[index]
            "product below is of that part",
            style="yellow",
        )
    links = r.get("trajectories") or []
    for t in links[1:]:  # type: ignore[union-attr]
        how = (
            f"linked {t['linked_after_s']:.1f} s after its start ({t['searches']} searches)"
            if t["linked"]
            else "NOT linked: its part of the map is placed by nothing"
        )
        say(f"trajectory {t['trajectory']}: {t['nodes']} nodes, {how}")
    logs = r.get("logs")
    trajectory = (
        f"{out / 'trajectory.tum'} (+ scan_poses.tum, the scanner's)"
        if not logs
        else f"{out / 'trajectory_K.tum'} for K = 0..{len(logs) - 1} (+ scan_poses_K.tum)"  # type: ignore[arg-type]
    )
    say(
        f"map: {out / 'map.yaml'} (+ map.pgm, map.png); trajectory: {trajectory}; "
        f"report: {out / 'report.json'}"
    )
