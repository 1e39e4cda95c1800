"""``surveyor compare-maps A.yaml B.yaml [-o DIR] [--json] [--transform x,y,yaw]``: align map B
onto map A (scan matching, unless the transform is given), then SSIM, map distances, overlap."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, make_console, out_folder, say
from surveyor.core.errors import ConfigError

out_console = make_console()


def parse_transform(text: str) -> tuple[float, float, float]:
    """``x,y,yaw`` (m, m, rad), finite."""
    try:
        v = [float(s) for s in text.split(",")]
    except ValueError:
        raise ConfigError(f"--transform {text!r}: expected x,y,yaw (numbers)") from None
    if len(v) != 3 or not all(math.isfinite(a) for a in v):
        raise ConfigError(f"--transform {text!r}: expected x,y,yaw (three finite numbers)")
    return v[0], v[1], v[2]


def _json_ready(summary: dict[str, object]) -> dict[str, object]:
    """NaN (a direction with no occupied cell to measure from) as null: strict JSON."""
    return {
        k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in summary.items()
    }


def _table(summary: dict[str, object]) -> list[str]:
    def m(key: str) -> str:
        v = summary[key]
        return "-" if v is None else f"{v:.3f}"

    x, y, yaw = summary["transform"]  # type: ignore[misc]
    how = "scan matching" if summary["aligned"] else "given"
    return [
        f"transform B→A  x {x:.3f} m, y {y:.3f} m, yaw {math.degrees(yaw):.2f}° ({how}; "
        f"{100 * summary['match_inliers']:.0f} % of B's occupied cells on A's)",  # type: ignore[operator]
        f"overlap        {100 * summary['overlap']:.1f} % ({summary['overlap_area_m2']:.1f} m²)",  # type: ignore[operator]
        f"B known to A   {100 * summary['b_known_in_a']:.1f} % of B's known area "  # type: ignore[operator]
        f"({100 * summary['b_known_near_a']:.1f} % within {summary['known_tolerance_m']:g} m)",  # type: ignore[operator]
        f"SSIM           {m('ssim')} near structure, {m('ssim_overlap')} over the whole overlap",
        f"{'distance (m)':<14} {'mean':>7} {'p95':>7}",
        f"{'  symmetric':<14} {m('distance_mean_m'):>7} {m('distance_p95_m'):>7}",
        f"{'  A → B':<14} {m('distance_a_to_b_mean_m'):>7} {m('distance_a_to_b_p95_m'):>7}",
        f"{'  B → A':<14} {m('distance_b_to_a_mean_m'):>7} {m('distance_b_to_a_p95_m'):>7}",
    ]


def compare_maps_cmd(
    map_a: Annotated[Path, typer.Argument(metavar="A.yaml", help="reference map (map_server)")],
    map_b: Annotated[Path, typer.Argument(metavar="B.yaml", help="map aligned onto A")],
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", metavar="DIR", help="write overlay.png and compare.json"),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="print one JSON object on stdout")
    ] = False,
    transform: Annotated[
        str | None,
        typer.Option(metavar="X,Y,YAW", help="B→A transform (m, m, rad): no alignment"),
    ] = None,
) -> None:
    """Align B onto A and score them: SSIM, distances between walls, overlap."""
    with cli_errors():
        from surveyor.eval.map_compare import compare_maps
        from surveyor.io.map_files import read_map

        given = None if transform is None else parse_transform(transform)
        if out is not None:
            out_folder(out)
        a, b = read_map(map_a), read_map(map_b)
        result = compare_maps(a, b, given)
        summary = _json_ready(result.summary())
        if out is not None:
            from surveyor.viz.map_compare_plot import plot_map_comparison

            out.mkdir(parents=True, exist_ok=True)
            (out / "compare.json").write_text(
                json.dumps({"a": str(map_a), "b": str(map_b), **summary}, indent=2) + "\n"
            )
            title = f"{map_a} (A) vs {map_b} (B), SSIM {result.ssim:.3f}"
            plot_map_comparison(out / "overlay.png", a, result.b_in_a, title=title)
        if as_json:
            typer.echo(json.dumps(summary))
        else:
            for line in _table(summary):
                say(line, out=out_console)
        if out is not None:
            say(f"wrote {out / 'overlay.png'}, {out / 'compare.json'}")


def register(app: typer.Typer) -> None:
    app.command("compare-maps", help="Align two occupancy maps and compare them (SSIM, distance).")(
        compare_maps_cmd
    )
