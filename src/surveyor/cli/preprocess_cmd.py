"""``surveyor preprocess INPUT -o OUTPUT.mcap``: a repaired copy of a log, plus a report.

Runs :mod:`surveyor.sensors.sensor_pipeline` over INPUT: one pass estimates each sensor's
clock offset, a second repairs fields, shifts stamps, puts every message in stamp order and
adds a virtual IMU where one is missing; the result is written as a ROS 2 MCAP
(``io/ros2_mcap_writer``) whose log times are the repaired header stamps.

Outputs: ``-o OUT.mcap`` writes ``OUT.mcap`` and ``OUT.report.json``; ``-o DIR`` (an existing
folder, or a name without ``.mcap``) writes ``DIR/preprocessed.mcap`` and
``DIR/preprocessed.report.json``. The report holds ``clock_offsets`` (topic → seconds added to
its stamps), ``clock_sync`` (method, confidence and how each was found), ``dropped`` and
``reordered`` (topic → count), ``repaired`` (kind of repair → count), ``removed``,
``virtual_imu``, the reader's skips and the options used.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import BaseModel, ConfigDict, Field
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from surveyor.cli.common import cli_errors, console
from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError
from surveyor.io.log_reader import open_log, timed_messages
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.sensors.sensor_pipeline import (
    MergedLog,
    PrescanResult,
    SensorOptions,
    SensorPipeline,
    SensorReport,
    prescan_log,
)


class PreprocessConfig(BaseModel):
    """``--config`` files hold a ``sensors:`` section (the one ``surveyor map`` reads too)."""

    model_config = ConfigDict(extra="ignore")  # the same file may configure other jobs
    sensors: SensorOptions = Field(default_factory=SensorOptions)


def output_paths(out: Path) -> tuple[Path, Path]:
    """``(mcap, report)`` for ``-o``: ``X.mcap`` → ``X.report.json``; a folder → inside it."""
    if out.suffix.lower() == ".mcap" and not out.is_dir():
        return out, out.with_suffix(".report.json")
    return out / "preprocessed.mcap", out / "preprocessed.report.json"


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{what} {item!r} is not of the form TOPIC=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def register(app: typer.Typer) -> None:
    @app.command("preprocess")
    def preprocess_cmd(
        log: Annotated[Path, typer.Argument(help="ROS 1/2 bag, MCAP, CARMEN log or sim output.")],
        out: Annotated[Path, typer.Option("-o", "--out", help="OUTPUT.mcap or a folder.")],
        config: Annotated[Path | None, typer.Option(help="YAML with a sensors: section.")] = None,
        set_: Annotated[
            list[str] | None,
            typer.Option("--set", help="Override, e.g. sensors.dispatch.reorder_window_s=1"),
        ] = None,
        sync: Annotated[
            str | None, typer.Option(help="Clock sync: auto, first, receive, motion, none.")
        ] = None,
        reference: Annotated[str | None, typer.Option(help="Reference clock topic.")] = None,
        offset: Annotated[
            list[str] | None, typer.Option(help="Known offset TOPIC=SECONDS (repeatable).")
        ] = None,
        frame: Annotated[
            list[str] | None, typer.Option(help="Frame id for a topic, TOPIC=FRAME (repeatable).")
        ] = None,
        virtual_imu: Annotated[str | None, typer.Option(help="Virtual IMU: auto, on, off.")] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
        quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
    ) -> None:
        """Repair a log: sync sensor clocks, reorder, fix frames and fields, add a virtual IMU.

        Writes OUT.mcap and OUT.report.json (-o OUT.mcap), or DIR/preprocessed.mcap and
        DIR/preprocessed.report.json (-o DIR).
        """
        with cli_errors():
            overrides = list(set_ or [])
            if sync:
                overrides.append(f"sensors.clock.method={sync}")
            if reference:
                overrides.append(f"sensors.clock.reference_topic={reference}")
            if virtual_imu:
                overrides.append(f"sensors.virtual_imu.enabled={virtual_imu}")
            cfg = load_config(PreprocessConfig, config, overrides).sensors
            if offset:
                for t, v in _pairs(offset, "--offset").items():
                    try:
                        cfg.clock.offsets[t] = float(v)
                    except ValueError:
                        raise ConfigError(f"--offset {t}={v}: not a number of seconds") from None
            if frame:
                cfg.repair.frame_ids.update(_pairs(frame, "--frame"))
            if log.is_dir() and (log / "sim.mcap").exists():
                log = log / "sim.mcap"  # `surveyor sim` output folder
            mcap_path, report_path = output_paths(out)
            if mcap_path.resolve() == log.resolve():
                raise ConfigError(f"{mcap_path}: the output would overwrite the input")
            mcap_path.parent.mkdir(parents=True, exist_ok=True)
            report = _run(log, mcap_path, report_path, cfg, quiet or as_json)
        if as_json:
            typer.echo(json.dumps(report, allow_nan=False))
        else:
            _summary(report, mcap_path, report_path)


def _progress(quiet: bool) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=quiet,
        transient=True,
    )


def _run(
    log: Path, mcap_path: Path, report_path: Path, cfg: SensorOptions, quiet: bool
) -> dict[str, Any]:
    t0 = time.perf_counter()
    with open_log(log) as reader, _progress(quiet) as bar:
        scan_task = bar.add_task("scanning clocks", total=None)

        def tick(done: int, total: int) -> None:
            bar.update(scan_task, completed=done, total=total if total > 0 else None)

        pre = prescan_log(reader, cfg, tick)
        bar.update(scan_task, visible=False)
        # Both passes read the same records; readers may keep counting across passes.
        read_counts = dict(reader.report.read)
        skipped = dict(reader.report.skipped)
        problems = list(reader.report.problems)
        first_pass = reader.report.total_read
        opts = cfg.resolved(pre.kinds)
        pipeline = SensorPipeline(opts)
        merged: MergedLog | None = None
        if pre.needs_merge:
            merged = MergedLog(lambda: open_log(log), sorted(pre.kinds), pre.offsets)
            source = merged.timed_messages()
        else:
            source = timed_messages(reader, opts.topics)
        write_task = bar.add_task("writing", total=pre.records or None)
        with Ros2McapWriter(mcap_path) as writer:
            for n, (topic, msg) in enumerate(pipeline.run(source, pre.offsets), 1):
                writer.write(topic, msg, log_time=msg.stamp)
                if n % 5000 == 0:
                    done = merged.total_read() if merged else reader.report.total_read - first_pass
                    bar.update(write_task, completed=done)
    rep = pipeline.report
    rep.merged_by_topic = merged is not None
    wall = time.perf_counter() - t0
    report = _report_dict(log, mcap_path, rep, pre, opts, read_counts, skipped)
    report["read_problems"] = problems
    report["wall_seconds"] = wall
    report_path.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    return report


def _report_dict(
    log: Path,
    mcap_path: Path,
    rep: SensorReport,
    pre: PrescanResult,
    opts: SensorOptions,
    read: dict[str, int],
    skipped: dict[str, int],
) -> dict[str, Any]:
    out: dict[str, Any] = {"input": str(log), "output": str(mcap_path)}
    out.update(rep.to_dict())
    out["late_in_log_order"] = {t: n for t, n in sorted(pre.late.items()) if n}
    out["records_read"] = read
    out["records_skipped"] = skipped
    out["options"] = opts.model_dump(mode="json")
    return _finite(out)


def _finite(x: Any) -> Any:
    if isinstance(x, float):
        return x if x == x and abs(x) != float("inf") else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x


def _summary(report: dict[str, Any], mcap_path: Path, report_path: Path) -> None:
    out = Console(highlight=False)
    if not out.is_terminal:
        out = Console(highlight=False, width=160)  # a pipe or file: do not squeeze to 80
    sync = report["clock_sync"]
    table = Table(title=f"{report['input']} → {mcap_path.name}")
    for col, justify in (
        ("topic", "left"),
        ("in", "right"),
        ("out", "right"),
        ("clock offset s", "right"),
        ("method", "left"),
        ("conf.", "right"),
        ("dropped", "right"),
        ("reordered", "right"),
        ("removed", "right"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    topics = sorted(set(report["messages_in"]) | set(report["messages_out"]))
    for t in topics:
        s = sync.get(t)
        table.add_row(
            t,
            str(report["messages_in"].get(t, 0)),
            str(report["messages_out"].get(t, 0)),
            "-" if s is None else f"{s['seconds']:+.6f}",
            "-" if s is None else s["method"],
            "-" if s is None else f"{s['confidence']:.2f}",
            str(report["dropped"].get(t, 0) or ""),
            str(report["reordered"].get(t, 0) or ""),
            str(report["removed"].get(t, 0) or ""),
        )
    out.print(table)
    changes = []
    moved = {t: s for t, s in sync.items() if s["seconds"]}
    if moved:
        changes.append(f"stamps shifted on {len(moved)} topics")
    for kind, n in report["repaired"].items():
        changes.append(f"{n} {kind.replace('_', ' ')}")
    if sum(report["dropped"].values()):
        changes.append(f"{sum(report['dropped'].values())} late messages dropped")
    if sum(report["reordered"].values()):
        changes.append(f"{sum(report['reordered'].values())} messages put back in order")
    if report["virtual_imu"]:
        changes.append(
            f"{report['virtual_imu']} virtual IMU messages on {report['virtual_imu_topic']}"
        )
    if report["virtual_imu_replaced"]:
        changes.append(f"{report['virtual_imu_replaced']} dead IMU readings replaced")
    out.print("changed: " + ("; ".join(changes) if changes else "nothing"))
    for t, s in sorted(sync.items()):
        if s.get("detail") and s["method"] not in ("reference",):
            out.print(f"  {t}: {s['detail']}", markup=False)
    skipped = sum(report["records_skipped"].values())
    if skipped:
        why = ", ".join(f"{n} {k}" for k, n in report["records_skipped"].items())
        console.print(f"[yellow]reader skipped {skipped} records[/yellow] ({why})")
    out.print(
        f"wrote {mcap_path} and {report_path} in {report['wall_seconds']:.1f} s"
        + (" (read topic by topic: clocks far apart)" if report["merged_by_topic"] else "")
    )
