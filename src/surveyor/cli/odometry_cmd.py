"""``surveyor odometry INPUT -o DIR``: wheel-only, IMU-aided and EKF/UKF-fused trajectories.

Writes ``wheel.tum``, ``imu_aided.tum`` (with an IMU), ``fused.tum`` (odom frame, no GPS),
``fused_gps.tum`` (only with ``--fuse-gps``: the global filter, ENU frame), ``config.yaml`` and
``report.json``. With ``--gps`` each trajectory is compared with the log's GPS track (seed 002
§3.3: ENU about the first good fix, SE(2)-aligned) and ``odometry.png`` is drawn.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.table import Table

from surveyor.cli.common import cli_errors, console, job_progress
from surveyor.core.config import dump_config, load_config
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_comparison import GpsComparison, compare_estimates
from surveyor.io.tum import write_tum
from surveyor.odometry.fuse_log import FusionResult, fuse_log
from surveyor.odometry.fusion_config import FusionConfig

NOT_INDEPENDENT = "GPS was an input of this estimate: not an independent check"


def _global_name(result: FusionResult, cfg: FusionConfig) -> str:
    return "fused_with_gps" if cfg.fuse.gps and result.topics.gps else "fused_global"


def _estimates(result: FusionResult, cfg: FusionConfig) -> dict[str, Trajectory]:
    out = {"wheel": result.wheel}
    if result.imu_aided is not None:
        out["imu_aided"] = result.imu_aided
    out["fused"] = result.fused
    if result.fused_global is not None and len(result.fused_global):
        out[_global_name(result, cfg)] = result.fused_global
    return out


def _gps_report(
    result: FusionResult, cfg: FusionConfig, comparisons: dict[str, GpsComparison]
) -> dict[str, Any]:
    assert result.gps is not None
    rep: dict[str, Any] = {
        "origin_lat_lon_alt": list(result.gps.origin) if result.gps.origin else None,
        "fixes_used": result.gps.used,
        "fixes_dropped": result.gps.dropped,
        "alignment": cfg.compare.alignment,
    }
    for name, c in comparisons.items():
        entry: dict[str, Any] = dict(c.summary())
        entry["fixes_unmatched"] = c.fixes_unmatched
        entry["alignment"] = c.alignment
        entry["transform_xy_yaw"] = [float(v) for v in c.transform]
        if name == "fused_with_gps":
            entry["note"] = NOT_INDEPENDENT
        rep[name] = entry
    return rep


def _plot(
    out: Path, result: FusionResult, cfg: FusionConfig, comparisons: dict[str, GpsComparison]
) -> Path:
    from surveyor.viz.odometry_plot import PlotSeries, plot_odometry

    assert result.gps is not None
    est = _estimates(result, cfg)
    series = {
        name: PlotSeries(
            path_xy=c.align(est[name].se2())[:, :2],
            error_stamps=c.stamps,
            errors=c.errors,
            summary=f"mean {c.summary()['mean_m']:.2f} m",
        )
        for name, c in comparisons.items()
    }
    title = f"{result.topics.odom} + {result.topics.imu or 'no IMU'} vs {result.topics.gps}"
    return plot_odometry(out, result.gps.enu[:, :2], series, title, t0=result.gps.stamps[0])


def _summary(result: FusionResult, comparisons: dict[str, GpsComparison], out: Path) -> None:
    rep = result.report()
    read = rep.get("messages_read", {})
    skipped = sum(result.skipped.values())
    console.print(
        f"{sum(read.values())} messages read ({', '.join(f'{t} {n}' for t, n in read.items())}); "
        f"{skipped} skipped; {rep['wall_seconds']:.1f} s wall, "
        f"{rep['real_time_factor']:.0f}x real time; filter {result.filter_kind}",
        soft_wrap=True,
    )
    for name, kinds in rep["gate_rejections"].items():
        rej = {k: n for k, n in kinds.items() if n}
        if rej:
            what = ", ".join(f"{n} {k}" for k, n in rej.items())
            console.print(f"{name} filter gate rejected: {what}")
    for p in result.problems[:5]:
        console.print(f"[yellow]skipped:[/yellow] {p}", soft_wrap=True, highlight=False)
    if comparisons:
        table = Table(title="error vs. GPS (m)")
        for col in ("estimate", "mean", "max", "std", "fixes"):
            table.add_column(col, justify="left" if col == "estimate" else "right")
        for name, c in comparisons.items():
            s = c.summary()
            label = name + (" *" if name == "fused_with_gps" else "")
            table.add_row(
                label,
                f"{s['mean_m']:.3f}",
                f"{s['max_m']:.3f}",
                f"{s['std_m']:.3f}",
                str(s["fixes"]),
            )
        console.print(table)
        if "fused_with_gps" in comparisons:
            console.print(f"* {NOT_INDEPENDENT}")
    console.print(f"wrote {out}/: " + ", ".join(sorted(p.name for p in out.iterdir())))


def register(app: typer.Typer) -> None:
    @app.command("odometry")
    def odometry_cmd(
        log: Annotated[Path, typer.Argument(help="ROS 1/2 bag, MCAP or sim output folder.")],
        out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")],
        gps: Annotated[
            bool, typer.Option("--gps", help="Compare with the log's GPS; draw odometry.png.")
        ] = False,
        fuse_gps: Annotated[
            bool,
            typer.Option("--fuse-gps", help="Also run the global filter with GPS (fused_gps.tum)."),
        ] = False,
        filter_kind: Annotated[
            str | None, typer.Option("--filter", help="ekf or ukf (default: config, ekf).")
        ] = None,
        config: Annotated[Path | None, typer.Option(help="YAML config file.")] = None,
        set_: Annotated[
            list[str] | None, typer.Option("--set", help="Override: key.path=value.")
        ] = None,
        odom_topic: Annotated[
            str | None, typer.Option(help="Odometry or WheelState topic.")
        ] = None,
        imu_topic: Annotated[str | None, typer.Option(help="Imu topic.")] = None,
        gps_topic: Annotated[str | None, typer.Option(help="NavSatFix topic.")] = None,
        pose_topic: Annotated[
            str | None, typer.Option(help="Absolute pose topic for the global filter.")
        ] = None,
        quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
    ) -> None:
        """Fuse wheel odometry and IMU (EKF/UKF, chi-squared gated) over LOG; compare with GPS."""
        with cli_errors():
            overrides = list(set_ or [])
            for key, value in (
                ("input.odom_topic", odom_topic),
                ("input.imu_topic", imu_topic),
                ("input.gps_topic", gps_topic),
                ("input.pose_topic", pose_topic),
                ("filter.kind", filter_kind),
            ):
                if value:
                    overrides.append(f"{key}={value}")
            if fuse_gps:
                overrides.append("fuse.gps=true")
            if log.is_dir() and (log / "sim.mcap").exists():
                log = log / "sim.mcap"  # `surveyor sim` output folder
            cfg = load_config(FusionConfig, config, overrides)
            t0 = time.perf_counter()
            with job_progress("odometry", "messages", quiet) as bar:
                task = bar.add_task("odometry", total=None, rtf="")

                def progress(done: int, total: int, log_seconds: float) -> None:
                    wall = time.perf_counter() - t0
                    rtf = f"{log_seconds / wall:5.0f}x real time" if wall > 0 else ""
                    bar.update(task, completed=done, total=total or None, rtf=rtf)

                result = fuse_log(log, cfg, progress, require_gps=gps)
            comparisons: dict[str, GpsComparison] = {}
            if gps:
                assert result.gps is not None
                c = cfg.compare
                comparisons = compare_estimates(
                    _estimates(result, cfg),
                    result.gps,
                    c.alignment,
                    c.transform,
                    c.max_time_gap,
                    in_enu=frozenset({"fused_with_gps"}),
                )
            out.mkdir(parents=True, exist_ok=True)
            src = f"surveyor odometry {log.name}"
            imu = result.topics.imu is not None and cfg.fuse.imu_yaw_rate
            write_tum(out / "wheel.tum", result.wheel, header=f"{src}: wheel odometry, odom")
            if result.imu_aided is not None:
                write_tum(
                    out / "imu_aided.tum", result.imu_aided, header=f"{src}: wheel speed + IMU yaw"
                )
            write_tum(
                out / "fused.tum",
                result.fused,
                header=f"{src}: {result.filter_kind}, wheel{' + IMU' if imu else ''} "
                "(no GPS), odom",
            )
            if result.fused_global is not None:
                name = (
                    "fused_gps" if _global_name(result, cfg) == "fused_with_gps" else "fused_global"
                )
                write_tum(
                    out / f"{name}.tum",
                    result.fused_global,
                    header=f"{src}: {result.filter_kind} global filter (GPS/pose fused), map=ENU",
                )
            dump_config(cfg, out / "config.yaml")
            report = result.report()
            report["input"] = str(log)
            report["topics_used"] = result.topics.used()
            if gps:
                report["gps_error"] = _gps_report(result, cfg, comparisons)
                if comparisons:
                    _plot(out / "odometry.png", result, cfg, comparisons)
            report["wall_seconds_total"] = time.perf_counter() - t0
            (out / "report.json").write_text(json.dumps(_jsonable(report), indent=2) + "\n")
        _summary(result, comparisons, out)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
