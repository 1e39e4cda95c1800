"""Graph SLAM against its baselines on the Freiburg logs: Hector SLAM and odometry alone.

Each (log, method) is a fresh ``surveyor map LOG --method M`` process, timed as a whole (start-up,
reading, mapping, writing the map); peak memory is that child's max RSS. Scored by
``surveyor eval relations DIR/scan_poses.tum LOG.relations --json`` (at the scanner, the frame
the relations are in). Methods: ``graph`` (ours, the default), ``hector`` (Hector's ROS
defaults: no odometry, map update after 0.4 m / 0.9 rad), ``hector+odom`` (the same with the
odometry's motion as each match's first guess: ``--set hector.use_odometry_guess=true``),
``odometry`` (the odometry poses). Replaces ``## Baselines (bench-baselines)`` in
``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from results_file import write_section

SECTION = "## Baselines (bench-baselines)"
LOGS = ("intel", "aces", "fr079")
METHODS = {  # name: surveyor map arguments
    "graph": ["--method", "graph"],
    "hector": ["--method", "hector"],
    "hector+odom": ["--method", "hector", "--set", "hector.use_odometry_guess=true"],
    "odometry": ["--method", "odometry"],
}


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def relations(poses: Path, rel: Path) -> dict[str, float]:
    cmd = [sys.executable, "-m", "surveyor.cli.main", "eval", "relations", str(poses), str(rel)]
    out = subprocess.run([*cmd, "--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def run(name: str, method: str, data: Path, out: Path) -> dict[str, object]:
    log = data / "slam2d" / f"{name}.sort.bag"
    cmd = [sys.executable, "-m", "surveyor.cli.main", "map", str(log), "-o", str(out), "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, *METHODS[method]], stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own rusage: per-run peak memory
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"surveyor map {log} {' '.join(METHODS[method])} failed")
    score = relations(out / "scan_poses.tum", data / "slam2d" / f"{name}.relations")
    report = json.loads((out / "report.json").read_text())
    inserted = report.get("scans_inserted")
    return {
        "name": name,
        "method": method,
        **score,
        "wall": wall,
        "log_seconds": report["log_seconds"],
        "peak_mb": usage.ru_maxrss / 1024.0,
        "map_scans": report["nodes"] if inserted is None else inserted,
        "loops": report.get("loop_closure_constraints", 0),
        "scans": report["scans_used"],
    }


def table(rows: list[dict[str, object]]) -> list[str]:
    lines = [
        "| dataset | method | abs. trans. error at the scanner (m) | max (m) | abs. rot. error (°) "
        "| wall (s) | real-time factor | peak MB | scans in the map (nodes) | loop closures | "
        "relations used/missing |",
        "|---|---|---|---:|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['method']} | {r['abs_trans_mean_m']:.4f} ± "
            f"{r['abs_trans_std_m']:.4f} | {r['abs_trans_max_m']:.2f} | "
            f"{r['abs_rot_mean_deg']:.3f} ± {r['abs_rot_std_deg']:.3f} | {r['wall']:.1f} | "
            f"{float(r['log_seconds']) / float(r['wall']):.1f}x | {r['peak_mb']:.0f} | "
            f"{r['map_scans']} / {r['scans']} | {r['loops']} | {r['used']}/{r['missing']} |"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--only", nargs="*", choices=LOGS, default=list(LOGS))
    ap.add_argument("--methods", nargs="*", choices=list(METHODS), default=list(METHODS))
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if not (args.data / "slam2d").is_dir():
        sys.exit(f"{args.data / 'slam2d'} is absent: nothing to benchmark")
    load0, rows = _load(), []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            for method in args.methods:
                r = run(name, method, args.data, Path(tmp) / f"{name}_{method}")
                rows.append(r)
                print(
                    f"{name} {method}: {r['abs_trans_mean_m']:.4f} m, "
                    f"{r['abs_rot_mean_deg']:.3f}°, {r['wall']:.1f} s wall",
                    flush=True,
                )
    head = [
        "Command: `make bench-baselines` (= `.venv/bin/python benchmarks/bench_baselines.py "
        "--data ../shared/data`); datasets: `slam2d/{intel,aces,fr079}.sort.bag` scored with "
        "their `.relations` (Kümmerle et al. 2009).  ",
        f"Date: {dt.date.today().isoformat()}; {os.cpu_count()} cores, shared (1-min load "
        f"average {load0} at the start, {_load()} at the end). Each row is one fresh "
        "`surveyor map LOG --method M` process: wall time and peak RSS are that process's "
        "(start-up, reading the bag, mapping, writing the map). The error is `surveyor eval "
        "relations DIR/scan_poses.tum LOG.relations` (every relation, short and long). "
        "`graph`: ours (default configuration, the profile it chooses); `hector`: the "
        "Hector-SLAM-style baseline (`mapping.hector_slam`) with Hector's ROS defaults, no "
        "odometry, no loop closure; `hector+odom`: the same with the odometry's motion as "
        "each match's first guess; `odometry`: the odometry poses at the scans. "
        "'Scans in the map': the scans inserted into the map (graph: the pose-graph nodes).",
        "",
    ]
    body = "\n".join(head + table(rows))
    print(body)
    if not args.no_write:
        write_section(SECTION, body)


if __name__ == "__main__":
    main()
