"""``surveyor report DIR [-o FILE]``: one self-contained HTML page of a finished job folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, say

DirArg = Annotated[Path, typer.Argument(metavar="DIR", help="A job's output folder.")]
OutOpt = Annotated[
    Path | None,
    typer.Option("-o", "--out", metavar="FILE", help="Where to write (default DIR/report.html)."),
]


def report_cmd(dir: DirArg, out: OutOpt = None) -> None:
    """Write report.html: the run's figures, report.json as tables and config.yaml."""
    with cli_errors():
        from surveyor.pipelines.run_report import write_run_report

        say(f"wrote {write_run_report(dir, out)}")


def register(app: typer.Typer) -> None:
    app.command("report", help="One self-contained HTML page of a job folder (report.html).")(
        report_cmd
    )
