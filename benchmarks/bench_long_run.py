"""A long run: hours of simulated driving through ``surveyor map``, cost and memory over time.

``surveyor sim office --duration D`` (the route loops, so the robot keeps revisiting the same
rooms), then ``surveyor map`` on it in this process with its timeline (``report.json``'s
``timeline``, :mod:`surveyor.pipelines.run_timeline`) sampled every ``--every`` scans. Per-scan
cost is CPU seconds per scan (the process's CPU time: the machine is shared, so wall time also
measures the other jobs) over the first and the last 10 % of the scans, and wall seconds the
same way. Memory: the resident set size over time next to the bytes the map holds (submap grids,
the loop-closure matchers' precomputed grids, the nodes' points and scans, the scans kept for the
refinement): growth beyond the map's is a leak. Replaces the ``## Long run (bench-long-run)``
section of ``benchmarks/RESULTS.md`` and writes ``benchmarks/long_run.png``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from results_file import RESULTS, write_section

from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.map_job import map_log

SECTION = "## Long run (bench-long-run)"
HERE = Path(__file__).resolve().parent
PLOT = HERE / "long_run.png"
MB = 2**20
MAP_COLUMNS = ("submap_grid_bytes", "matcher_grid_bytes", "node_bytes", "scan_bytes")


def simulate(world: str, duration: float, seed: int, out: Path) -> float:
    """``surveyor sim`` into ``out`` (kept: a second run with the same arguments reuses it)."""
    stamp = out / "args.json"
    args = {"world": world, "duration": duration, "seed": seed}
    if stamp.exists() and json.loads(stamp.read_text()) == args and (out / "sim.mcap").exists():
        return 0.0
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "surveyor.cli.main", "sim", world, "-o", str(out)]
    cmd += ["--duration", str(duration), "--seed", str(seed)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    stamp.write_text(json.dumps(args))
    return time.perf_counter() - t0


def window_cost(tl: dict[str, list[float]], column: str, lo: float, hi: float) -> float:
    """Seconds of ``column`` per scan between the samples at fractions ``lo``..``hi`` of the
    scans (the nearest samples inside; from the first sample at the earliest, so the start-up
    before it, opening the log and the first scans, is not counted)."""
    scans = np.asarray(tl["scans"], dtype=float)
    y = np.asarray(tl[column], dtype=float)
    total = scans[-1]
    a = int(np.searchsorted(scans, lo * total, side="left"))
    b = int(np.searchsorted(scans, hi * total, side="right")) - 1
    return float((y[b] - y[a]) / (scans[b] - scans[a]))


def summarize(tl: dict[str, list[float]]) -> dict[str, float]:
    out: dict[str, float] = {}
    for col, key in (("cpu_seconds", "cpu"), ("wall_seconds", "wall")):
        first = window_cost(tl, col, 0.0, 0.1)
        last = window_cost(tl, col, 0.9, 1.0)
        out.update({f"{key}_first": first, f"{key}_last": last, f"{key}_ratio": last / first})
    rss = np.asarray(tl["rss_bytes"], dtype=float)
    held = sum(np.asarray(tl[c], dtype=float) for c in MAP_COLUMNS)
    out.update(
        rss_start=rss[0],
        rss_end=rss[-1],
        rss_max=rss.max(),
        map_start=held[0],
        map_end=held[-1],
        unexplained_growth=(rss[-1] - rss[0]) - (held[-1] - held[0]),
    )
    for c in MAP_COLUMNS:
        out[c] = float(tl[c][-1])
    return out


def plot(tl: dict[str, list[float]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log_h = np.asarray(tl["log_seconds"], dtype=float) / 3600.0
    scans = np.asarray(tl["scans"], dtype=float)
    ds = np.diff(scans)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for col, label in (("cpu_seconds", "CPU"), ("wall_seconds", "wall")):
        per_scan = np.diff(np.asarray(tl[col], dtype=float)) / ds * 1e3
        ax1.plot(log_h[1:], per_scan, lw=0.6, label=f"{label} ms/scan", alpha=0.8)
    ax1.set_ylabel(f"ms per scan (per {tl['every_scans']} scans)")
    ax1.set_ylim(bottom=0)
    ax1.legend(loc="upper left")
    ax1.set_title(title)
    held = np.cumsum([np.asarray(tl[c], dtype=float) / MB for c in MAP_COLUMNS], axis=0)
    rss = np.asarray(tl["rss_bytes"], dtype=float) / MB
    ax2.plot(log_h, rss, color="k", lw=1.2, label="resident set size")
    base = rss[0] - held[-1][0]  # the process before the map: start-up, libraries, the log
    names = ("submap grids", "matcher grids", "nodes' points", "scans (nodes, refinement)")
    lower = np.full_like(rss, base)
    for k, name in enumerate(names):
        ax2.fill_between(log_h, lower, base + held[k], alpha=0.35, label=name)
        lower = base + held[k]
    ax2.set_ylabel("MB")
    ax2.set_xlabel("simulated driving (h)")
    ax2.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def section(args: argparse.Namespace, report: dict, s: dict[str, float], times: dict) -> str:
    tl = report["timeline"]
    cmd = "make bench-long-run" if args.duration == 10800 else "benchmarks/bench_long_run.py"
    hours = report["log_seconds"] / 3600
    mb = {k: s[k] / MB for k in s if k.startswith(("rss", "map", "unexpl")) or "bytes" in k}
    lines = [
        f"Command: `{cmd}` (= `.venv/bin/python benchmarks/bench_long_run.py --duration "
        f"{args.duration:g} --every {args.every}`): `surveyor sim {args.world} --duration "
        f"{args.duration:g} --seed {args.seed}` (the route loops: {hours:.2f} h of driving,"
        f" {report['scans_used']} scans), then `surveyor map` on it with the "
        "default configuration, its timeline sampled every "
        f"{tl['every_scans']} scans.  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"{os.cpu_count()} cores ({platform.machine()}), shared with other jobs: 1-min load "
        f"average {times['load_start']:.1f} at the start, {times['load_end']:.1f} at the end. "
        f"Simulation {times['sim']:.0f} s, mapping {report['wall_seconds']:.0f} s wall "
        f"(real-time factor {report['real_time_factor']:.1f}x; the final optimization, "
        f"refinement and rendering {tl['finish_wall_seconds'] - tl['wall_seconds'][-1]:.0f} s "
        "of it).",
        "",
        "Per-scan cost is the mapping process's CPU time per scan (wall time on a shared "
        "machine also counts the other jobs; given for reference).",
        "",
        "| | first 10 % of the scans | last 10 % | last / first | must |",
        "|---|---:|---:|---:|---|",
        f"| CPU ms per scan | {s['cpu_first'] * 1e3:.2f} | {s['cpu_last'] * 1e3:.2f} | "
        f"{s['cpu_ratio']:.2f} | ≤ 1.5 |",
        f"| wall ms per scan | {s['wall_first'] * 1e3:.2f} | {s['wall_last'] * 1e3:.2f} | "
        f"{s['wall_ratio']:.2f} | |",
        "",
        f"Graph at the end: {report['nodes']} nodes, {report['submaps']} submaps, "
        f"{report['constraints']} constraints ({report['loop_closure_constraints']} loop "
        f"closures), {report['optimizations']} periodic optimizations "
        f"({report['optimization_seconds_total']:.0f} s), final optimization "
        f"{report['final_optimization_seconds']:.0f} s.",
        "",
        "| memory (MB) | start (first sample) | end (all scans matched) | growth |",
        "|---|---:|---:|---:|",
        f"| resident set size | {mb['rss_start']:.0f} | {mb['rss_end']:.0f} | "
        f"{mb['rss_end'] - mb['rss_start']:.0f} |",
        f"| map held (expected bytes) | {mb['map_start']:.0f} | {mb['map_end']:.0f} | "
        f"{mb['map_end'] - mb['map_start']:.0f} |",
        f"| growth not explained by the map | | | {mb['unexplained_growth']:.0f} |",
        "",
        f"The map at the end: submap grids {mb['submap_grid_bytes']:.0f} MB (uint16 cells), "
        f"loop-closure matchers' precomputed grids {mb['matcher_grid_bytes']:.0f} MB (uint8, "
        f"one stack per submap searched), nodes' thinned points {mb['node_bytes']:.0f} MB, "
        f"scans (every node's hits and misses for rendering, every scan's hits for the "
        f"refinement) {mb['scan_bytes']:.0f} MB. Peak RSS {mb['rss_max']:.0f} MB while "
        f"matching, {tl['finish_rss_bytes'] / MB:.0f} MB after the final phase.",
        "",
        "![cost and memory over time](long_run.png)",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10800.0, help="simulated seconds")
    ap.add_argument("--world", default="office")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--every", type=int, default=100, help="scans between timeline samples")
    ap.add_argument("--out", type=Path, default=HERE / "out" / "long_run")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    ap.add_argument("--from-report", type=Path, help="summarize this report.json, run nothing")
    args = ap.parse_args()
    if args.from_report is not None:
        report = json.loads(args.from_report.read_text())
        finish(args, report, {"load_start": float("nan"), "load_end": float("nan"), "sim": 0.0})
        return
    times = {"load_start": os.getloadavg()[0]}
    sim_dir = args.out / f"sim_{args.world}_{args.duration:g}_{args.seed}"
    times["sim"] = simulate(args.world, args.duration, args.seed, sim_dir)
    map_dir = args.out / "map"
    res = map_log(sim_dir / "sim.mcap", map_dir, MapConfig(), timeline_every=args.every)
    times["load_end"] = os.getloadavg()[0]
    finish(args, res.report, times)


def finish(args: argparse.Namespace, report: dict, times: dict[str, float]) -> None:
    s = summarize(report["timeline"])
    print(json.dumps(s, indent=1))
    title = f"surveyor map, {args.world}, {report['log_seconds'] / 3600:.2f} h simulated driving"
    if args.no_write:
        plot(report["timeline"], args.out / "long_run.png", title)
        return
    plot(report["timeline"], PLOT, title)
    write_section(SECTION, section(args, report, s, times))
    print(f"updated {RESULTS} and {PLOT}")


if __name__ == "__main__":
    main()
