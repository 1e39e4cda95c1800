"""``surveyor config``: the options of a job, their meanings and the profiles."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from surveyor.cli.common import SET_HELP, cli_errors

if TYPE_CHECKING:
    from pydantic import BaseModel

app = typer.Typer(no_args_is_help=True)

JOBS = {"map": "default.yaml", "odometry": "odometry.yaml", "map3d": "map3d.yaml"}


def _model(job: str) -> type[BaseModel]:
    if job == "map":
        from surveyor.mapping.map_config import MapConfig

        return MapConfig
    if job == "odometry":
        from surveyor.odometry.fusion_config import FusionConfig

        return FusionConfig
    if job == "map3d":
        from surveyor.mapping3d.map3d_config import Map3dConfig

        return Map3dConfig
    raise typer.BadParameter(f"no job {job!r} (jobs: {', '.join(JOBS)})")


def _echo(text: str) -> None:
    typer.echo(text, nl=False)


@app.command("show")
def show(
    job: Annotated[str, typer.Option(metavar="JOB", help="map, odometry or map3d.")] = "map",
    profile: Annotated[
        str | None, typer.Option(metavar="NAME", help="A profile to apply (map).")
    ] = None,
    config: Annotated[
        Path | None, typer.Option(metavar="FILE", help="A YAML config file to apply.")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)
    ] = None,
) -> None:
    """Print the effective configuration, one commented line per option."""
    from surveyor.core.config import apply_profile, load_config
    from surveyor.core.config_docs import config_text, header, read_comments, render
    from surveyor.pipelines.profiles import layered_profile_data

    with cli_errors():
        model = _model(job)
        text = config_text(JOBS[job])
        cfg = load_config(model, config, list(set_ or []))
        notes: dict[str, str] = {}
        if profile is not None and profile != "none":
            cfg, changed = apply_profile(cfg, layered_profile_data(profile))
            notes = {k: f"← profile {profile}" for k in changed}
        _echo(header(text) + "\n" + render(cfg.model_dump(mode="json"), read_comments(text), notes))


@app.command("keys")
def keys(
    job: Annotated[str, typer.Option(metavar="JOB", help="map, odometry or map3d.")] = "map",
) -> None:
    """List every option as a dotted key with its meaning."""
    from surveyor.core.config import config_keys
    from surveyor.core.config_docs import config_text, read_comments

    with cli_errors():
        comments = read_comments(config_text(JOBS[job]))
        for key in config_keys(_model(job)):
            typer.echo(f"{key}  # {comments.get(key, '')}".rstrip(" #"))


@app.command("profiles")
def profiles() -> None:
    """List the profiles with what each sets."""
    from surveyor.core.config_docs import config_text, header, profile_names

    with cli_errors():
        for name in profile_names():
            text = config_text(f"profiles/{name}.yaml")
            typer.echo(f"{name}:")
            typer.echo(header(text))
