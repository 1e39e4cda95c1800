"""``surveyor eval relations|ate|rpe|gps``: score a trajectory; ``--json`` for other tools."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from surveyor.cli.common import cli_errors, console
from surveyor.eval.choices import Alignment, DeltaUnit

app = typer.Typer(no_args_is_help=True, add_completion=False)

JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _emit(title: str, summary: dict[str, object], as_json: bool) -> None:
    if as_json:
        typer.echo(json.dumps(summary))
        return
    from rich.table import Table

    table = Table(title=Text(title), show_header=False)
    for k, v in summary.items():
        table.add_row(Text(k), Text(f"{v:.6g}" if isinstance(v, float) else str(v)))
    console.print(table)


@app.command("relations")
def relations_cmd(
    trajectory: Annotated[
        Path, typer.Argument(metavar="TRAJECTORY", help="TUM trajectory to score.")
    ],
    relations: Annotated[
        Path,
        typer.Argument(metavar="RELATIONS", help="Relations file: t1 t2 x y z roll pitch yaw."),
    ],
    as_json: JsonOpt = False,
    errors_out: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="Write per-relation errors (t1 t2 trans_m rot_deg)."),
    ] = None,
    max_gap: Annotated[
        float, typer.Option(help="Interpolate between rows closer than this (s).")
    ] = 0.5,
) -> None:
    """Kümmerle relation metric of TRAJECTORY against ground-truth RELATIONS."""
    import numpy as np

    from surveyor.eval.relation_metric import relation_errors
    from surveyor.io.relations_file import read_relations
    from surveyor.io.tum import read_tum

    with cli_errors():
        errs = relation_errors(read_tum(trajectory), read_relations(relations), max_gap=max_gap)
        summary = errs.summary()
        if errors_out is not None:
            np.savetxt(errors_out, errs.rows(), fmt="%.9f", header="t1 t2 trans_err_m rot_err_deg")
        _emit(f"relations: {trajectory.name}", summary, as_json)


@app.command("ate")
def ate_cmd(
    trajectory: Annotated[
        Path, typer.Argument(metavar="TRAJECTORY", help="Estimated TUM trajectory.")
    ],
    ground_truth: Annotated[
        Path, typer.Argument(metavar="GROUND_TRUTH", help="Reference TUM trajectory.")
    ],
    align: Annotated[Alignment, typer.Option(help="Umeyama alignment before scoring.")] = (
        Alignment.SE3
    ),
    max_diff: Annotated[float, typer.Option(help="Max stamp difference to match (s).")] = 0.01,
    offset: Annotated[
        float, typer.Option(help="Add to reference stamps before matching (s).")
    ] = 0.0,
    as_json: JsonOpt = False,
) -> None:
    """Absolute trajectory error of TRAJECTORY against GROUND_TRUTH."""
    from surveyor.eval.ate import ate
    from surveyor.io.tum import read_tum

    with cli_errors():
        res = ate(read_tum(trajectory), read_tum(ground_truth), align, max_diff, offset)
        _emit(f"ATE: {trajectory.name}", res.summary(), as_json)


@app.command("rpe")
def rpe_cmd(
    trajectory: Annotated[
        Path, typer.Argument(metavar="TRAJECTORY", help="Estimated TUM trajectory.")
    ],
    ground_truth: Annotated[
        Path, typer.Argument(metavar="GROUND_TRUTH", help="Reference TUM trajectory.")
    ],
    delta: Annotated[float, typer.Option(help="Pair spacing.")] = 1.0,
    unit: Annotated[DeltaUnit, typer.Option(help="Spacing in frames or metres.")] = (
        DeltaUnit.FRAMES
    ),
    all_pairs: Annotated[
        bool, typer.Option("--all-pairs", help="Use every pair, not consecutive ones.")
    ] = False,
    max_diff: Annotated[float, typer.Option(help="Max stamp difference to match (s).")] = 0.01,
    as_json: JsonOpt = False,
) -> None:
    """Relative pose error of TRAJECTORY against GROUND_TRUTH."""
    from surveyor.eval.rpe import rpe
    from surveyor.io.tum import read_tum

    with cli_errors():
        res = rpe(read_tum(trajectory), read_tum(ground_truth), delta, unit, all_pairs, max_diff)
        _emit(f"RPE: {trajectory.name}", res.summary(), as_json)


@app.command("gps")
def gps_cmd(
    trajectory: Annotated[
        Path, typer.Argument(metavar="TRAJECTORY", help="TUM trajectory (SLAM, localization).")
    ],
    log: Annotated[
        Path, typer.Argument(metavar="LOG", help="Log with NavSatFix (bag, MCAP, sim folder).")
    ],
    as_json: JsonOpt = False,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", metavar="DIR", help="Write gps_error.png + gps_error.json."),
    ] = None,
    topic: Annotated[
        str | None, typer.Option("--topic", metavar="TOPIC", help="NavSatFix topic.")
    ] = None,
    align: Annotated[
        str, typer.Option(metavar="MODE", help="se2 (fit to the fixes) or none (already ENU).")
    ] = "se2",
    max_gap: Annotated[
        float, typer.Option(help="Pair a fix only between poses closer than this (s).")
    ] = 0.5,
) -> None:
    """Horizontal error of TRAJECTORY against LOG's GPS fixes (local ENU, SE(2)-aligned over
    the time-matched pairs): mean, max, std and the number of fixes (seed 002 Table 4.1)."""
    from surveyor.cli.common import log_input, out_folder, say
    from surveyor.eval.gps_comparison import read_gps_track
    from surveyor.eval.gps_error import gps_error
    from surveyor.io.tum import read_tum

    with cli_errors():
        if align not in ("se2", "none"):
            from surveyor.core.errors import ConfigError

            raise ConfigError(f"--align {align!r}: se2 or none")
        track = read_gps_track(log_input(log), topic)
        res = gps_error(read_tum(trajectory), track, align, max_gap)
        summary = res.summary()
        if out is not None:
            from surveyor.viz.gps_error_plot import plot_gps_error

            out_folder(out).mkdir(parents=True, exist_ok=True)
            (out / "gps_error.json").write_text(json.dumps(summary, indent=2) + "\n")
            c = res.comparison
            plot_gps_error(
                out / "gps_error.png",
                track.enu[:, :2],
                res.path_enu,
                c.stamps,
                c.errors,
                f"{trajectory.name} vs. GPS of {log.name}",
            )
        if as_json:
            typer.echo(json.dumps(summary))
            return
        _emit(f"GPS error: {trajectory.name}", res.table(), False)
        if out is not None:
            say(f"wrote {out / 'gps_error.png'}, {out / 'gps_error.json'}")
