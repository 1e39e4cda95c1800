"""``surveyor preprocess INPUT -o OUTPUT.mcap``: a repaired copy of a log, plus a report.

The job is :func:`surveyor.pipelines.preprocess_job.preprocess_log` (see there for what is
repaired and what the report holds); this module parses the options, calls it and prints.

Outputs: ``-o OUT.mcap`` writes ``OUT.mcap`` and ``OUT.report.json``; ``-o DIR`` (an existing
folder, or a name without ``.mcap``) writes ``DIR/preprocessed.mcap`` and
``DIR/preprocessed.report.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.text import Text

from surveyor.cli.common import (
    cli_errors,
    job_progress,
    log_input,
    make_console,
    phase_progress,
    say,
    say_prefixed,
)
from surveyor.core.errors import ConfigError

if TYPE_CHECKING:
    from rich.table import Table

    from surveyor.pipelines.preprocess_job import PreprocessResult
    from surveyor.sensors.sensor_pipeline import SensorOptions

LogArg = Annotated[
    Path, typer.Argument(metavar="LOG", help="ROS 1/2 bag, MCAP, CARMEN log or sim output.")
]
OutOpt = Annotated[
    Path, typer.Option("-o", "--out", metavar="OUT", help="OUTPUT.mcap or a folder.")
]
ConfigOpt = Annotated[
    Path | None, typer.Option(metavar="FILE", help="YAML with a sensors: section.")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override, e.g. sensors.dispatch.reorder_window_s=1; repeat for several.",
    ),
]
SyncOpt = Annotated[
    str | None,
    typer.Option(metavar="METHOD", help="Clock sync: auto, first, receive, motion, none."),
]
ReferenceOpt = Annotated[str | None, typer.Option(metavar="TOPIC", help="Reference clock topic.")]
OffsetOpt = Annotated[
    list[str] | None,
    typer.Option(metavar="TOPIC=SECONDS", help="Known offset TOPIC=SECONDS (repeatable)."),
]
FrameOpt = Annotated[
    list[str] | None,
    typer.Option(metavar="TOPIC=FRAME", help="Frame id for a topic, TOPIC=FRAME (repeatable)."),
]
VirtualImuOpt = Annotated[
    str | None, typer.Option(metavar="MODE", help="Virtual IMU: auto, on, off.")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print the report as JSON.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", help="No progress bar.")]


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{what} {item!r} is not of the form TOPIC=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def sensor_options(
    config: Path | None,
    set_: list[str] | None,
    shorthands: dict[str, str | None],
    offset: list[str] | None,
    frame: list[str] | None,
) -> SensorOptions:
    """The ``sensors`` options: the config file, ``--set`` and the shorthand options
    (``shorthands``: dotted key → value or None)."""
    from surveyor.core.config import load_config
    from surveyor.pipelines.preprocess_job import PreprocessConfig

    overrides = list(set_ or [])
    overrides += [f"{key}={value}" for key, value in shorthands.items() if value]
    cfg = load_config(PreprocessConfig, config, overrides).sensors
    for t, v in _pairs(offset or [], "--offset").items():
        try:
            cfg.clock.offsets[t] = float(v)
        except ValueError:
            raise ConfigError(f"--offset {t}={v}: not a number of seconds") from None
    if frame:
        cfg.repair.frame_ids.update(_pairs(frame, "--frame"))
    return cfg


def register(app: typer.Typer) -> None:
    @app.command("preprocess")
    def preprocess_cmd(
        log: LogArg,
        out: OutOpt,
        config: ConfigOpt = None,
        set_: SetOpt = None,
        sync: SyncOpt = None,
        reference: ReferenceOpt = None,
        offset: OffsetOpt = None,
        frame: FrameOpt = None,
        virtual_imu: VirtualImuOpt = None,
        as_json: JsonOpt = False,
        quiet: QuietOpt = False,
    ) -> None:
        """Repair a log: sync sensor clocks, reorder, fix frames and fields, add a virtual IMU.

        Writes OUT.mcap and OUT.report.json (-o OUT.mcap), or DIR/preprocessed.mcap and
        DIR/preprocessed.report.json (-o DIR).
        """
        from surveyor.pipelines.preprocess_job import preprocess_log

        with cli_errors():
            shorthands = {
                "sensors.clock.method": sync,
                "sensors.clock.reference_topic": reference,
                "sensors.virtual_imu.enabled": virtual_imu,
            }
            cfg = sensor_options(config, set_, shorthands, offset, frame)
            with job_progress("preprocess", "records", quiet or as_json) as bar:
                task = bar.add_task("", total=None, rtf="")
                result = preprocess_log(log_input(log), out, cfg, phase_progress(bar, task))
        if as_json:
            typer.echo(json.dumps(result.report, allow_nan=False))
        else:
            _summary(result)


def _table(report: dict[str, Any], mcap_path: Path) -> Table:
    from rich.table import Table

    sync = report["clock_sync"]
    table = Table(title=Text(f"{report['input']} → {mcap_path.name}"))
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
    for t in sorted(set(report["messages_in"]) | set(report["messages_out"])):
        s = sync.get(t)
        table.add_row(
            Text(t),
            str(report["messages_in"].get(t, 0)),
            str(report["messages_out"].get(t, 0)),
            "-" if s is None else f"{s['seconds']:+.6f}",
            Text("-" if s is None else s["method"]),
            "-" if s is None else f"{s['confidence']:.2f}",
            str(report["dropped"].get(t, 0) or ""),
            str(report["reordered"].get(t, 0) or ""),
            str(report["removed"].get(t, 0) or ""),
        )
    return table


def _changes(report: dict[str, Any]) -> list[str]:
    changes = []
    moved = {t: s for t, s in report["clock_sync"].items() if s["seconds"]}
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
    return changes


def _summary(result: PreprocessResult) -> None:
    report, mcap_path = result.report, result.mcap
    out = make_console()
    out.print(_table(report, mcap_path))
    changes = _changes(report)
    say("changed: " + ("; ".join(changes) if changes else "nothing"), out=out)
    for t, s in sorted(report["clock_sync"].items()):
        if s.get("detail") and s["method"] not in ("reference",):
            say(f"  {t}: {s['detail']}", out=out)
    skipped = sum(report["records_skipped"].values())
    if skipped:
        why = ", ".join(f"{n} {k}" for k, n in report["records_skipped"].items())
        say_prefixed(f"reader skipped {skipped} records", f" ({why})", "yellow")
    say(
        f"wrote {mcap_path} and {result.report_path} in {report['wall_seconds']:.1f} s"
        + (" (read topic by topic: clocks far apart)" if report["merged_by_topic"] else ""),
        out=out,
    )
