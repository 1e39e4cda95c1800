"""``surveyor config``: the options of a job, their meanings and the profiles."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from pydantic import BaseModel

from surveyor.cli.common import cli_errors
from surveyor.core.config import apply_profile, config_keys, load_config
from surveyor.core.config_docs import (
    config_text,
    header,
    profile_data,
    profile_names,
    read_comments,
    render,
)

app = typer.Typer(no_args_is_help=True)

JOBS = {"map": "default.yaml", "odometry": "odometry.yaml"}


def _model(job: str) -> type[BaseModel]:
    if job == "map":
        from surveyor.mapping.map_config import MapConfig

        return MapConfig
    if job == "odometry":
        from surveyor.odometry.fusion_config import FusionConfig

        return FusionConfig
    raise typer.BadParameter(f"no job {job!r} (jobs: {', '.join(JOBS)})")


def _echo(text: str) -> None:
    typer.echo(text, nl=False)


@app.command("show")
def show(
    job: Annotated[str, typer.Option(help="map or odometry.")] = "map",
    profile: Annotated[str | None, typer.Option(help="A profile to apply (map).")] = None,
    config: Annotated[Path | None, typer.Option(help="A YAML config file to apply.")] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override key.path=value (repeat for several)."),
    ] = None,
) -> None:
    """Print the effective configuration, one commented line per option."""
    with cli_errors():
        model = _model(job)
        text = config_text(JOBS[job])
        cfg = load_config(model, config, list(set_ or []))
        notes: dict[str, str] = {}
        if profile is not None and profile != "none":
            cfg, changed = apply_profile(cfg, profile_data(profile))
            notes = {k: f"← profile {profile}" for k in changed}
        _echo(header(text) + "\n" + render(cfg.model_dump(mode="json"), read_comments(text), notes))


@app.command("keys")
def keys(job: Annotated[str, typer.Option(help="map or odometry.")] = "map") -> None:
    """List every option as a dotted key with its meaning."""
    with cli_errors():
        comments = read_comments(config_text(JOBS[job]))
        for key in config_keys(_model(job)):
            typer.echo(f"{key}  # {comments.get(key, '')}".rstrip(" #"))


@app.command("profiles")
def profiles() -> None:
    """List the profiles with what each sets."""
    with cli_errors():
        for name in profile_names():
            text = config_text(f"profiles/{name}.yaml")
            typer.echo(f"{name}:")
            typer.echo(header(text))
