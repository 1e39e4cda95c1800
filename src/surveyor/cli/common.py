"""What every sub-command shares: one-line error reporting, exit codes, literal printing, the
``surveyor sim`` folder as input, and the progress bar with its callbacks."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn
from rich.text import Text

from surveyor.core.errors import SurveyorError

console = Console(stderr=True)


def say(
    text: str, style: str | None = None, out: Console | None = None, wrap: bool = False
) -> None:
    """Print ``text`` literally (no markup, no highlighting) on ``out`` (default: stderr);
    ``wrap`` lets rich wrap it at the console width."""
    (out or console).print(text, style=style, markup=False, highlight=False, soft_wrap=not wrap)


def say_prefixed(prefix: str, text: str, style: str, out: Console | None = None) -> None:
    """``prefix`` in ``style``, then ``text`` as it is (no markup, no highlighting)."""
    (out or console).print(Text.assemble((prefix, style), text), highlight=False, soft_wrap=True)


@contextmanager
def cli_errors() -> Iterator[None]:
    """Turn library errors into one line on stderr and exit code 2 (never a traceback)."""
    try:
        yield
    except (SurveyorError, OSError, ValueError) as e:
        say("error: " + str(e), style="red")
        raise typer.Exit(2) from None


def log_input(log: Path) -> Path:
    """The log a command reads: a ``surveyor sim`` output folder stands for its ``sim.mcap``."""
    if log.is_dir() and (log / "sim.mcap").exists():
        return log / "sim.mcap"
    return log


def job_progress(label: str, unit: str, quiet: bool) -> Progress:
    """The bar of a long job over a log: its phase (the task's description), done/total
    ``unit`` and a live real-time factor (update with ``description=`` and ``rtf=``)."""
    return Progress(
        TextColumn(f"[bold]{label}"),
        TextColumn("{task.description}", markup=False),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} " + unit),
        TextColumn("{task.fields[rtf]}"),
        TimeElapsedColumn(),
        console=console,
        disable=quiet,
        transient=True,
    )


def rtf_progress(
    bar: Progress,
    task: TaskID,
    digits: int = 0,
    every: int = 1,
    description: str | None = None,
) -> Callable[[int, int, float], None]:
    """A job's ``progress(done, total, log_seconds)`` moving ``task`` of a :func:`job_progress`
    bar, with the real-time factor since now (``digits`` decimals). Updates on every
    ``every``-th item and the last; ``description`` sets the phase shown."""
    t0 = time.perf_counter()
    phase = {} if description is None else {"description": description}

    def progress(done: int, total: int, log_seconds: float) -> None:
        if every > 1 and done % every and done != total:
            return
        wall = time.perf_counter() - t0
        rtf = f"{log_seconds / wall:5.{digits}f}x real time" if wall > 0 else ""
        bar.update(task, completed=done, total=total or None, rtf=rtf, **phase)

    return progress


def phase_progress(bar: Progress, task: TaskID) -> Callable[[str, int, int], None]:
    """A job's ``progress(phase, done, total)`` moving ``task`` of a :func:`job_progress` bar;
    a total of 0 or less is unknown."""

    def progress(phase: str, done: int, total: int) -> None:
        bar.update(task, description=phase, completed=done, total=total if total > 0 else None)

    return progress
