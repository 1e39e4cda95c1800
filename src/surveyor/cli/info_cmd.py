"""``surveyor info FILE [--json]``: topics, counts, rates, time spans and stamp problems."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.text import Text

from surveyor.cli.common import cli_errors, job_progress, make_console, phase_progress, say
from surveyor.cli.common import console as err_console

if TYPE_CHECKING:
    from surveyor.io.log_info import LogInfo, TopicStats

MAX_SHOWN = 8  # reader messages shown in the table view; --json has them all


def register(app: typer.Typer) -> None:
    @app.command("info")
    def info_cmd(
        file: Annotated[
            Path,
            typer.Argument(metavar="FILE", help="ROS 1 bag, ROS 2 bag folder, MCAP or CARMEN."),
        ],
        as_json: Annotated[
            bool, typer.Option("--json", help="Print only one JSON object on stdout.")
        ] = False,
    ) -> None:
        """What is in a log, and what is wrong with its stamps and frames."""
        from surveyor.io.log_info import suggest_fixes

        if file.suffix.lower() == ".g2o":
            _g2o_info(file, as_json)
            return
        with cli_errors():
            t0 = time.perf_counter()
            info = _inspect_with_progress(file)
            elapsed = time.perf_counter() - t0
        if as_json:
            data = info.to_dict()
            data["suggestions"] = suggest_fixes(info)
            typer.echo(json.dumps(data, allow_nan=False))
        else:
            render(info, make_console(), elapsed)


def _g2o_info(file: Path, as_json: bool) -> None:
    from surveyor.io.g2o_info import g2o_lines, g2o_summary

    with cli_errors():
        summary = g2o_summary(file)
    if as_json:
        typer.echo(json.dumps(summary, allow_nan=False))
        return
    out = make_console()
    for line in g2o_lines(summary):
        say(line, out=out)


def _inspect_with_progress(file: Path) -> LogInfo:
    from surveyor.io.log_info import inspect_log

    if not err_console.is_terminal:
        return inspect_log(file)
    with job_progress("info", "messages", quiet=False) as bar:
        task = bar.add_task("reading", total=None, rtf="")
        update = phase_progress(bar, task)
        return inspect_log(file, progress=lambda done, total: update("reading", done, total))


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def _short_type(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


def _issues(t: TopicStats) -> str:
    parts = []
    if t.out_of_order:
        parts.append(f"{t.out_of_order} out of order")
    if t.duplicate_stamps:
        parts.append(f"{t.duplicate_stamps} dup")
    if t.gaps:
        parts.append(f"{t.gaps} gaps (max {t.largest_gap_s:.2f} s)")
    if t.clock_offset_s is not None:
        parts.append(f"clock {t.clock_offset_s:+.1f} s")
    if t.empty_frame_ids:
        parts.append(f"{t.empty_frame_ids} no frame")
    if t.beams_nonfinite:
        parts.append(f"{t.scans_nonfinite} scans NaN/inf")
    if not t.kind:
        parts.append("not read")
    return ", ".join(parts)


def render(info: LogInfo, out: Console, elapsed: float | None = None) -> None:
    from rich.table import Table

    from surveyor.io.log_info import suggest_fixes

    table = Table(title=Text(f"{info.path}  ({info.format}, {info.size_bytes / 1e6:.1f} MB)"))
    table.add_column("topic")
    table.add_column("type")
    table.add_column("count", justify="right")
    table.add_column("rate Hz", justify="right")
    table.add_column("first stamp", justify="right")
    table.add_column("span s", justify="right")
    table.add_column("frames")
    table.add_column("issues", style="yellow")
    for t in info.topics:
        count = str(t.count) if t.count >= 0 else "?"
        if t.transforms and t.transforms != t.count:
            count += f" ({t.transforms} tf)"
        frames = ", ".join(t.frame_ids[:3]) + (" …" if len(t.frame_ids) > 3 else "")
        table.add_row(
            Text(t.name),
            Text(_short_type(t.msgtype)),
            count,
            _fmt(t.rate_hz, ".2f"),
            _fmt(t.first_stamp),
            _fmt(t.span_s, ".1f"),
            Text(frames),
            Text(_issues(t)),
        )
    out.print(table)
    span = f"{info.duration_s:.1f} s of header time" if info.duration_s is not None else "no stamps"
    line = f"{info.messages_read} messages read"
    if info.skipped:
        line += f", {sum(info.skipped.values())} skipped"
    line += f", {span}"
    if elapsed:
        line += f"; took {elapsed:.2f} s"
        if info.duration_s:
            line += f" ({info.duration_s / elapsed:,.0f}x real time)"
    out.print(line, markup=False)
    if info.log_start is not None and info.log_end is not None:
        out.print(f"log (receive) time {info.log_start:.3f} .. {info.log_end:.3f}", markup=False)
    if info.problems:
        out.print("[bold]problems[/bold]")
        for line in info.problems:
            out.print(f"  - {line}", markup=False)
    else:
        out.print("no problems found")
    fixes = suggest_fixes(info)
    if fixes:
        out.print("[bold]suggested fixes[/bold]")
        for line in fixes:
            out.print(f"  - {line}", markup=False)
    shown = info.read_problems[:MAX_SHOWN]
    for line in shown:
        out.print(f"  ! {line}", markup=False)
    if len(info.read_problems) > len(shown):
        out.print(f"  ! ... {len(info.read_problems) - len(shown)} more in --json", markup=False)
