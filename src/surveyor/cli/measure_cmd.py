"""``surveyor measure MAP.yaml [-o DIR] [--json] [--between x1,y1,x2,y2]``: walls, boxes and
rooms measured on an occupancy map, and a tape measure between two points."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, make_console, out_folder, say
from surveyor.core.errors import ConfigError

out_console = make_console()


def parse_between(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``x1,y1,x2,y2`` (m) as two points."""
    try:
        v = [float(s) for s in text.split(",")]
    except ValueError:
        raise ConfigError(f"--between {text!r}: expected x1,y1,x2,y2 (numbers)") from None
    if len(v) != 4 or not all(math.isfinite(a) for a in v):
        raise ConfigError(f"--between {text!r}: expected x1,y1,x2,y2 (four finite numbers)")
    return (v[0], v[1]), (v[2], v[3])


def _pt(p: tuple[float, float] | None) -> str:
    return "-" if p is None else f"({p[0]:.3f}, {p[1]:.3f})"


def _table(result: dict, tapes: list[dict]) -> None:
    segs, boxes, rooms = result["segments"], result["boxes"], result["rooms"]
    say(f"{len(segs)} wall segments (longest first)", out=out_console)
    say(f"  {'from':>18} {'to':>18} {'length m':>9} {'rms m':>7}", out=out_console)
    for s in sorted(segs, key=lambda s: -s["length"]):
        line = f"  {_pt(s['start']):>18} {_pt(s['end']):>18} {s['length']:>9.3f} {s['rms']:>7.4f}"
        say(line, out=out_console)
    say(f"{len(boxes)} boxes (width, depth between the sides' centre lines)", out=out_console)
    say(f"  {'centre':>18} {'width m':>8} {'depth m':>8} {'yaw °':>6} sides", out=out_console)
    for b in boxes:
        say(
            f"  {_pt(b['centre']):>18} {b['width']:>8.3f} {b['depth']:>8.3f} "
            f"{math.degrees(b['yaw']):>6.1f} {b['sides']:>5}",
            out=out_console,
        )
    say(f"{len(rooms)} rooms (between the walls' centre lines)", out=out_console)
    say(f"  {'centre':>18} {'length m':>9} {'width m':>8} {'area m²':>8}", out=out_console)
    for r in rooms:
        say(
            f"  {_pt(r['centre']):>18} {r['length']:>9.3f} {r['width']:>8.3f} {r['area']:>8.1f}",
            out=out_console,
        )
    for t in tapes:
        span = "the line leaves the map" if t["span"] is None else f"{t['span']:.3f} m"
        say(
            f"between {_pt(t['a'])} and {_pt(t['b'])}: {t['distance']:.3f} m; free span "
            f"{span} (walls at {_pt(t['hit_back'])} and {_pt(t['hit_ahead'])})",
            out=out_console,
        )


def measure(
    map_yaml: Annotated[Path, typer.Argument(metavar="MAP.yaml", help="map_server map")],
    out: Annotated[
        Path | None, typer.Option("-o", "--out", metavar="DIR", help="write measure.json/png")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of tables")] = False,
    between: Annotated[
        list[str] | None,
        typer.Option(
            metavar="X1,Y1,X2,Y2",
            help="distance of two points and the free span through the first along the line "
            "(wall to wall); repeat for several",
        ),
    ] = None,
) -> None:
    """Measure walls, boxes and rooms on a map; with --between, a tape measure."""
    with cli_errors():
        from dataclasses import asdict

        from surveyor.eval.map_measure import measure_map, tape_measure
        from surveyor.io.map_files import read_map

        pairs = [parse_between(b) for b in between or []]
        occ = read_map(map_yaml)
        m = measure_map(occ)
        tapes = [tape_measure(occ, a, b) for a, b in pairs]
        result = m.to_dict()
        result["map"] = str(map_yaml)
        result["between"] = [asdict(t) for t in tapes]
        if out is not None:
            from surveyor.viz.map_measure_plot import plot_map_measure

            out_folder(out).mkdir(parents=True, exist_ok=True)
            (out / "measure.json").write_text(json.dumps(result, indent=1) + "\n")
            plot_map_measure(out / "measure.png", occ, m, tapes, title=str(map_yaml))
        if as_json:
            say(json.dumps(result, indent=1), out=out_console)
        else:
            _table(result, result["between"])
        if out is not None:
            say(f"wrote {out / 'measure.json'} and {out / 'measure.png'}")


def register(app: typer.Typer) -> None:
    app.command("measure", help="Measure walls, boxes, rooms and distances on a map.")(measure)
