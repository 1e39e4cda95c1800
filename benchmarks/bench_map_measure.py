"""Measuring on maps (issue 18): the simulated office's boxes and rooms against the world's
exact geometry, and fr079's corridor widths on our map against the corrected log's map.

    .venv/bin/python benchmarks/bench_map_measure.py --data ../shared/data [--work DIR]

- Office: ``surveyor sim office -o DIR --seed 1``, ``surveyor map DIR -o MAPDIR``, then
  ``measure_map`` on the map. The true boxes and rooms come from
  ``get_world("office").segments`` (tests/test_map_measure.py's ``true_boxes``/``true_rooms``);
  the map is put in the world's frame by aligning (SE(2)) its trajectory on the ground truth.
  Target: mean absolute error of the measured sizes ≤ 3 cm.
- fr079: ``surveyor map slam2d/fr079.sort.bag`` (ours) and ``surveyor map
  carmen/freiburg-079-corrected.log.gz`` (the log's corrected poses as odometry, /odom_laser).
  The two maps' frames are related by aligning the trajectories (time offset searched, the
  bag's stamps are not the log's). The corridor's centre line is fitted on the corrected map
  from tapes across it; then the tape (``tape_measure``, as ``surveyor measure --between``)
  runs perpendicular to it at each place on both maps.
Replaces the ``## Map measurement (bench-map-measure)`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results_file import write_section

from surveyor.core.errors import ConfigError
from surveyor.eval.alignment import umeyama
from surveyor.eval.map_measure import TapeMeasure, measure_map, tape_measure
from surveyor.io.map_files import OccupancyMap, read_map
from surveyor.io.tum import read_tum
from surveyor.sim.worlds import get_world

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the truth of the office is derived by the tests' helpers
from tests.test_map_measure import compare_office, map_to_world  # noqa: E402

SECTION = "## Map measurement (bench-map-measure)"
SURVEYOR = str(Path(sys.executable).parent / "surveyor")
CORRIDOR_X = np.arange(-22.0, 6.5, 1.0)  # m, along fr079's main corridor (corrected map)
MAX_CORRIDOR = 3.2  # m, wider spans at a place are a door or an opening, not the corridor


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def run(*args: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([SURVEYOR, *args], check=True, capture_output=True)
    return time.perf_counter() - t0


def bench_office(work: Path) -> tuple[list[dict], float]:
    run("sim", "office", "-o", str(work / "sim"), "--seed", "1")
    wall = run("map", str(work / "sim"), "-o", str(work / "map"), "--quiet")
    m = measure_map(read_map(work / "map" / "map.yaml"))
    r, t = map_to_world(work / "map", work / "sim")
    rows = compare_office(m, get_world("office").segments, r, t)
    for row in rows:  # sides seen of the matched box
        row["sides"] = None
        if row["kind"] == "box" and row["measured"] is not None:
            c = np.array(row["centre"])
            b = min(m.boxes, key=lambda b: np.linalg.norm(r @ np.array(b.centre) + t - c))
            row["sides"] = b.sides
    return rows, wall


def align_logs(ours: Path, ref: Path) -> tuple[np.ndarray, np.ndarray, float, float]:
    """``R, t`` taking our map's points into the reference map, the time offset (s) and the
    RMS (m) of the aligned positions."""
    a, b = read_tum(ours / "trajectory.tum"), read_tum(ref / "trajectory.tum")
    best: tuple[float, float, np.ndarray, np.ndarray] | None = None
    start = a.stamps[0] - b.stamps[0]
    for off in np.arange(start - 20.0, start + 20.0, 0.02):
        s = a.stamps - off
        ok = (s > b.stamps[0]) & (s < b.stamps[-1])
        p = np.column_stack([np.interp(s[ok], b.stamps, b.positions[:, i]) for i in (0, 1)])
        r, t, _ = umeyama(a.positions[ok, :2], p)
        rms = float(np.sqrt(np.mean(np.sum((a.positions[ok, :2] @ r.T + t - p) ** 2, axis=1))))
        if best is None or rms < best[0]:
            best = (rms, float(off), r, t)
    assert best is not None
    return best[2], best[3], best[1], best[0]


def _tape(occ: OccupancyMap, p: np.ndarray, direction: np.ndarray) -> TapeMeasure | None:
    """The tape from ``p`` along ``direction``; None where ``p`` is on an occupied cell."""
    try:
        return tape_measure(occ, tuple(p), tuple(p + direction))
    except ConfigError:
        return None


def corridor_places(ref: OccupancyMap) -> tuple[list[tuple[np.ndarray, np.ndarray]], float]:
    """Points on the corridor's centre line and the unit normal there, on the reference map:
    tapes along y at ``CORRIDOR_X`` give the walls; a line through their midpoints (where the
    span is the corridor's) is the centre line. Returns (point, normal) pairs and its angle."""
    mids = []
    for x in CORRIDOR_X:
        tp = _tape(ref, np.array([x, 0.5]), np.array([0.0, 1.0]))
        if (
            tp is not None
            and tp.span is not None
            and tp.span < MAX_CORRIDOR
            and tp.hit_back
            and tp.hit_ahead
        ):
            mids.append((x, (tp.hit_back[1] + tp.hit_ahead[1]) / 2))
    xy = np.array(mids)
    slope, icpt = np.polyfit(xy[:, 0], xy[:, 1], 1)
    ang = math.atan(slope)
    normal = np.array([-math.sin(ang), math.cos(ang)])
    return [(np.array([x, slope * x + icpt]), normal) for x in xy[:, 0]], ang


def bench_fr079(data: Path, work: Path) -> dict:
    walls = {
        "ours": run("map", str(data / "slam2d" / "fr079.sort.bag"), "-o", str(work / "fr079")),
        "ref": run(
            "map",
            str(data / "carmen" / "freiburg-079-corrected.log.gz"),
            "-o",
            str(work / "fr079_corrected"),
        ),
    }
    ours, ref = (
        read_map(work / "fr079" / "map.yaml"),
        read_map(work / "fr079_corrected" / "map.yaml"),
    )
    r, t, offset, rms = align_logs(work / "fr079", work / "fr079_corrected")
    places, ang = corridor_places(ref)
    rows = []
    for p, n in places:
        tr = _tape(ref, p, n)
        q, qn = r.T @ (p - t), r.T @ n  # the same place and direction in our map
        to = _tape(ours, q, qn)
        if tr is None or tr.span is None or tr.span >= MAX_CORRIDOR:
            continue
        rows.append({"ref_xy": p, "ours_xy": q, "ref": tr.span, "ours": to and to.span})
    return {"rows": rows, "offset": offset, "rms": rms, "angle": ang, "walls": walls}


def _f(v: float | None, digits: int = 3) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def office_text(rows: list[dict], wall: float) -> list[str]:
    lines = [
        "| kind | true centre (m) | true size (m) | measured (m) | error (cm) | sides seen |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        c = f"({row['centre'][0]:.2f}, {row['centre'][1]:.2f})"
        tr = f"{row['true'][0]:.3f} × {row['true'][1]:.3f}"
        me = "not found" if row["measured"] is None else " × ".join(_f(v) for v in row["measured"])
        er = "" if row["error"] is None else " / ".join(f"{100 * e:+.1f}" for e in row["error"])
        sides = "" if row.get("sides") is None else str(row["sides"])
        lines.append(f"| {row['kind']} | {c} | {tr} | {me} | {er} | {sides} |")
    lines.append("")
    for kind, plural in (("box", "boxes"), ("room", "rooms")):
        found = [x for x in rows if x["kind"] == kind and x["error"] is not None]
        total = sum(1 for x in rows if x["kind"] == kind)
        errs = np.abs([e for x in found for e in x["error"]])
        mean = f"{100 * errs.mean():.2f} cm" if len(errs) else "—"
        extra = ""
        if kind == "box":
            four = np.abs([e for x in found if x.get("sides") == 4 for e in x["error"]])
            if len(four):
                extra = (
                    f"; boxes seen on all 4 sides: {100 * four.mean():.2f} cm ({len(four) // 2})"
                )
        verdict = "met" if len(errs) and errs.mean() <= 0.03 else "MISSED"
        lines.append(
            f"- {plural}: {len(found)} of {total} measured; mean |error| over both sizes "
            f"{mean} (target ≤ 3 cm: {verdict}){extra}."
        )
    lines.append(f"- `surveyor map` of the office run took {wall:.1f} s wall.")
    return lines


def fr079_text(res: dict) -> list[str]:
    lines = [
        "| place on the corrected map (m) | same place on ours (m) | corrected log's map (m) "
        "| our map (m) | ours − corrected (cm) |",
        "|---|---|---|---|---|",
    ]
    diffs = []
    for row in res["rows"]:
        d = None if row["ours"] is None else row["ours"] - row["ref"]
        if d is not None:
            diffs.append(d)
        lines.append(
            f"| ({row['ref_xy'][0]:.2f}, {row['ref_xy'][1]:.2f}) | "
            f"({row['ours_xy'][0]:.2f}, {row['ours_xy'][1]:.2f}) | {_f(row['ref'])} | "
            f"{_f(row['ours'])} | {'—' if d is None else f'{100 * d:+.1f}'} |"
        )
    dd = np.array(diffs)
    lines.append("")
    if len(dd):
        lines.append(
            f"- {len(dd)} places: mean difference {100 * dd.mean():+.2f} cm, mean |difference| "
            f"{100 * np.abs(dd).mean():.2f} cm, largest {100 * np.abs(dd).max():.1f} cm."
        )
    lines.append(
        f"- Frames: our trajectory aligned on the corrected one with a time offset of "
        f"{res['offset']:.2f} s (RMS {100 * res['rms']:.1f} cm); the corridor's centre line runs "
        f"at {math.degrees(res['angle']):.1f}° on the corrected map; the tape is perpendicular "
        f"to it, from the centre line. `surveyor map` wall times: ours "
        f"{res['walls']['ours']:.0f} s, corrected log {res['walls']['ref']:.0f} s."
    )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data")
    ap.add_argument("--work", type=Path, default=None, help="keep the runs here")
    args = ap.parse_args()
    load0 = _load()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        rows, wall = bench_office(work / "office")
        fr = bench_fr079(args.data, work)
    head = [
        "Command: `make bench-map-measure` (`.venv/bin/python benchmarks/bench_map_measure.py "
        "--data ../shared/data`).",
        f"Date: {dt.date.today()}; Python {platform.python_version()}, {os.cpu_count()} cores "
        f"(shared: 1-min load average {load0} at the start, {_load()} at the end).",
        "",
        "Sizes are between the centre lines of the occupied bands (the walls' and the boxes' "
        "surfaces as the LiDAR saw them), compared with the zero-thickness segments of the world. "
        "Boxes: width × depth (longer side first); rooms: length × width, doors closed. A box "
        "seen on fewer than 4 sides has a size that runs to a seen side's end.",
        "",
        "**Simulated office** (`surveyor sim office --seed 1`, `surveyor map`; truth from "
        '`get_world("office").segments`; boxes within 0.3 m, rooms within 1 m of the truth count '
        "as found; the corridor's wall columns are part of the walls in the map):",
        "",
    ]
    fr_head = [
        "",
        "**fr079 corridor widths** (`tape_measure`, as `surveyor measure MAP --between`): "
        "`slam2d/fr079.sort.bag` mapped by `surveyor map` vs "
        "`carmen/freiburg-079-corrected.log.gz` mapped by `surveyor map` on its corrected "
        f"poses (/odom_laser); places where the corrected map's span is under {MAX_CORRIDOR} m. "
        "A tape's ends are the centres of the first occupied cells: one cell (5 cm) is its "
        "resolution.",
        "",
    ]
    text = "\n".join(head + office_text(rows, wall) + fr_head + fr079_text(fr))
    print(text)
    write_section(SECTION, text)


if __name__ == "__main__":
    main()
