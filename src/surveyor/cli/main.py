"""Entry point: ``surveyor <sub-command>``. Each sub-command lives in its own module."""

from __future__ import annotations

import typer

from surveyor.cli import (
    config_cmd,
    eval_cmd,
    info_cmd,
    localize_cmd,
    map_cmd,
    odometry_cmd,
    plot_cmd,
    preprocess_cmd,
    sim_cmd,
    trajectory_cmd,
)

app = typer.Typer(
    name="surveyor",
    help="LiDAR mapping, localization and evaluation without ROS.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
info_cmd.register(app)
sim_cmd.register(app)
trajectory_cmd.register(app)
map_cmd.register(app)
localize_cmd.register(app)
odometry_cmd.register(app)
preprocess_cmd.register(app)
plot_cmd.register(app)
app.add_typer(eval_cmd.app, name="eval", help="Score trajectories: relations, ate, rpe.")
app.add_typer(config_cmd.app, name="config", help="Show the options of a job and the profiles.")


if __name__ == "__main__":
    app()
