"""What every sub-command shares: one-line error reporting, exit codes, the progress bar."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from surveyor.core.errors import SurveyorError

console = Console(stderr=True)


@contextmanager
def cli_errors() -> Iterator[None]:
    """Turn library errors into one line on stderr and exit code 2 (never a traceback)."""
    try:
        yield
    except SurveyorError as e:
        console.print(f"[red]error:[/red] {e}", highlight=False, markup=True, soft_wrap=True)
        raise typer.Exit(2) from None
    except (OSError, ValueError) as e:
        console.print(f"[red]error:[/red] {e}", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None


def job_progress(label: str, unit: str, quiet: bool) -> Progress:
    """The bar of a long job over a log: done/total ``unit`` and a live real-time factor
    (update with ``rtf=``)."""
    return Progress(
        TextColumn(f"[bold]{label}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} " + unit),
        TextColumn("{task.fields[rtf]}"),
        TimeElapsedColumn(),
        console=console,
        disable=quiet,
        transient=True,
    )
