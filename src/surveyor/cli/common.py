"""What every sub-command shares: one-line error reporting, exit codes, literal printing, the
``surveyor sim`` folder as input, and the progress bar with its callbacks.

Only light modules are imported here and at the top of the command modules: ``surveyor
--help`` must not pay for numpy, scipy or numba (the commands import their jobs when run)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console
from rich.text import Text

from surveyor.core.errors import InputError, SurveyorError

if TYPE_CHECKING:
    from rich.progress import Progress, Task, TaskID

WIDE = 240  # the width of a console that is not a terminal (a pipe, a file): never wrap at 80
SET_HELP = "Override a config value, KEY.PATH=VALUE; repeat for several."


def make_console(stderr: bool = False) -> Console:
    """A console that wraps at the terminal's width, or not at all (``WIDE``) in a pipe."""
    out = Console(stderr=stderr, highlight=False)
    return out if out.is_terminal else Console(stderr=stderr, highlight=False, width=WIDE)


console = make_console(stderr=True)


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


def out_folder(out: Path) -> Path:
    """``out`` as an output folder: an error naming it when it is an existing file."""
    if out.exists() and not out.is_dir():
        raise InputError(str(out), "the output path is a file, not a folder")
    return out


@contextmanager
def interrupted(out: Path, started: float, what: str) -> Iterator[None]:
    """Ctrl-C: one line saying so and what the output folder holds, exit code 130."""
    try:
        yield
    except (KeyboardInterrupt, ImportError) as e:
        if isinstance(e, ImportError) and not isinstance(e.__cause__, KeyboardInterrupt):
            raise  # (Ctrl-C inside an extension module's import surfaces as an ImportError)
        kept = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
        held = f"{out} holds {', '.join(kept)}" if kept else f"nothing was written to {out}"
        elapsed = time.perf_counter() - started
        say(f"interrupted after {elapsed:.1f} s: {what}; {held}", style="red")
        raise typer.Exit(130) from None


@contextmanager
def stop_on_signal(what: str) -> Iterator[Callable[[], bool]]:
    """Ctrl-C (SIGINT) or SIGTERM once: the ``stop()`` it yields turns true and the job
    finishes ``what`` it has (one line says so); a second time: stop at once (KeyboardInterrupt,
    see :func:`interrupted`)."""
    import signal

    asked = threading.Event()

    def handler(signum: int, frame: object) -> None:
        if asked.is_set():
            raise KeyboardInterrupt
        asked.set()
        name = signal.Signals(signum).name
        say(f"{name}: stopping reading, {what} (again to stop at once)", style="yellow")

    signals = [signal.SIGINT, signal.SIGTERM]
    if threading.current_thread() is not threading.main_thread():
        yield asked.is_set  # signals reach the main thread only
        return
    before = [signal.signal(s, handler) for s in signals]
    try:
        yield asked.is_set
    finally:
        for s, h in zip(signals, before, strict=True):
            signal.signal(s, h)


def job_progress(label: str, unit: str, quiet: bool) -> Progress:
    """The bar of a long job over a log: its phase (the task's description), done/total
    ``unit`` (just done while the total is unknown) and a live real-time factor (update
    with ``description=`` and ``rtf=``). A phase of unknown length pulses and shows no count."""
    from rich.progress import BarColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn

    class CountColumn(ProgressColumn):
        def render(self, task: Task) -> Text:
            done = int(task.completed)
            if task.total is None:
                return Text(f"{done} {unit}" if done else "")
            return Text(f"{done}/{int(task.total)} {unit}")

    return Progress(
        TextColumn(f"[bold]{label}"),
        TextColumn("{task.description}", markup=False),
        BarColumn(),
        CountColumn(),
        TextColumn("{task.fields[rtf]}"),
        TimeElapsedColumn(),
        console=console,
        disable=quiet or not console.is_terminal,  # in a pipe a bar only leaves blank lines
        transient=True,
    )


def _update(bar: Progress, task: TaskID, total: float | None, **kw: object) -> None:
    """``bar.update`` that can also make the total unknown again (rich keeps the old one)."""
    bar.update(task, total=total, **kw)  # type: ignore[arg-type]
    if total is None:
        for t in bar.tasks:
            if t.id == task:
                t.total = None


def start_phase(bar: Progress, task: TaskID, name: str) -> None:
    """Show phase ``name`` of unknown length (the bar pulses; no count, no rate)."""
    _update(bar, task, None, description=name, completed=0, rtf="")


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
        _update(bar, task, total if total > 0 else None, completed=done, rtf=rtf, **phase)

    return progress


def phase_progress(bar: Progress, task: TaskID) -> Callable[[str, int, int], None]:
    """A job's ``progress(phase, done, total)`` moving ``task`` of a :func:`job_progress` bar;
    a total of 0 or less is unknown."""

    def progress(phase: str, done: int, total: int) -> None:
        _update(bar, task, total if total > 0 else None, description=phase, completed=done)

    return progress
