"""Map comparison (issue 18): SSIM and wall distances between maps, through the CLI.

    .venv/bin/python benchmarks/bench_map_compare.py --data ../shared/data [--reuse]

Maps, each made with the CLI (``surveyor sim WORLD --seed N`` for the whole route, then
``surveyor map`` with its defaults):
- the office from seeds 1 and 2: the same world, target SSIM ≥ 0.8;
- the office (seed 1) against the loop and the corridor (seed 1): different worlds, target
  SSIM ≤ 0.5;
- intel (``slam2d/intel.sort.bag``) mapped with the defaults and with ``--no-odometry``
  (laser only): no target, the figure is reported.
Each pair is scored with ``surveyor compare-maps A B --json -o DIR`` (alignment by scan
matching); its overlay.png lands in ``--out``. ``--reuse`` keeps maps already in ``--out``
(made by an earlier run of this script) instead of mapping again.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
from pathlib import Path

from bench_cli import load_average as _load
from bench_cli import run_surveyor as _run
from results_file import write_section

SECTION = "## Map comparison (bench-map-compare)"


def _map(out: Path, name: str, log: Path, extra: list[str], reuse: bool) -> tuple[Path, str]:
    """``surveyor map LOG -o OUT/NAME`` (kept with ``reuse``); the map and how long it took."""
    target = out / name
    if reuse and (target / "map.yaml").exists():
        wall = json.loads((target / "report.json").read_text())["wall_seconds"]
        return target / "map.yaml", f"{wall:.0f} s (an earlier run, reused)"
    _, wall = _run("map", str(log), "-o", str(target), "--quiet", *extra)
    return target / "map.yaml", f"{wall:.0f} s"


def _sim_map(out: Path, world: str, seed: int, reuse: bool) -> tuple[Path, str]:
    sim = out / f"{world}{seed}_sim"
    if not (reuse and (out / f"{world}{seed}" / "map.yaml").exists()):
        _run("sim", world, "-o", str(sim), "--seed", str(seed))
    return _map(out, f"{world}{seed}", sim, [], reuse)


def _compare(out: Path, name: str, a: Path, b: Path) -> dict:
    text, wall = _run("compare-maps", str(a), str(b), "--json", "-o", str(out / name))
    r = json.loads(text)
    r["wall_s"] = wall
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/out/map_compare"))
    ap.add_argument("--reuse", action="store_true", help="keep maps already in --out")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    load0 = _load()
    args.out.mkdir(parents=True, exist_ok=True)
    maps: dict[str, tuple[Path, str]] = {}
    for world, seed in (("office", 1), ("office", 2), ("loop", 1), ("corridor", 1)):
        maps[f"{world}{seed}"] = _sim_map(args.out, world, seed, args.reuse)
    intel = args.data / "slam2d" / "intel.sort.bag"
    maps["intel"] = _map(args.out, "intel", intel, [], args.reuse)
    no_odom = ["--no-odometry"]
    maps["intel_no_odometry"] = _map(args.out, "intel_no_odometry", intel, no_odom, args.reuse)
    pairs = [
        ("office seed 1 / seed 2", "office1", "office2", "≥ 0.8", lambda s: s >= 0.8),
        ("office / loop", "office1", "loop1", "≤ 0.5", lambda s: s <= 0.5),
        ("office / corridor", "office1", "corridor1", "≤ 0.5", lambda s: s <= 0.5),
        ("intel defaults / --no-odometry", "intel", "intel_no_odometry", "-", None),
    ]
    lines = [
        "| maps (A / B) | SSIM near walls | target | SSIM whole overlap | overlap (IoU) "
        "| distance mean / p95 (m) | A→B mean / p95 | B→A mean / p95 | transform x, y (m), "
        "yaw (°) | B walls on A's | compare wall (s) |",
        "|---|---:|---|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for label, a, b, target, ok in pairs:
        r = _compare(args.out, f"{a}_vs_{b}", maps[a][0], maps[b][0])
        x, y, yaw = r["transform"]
        verdict = "" if ok is None else (" met" if ok(r["ssim"]) else " **missed**")
        lines.append(
            f"| {label} | {r['ssim']:.3f} | {target}{verdict} | {r['ssim_overlap']:.3f} | "
            f"{r['overlap']:.3f} | {r['distance_mean_m']:.3f} / {r['distance_p95_m']:.3f} | "
            f"{r['distance_a_to_b_mean_m']:.3f} / {r['distance_a_to_b_p95_m']:.3f} | "
            f"{r['distance_b_to_a_mean_m']:.3f} / {r['distance_b_to_a_p95_m']:.3f} | "
            f"{x:.3f}, {y:.3f}, {yaw * 57.29577951308232:.2f} | {100 * r['match_inliers']:.0f} % "
            f"| {r['wall_s']:.1f} |"
        )
    made = ", ".join(f"{k} {v[1]}" for k, v in maps.items())
    head = [
        "Command: `make bench-map-compare` (`benchmarks/bench_map_compare.py "
        f"--data {args.data}{' --reuse' if args.reuse else ''}`)  ",
        f"Date: {dt.date.today()}; Python {platform.python_version()}, {os.cpu_count()} cores "
        f"(shared: 1-min load average {load0} at the start, {_load()} at the end).  ",
        "Data: simulated office (seeds 1, 2), loop and corridor (seed 1), each `surveyor sim "
        "WORLD --seed N` over its whole route then `surveyor map` with the defaults; "
        f"{intel} mapped with the defaults and with `--no-odometry`. Mapping wall time: {made}.",
        "",
        "Scored with `surveyor compare-maps A B --json` (B aligned onto A by scan matching: 1° "
        "rotation steps with FFT translation search on a coarse grid, then least squares on A's "
        "distance transform). SSIM: window 7 cells, data range 1; 'near walls' averages the "
        "SSIM map over the overlap cells whose window holds a wall of either map (the figure "
        "the targets are for), 'whole overlap' over every overlap cell (free space scores 1 "
        "in both maps whatever the walls do). Distances: each occupied cell to the other map's "
        "nearest occupied cell; symmetric = both directions pooled.",
        "",
    ]
    text = "\n".join(head + lines)
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
