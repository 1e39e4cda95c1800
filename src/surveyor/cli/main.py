"""Entry point: ``surveyor <sub-command>``. Each sub-command lives in its own module.

The command modules import their jobs (numpy, scipy, numba, ...) only when a command runs, so
``surveyor --help`` starts fast; help piped to a file is not wrapped at 80 columns.
"""

from __future__ import annotations

from typing import Annotated

import typer
import typer.rich_utils

from surveyor import __version__
from surveyor.cli import (
    common,
    compare_cmd,
    config_cmd,
    eval_cmd,
    info_cmd,
    localize_cmd,
    map3d_cmd,
    map_cmd,
    measure_cmd,
    navigate_cmd,
    odometry_cmd,
    plot_cmd,
    preprocess_cmd,
    report_cmd,
    sim_cmd,
    trajectory_cmd,
    view_cmd,
)

app = typer.Typer(
    name="surveyor",
    help="LiDAR mapping, localization and evaluation without ROS.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"surveyor {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """LiDAR mapping, localization and evaluation without ROS."""


if typer.rich_utils.MAX_WIDTH is None and not common.console.is_terminal:
    typer.rich_utils.MAX_WIDTH = 160  # help in a pipe or a file: no wrap at 80
info_cmd.register(app)
sim_cmd.register(app)
trajectory_cmd.register(app)
navigate_cmd.register(app)
map_cmd.register(app)
map3d_cmd.register(app)
measure_cmd.register(app)
localize_cmd.register(app)
odometry_cmd.register(app)
preprocess_cmd.register(app)
plot_cmd.register(app)
compare_cmd.register(app)
view_cmd.register(app)
report_cmd.register(app)
app.add_typer(eval_cmd.app, name="eval", help="Score trajectories: relations, ate, rpe, gps.")
app.add_typer(config_cmd.app, name="config", help="Show the options of a job and the profiles.")


if __name__ == "__main__":
    app()
