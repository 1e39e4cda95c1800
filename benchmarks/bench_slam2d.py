"""2D SLAM on the Freiburg benchmark logs: accuracy (relation metric), wall time, memory.

Each dataset is mapped by a fresh ``surveyor map`` process with the default configuration (the
same for all three logs), timed as a whole process (start-up and final optimization included);
peak memory is the child's max RSS. Scores come from ``surveyor eval relations``. Replaces the
``## 2D SLAM (bench-slam2d)`` section of ``benchmarks/RESULTS.md``.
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

SECTION = "## 2D SLAM (bench-slam2d)"
DATASETS = {  # name: (log, relations, must / goal abs. trans. error (m), wall must (s))
    "intel": ("intel.sort.bag", "intel.relations", 0.030, 0.020, 150.0),
    "aces": ("aces.sort.bag", "aces.relations", 0.044, 0.035, 76.0),
    "fr079": ("fr079.sort.bag", "fr079.relations", 0.056, 0.040, 59.0),
}
CARTOGRAPHER = {"intel": (0.0229, 0.453), "aces": (0.0375, 0.373), "fr079": (0.0452, 0.538)}


def surveyor(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "surveyor.cli.main", *args]
    return subprocess.run(cmd, check=True, capture_output=True, text=True)


def run(name: str, data: Path, out: Path, overrides: list[str]) -> dict[str, object]:
    log, rel, must, goal, wall_must = DATASETS[name]
    sets = [a for o in overrides for a in ("--set", o)]
    cmd = [sys.executable, "-m", "surveyor.cli.main", "map", str(data / "slam2d" / log)]
    t0 = time.perf_counter()
    proc = subprocess.Popen([*cmd, "-o", str(out), "--quiet", *sets])
    # wait4 gives this child's own rusage, so peak memory is per dataset.
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"surveyor map failed on {log} (exit {proc.returncode})")
    score = json.loads(
        surveyor(
            "eval", "relations", str(out / "trajectory.tum"), str(data / "slam2d" / rel), "--json"
        ).stdout
    )
    # The same trajectory at the scanner (scan_poses.tum): the frame the Freiburg relations
    # turn out to be in where the laser is mounted off base_link (fr079, 0.04 m ahead).
    at_scanner = json.loads(
        surveyor(
            "eval", "relations", str(out / "scan_poses.tum"), str(data / "slam2d" / rel), "--json"
        ).stdout
    )
    report = json.loads((out / "report.json").read_text())
    return {
        "scanner_trans": at_scanner["abs_trans_mean_m"],
        "scanner_trans_std": at_scanner["abs_trans_std_m"],
        "odometry_lag": report.get("odometry_time_offset"),
        "profile": report.get("profile") or "none",
        "name": name,
        "trans": score["abs_trans_mean_m"],
        "trans_std": score["abs_trans_std_m"],
        "rot": score["abs_rot_mean_deg"],
        "rot_std": score["abs_rot_std_deg"],
        "used": score["used"],
        "missing": score["missing"],
        "wall": wall,
        "log_seconds": report["log_seconds"],
        "peak_mb": usage.ru_maxrss / 1024.0,
        "loops": report["loop_closure_constraints"],
        "nodes": report["nodes"],
        "must": must,
        "goal": goal,
        "wall_must": wall_must,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--only", nargs="*", choices=list(DATASETS), default=list(DATASETS))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if not (args.data / "slam2d").is_dir():
        sys.exit(f"{args.data / 'slam2d'} is absent: nothing to benchmark")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only:
            r = run(name, args.data, Path(tmp) / name, args.overrides)
            rows.append(r)
            print(
                f"{name}: {r['scanner_trans']:.4f} ± {r['scanner_trans_std']:.4f} m at the "
                f"scanner, {r['rot']:.3f}°, "
                f"{r['wall']:.1f} s wall ({r['log_seconds'] / r['wall']:.1f}x), "
                f"{r['peak_mb']:.0f} MB, {r['loops']} loop closures",
                flush=True,
            )
    lines = [
        "Command: `make bench-slam2d` (= `.venv/bin/python benchmarks/bench_slam2d.py --data "
        "../shared/data`"
        + "".join(f" --set {o}" for o in args.overrides)
        + "); default configuration for all three logs.  ",
        f"Date: {dt.date.today().isoformat()}; {os.cpu_count()} cores. Wall time is the whole "
        "`surveyor map` process (start-up, reading, SLAM, final optimization, writing the map). "
        "Peak memory is the max RSS of that process. The logs are scored at the scanner "
        "(`scan_poses.tum`), the frame the Freiburg relations are in; `trajectory.tum` "
        "(base_link) differs where the laser is off base_link (fr079). The profile is the one "
        "`surveyor map` chose from the log (`report.json`).",
        "",
        "| dataset | abs. trans. error at the scanner (m) | abs. rot. error (°) | "
        "must / goal (m) | at base_link (m) | Cartographer (m / °) | wall (s) | must (s) | "
        "real-time factor | peak MB | loop closures | odometry lag (s) | profile | "
        "relations used/missing |",
        "|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        c = CARTOGRAPHER[str(r["name"])]
        lines.append(
            f"| {r['name']} | {r['scanner_trans']:.4f} ± {r['scanner_trans_std']:.4f} | "
            f"{r['rot']:.3f} ± {r['rot_std']:.3f} | ≤ {r['must']} / ≤ {r['goal']} | "
            f"{r['trans']:.4f} ± {r['trans_std']:.4f} | "
            f"{c[0]} / {c[1]} | {r['wall']:.1f} | ≤ {r['wall_must']:.0f} | "
            f"{r['log_seconds'] / r['wall']:.1f}x | {r['peak_mb']:.0f} | {r['loops']} | "
            f"{r['odometry_lag']} | {r['profile']} | {r['used']}/{r['missing']} |"
        )
    body = "\n".join(lines)
    print(body)
    if not args.no_write:
        write_section(SECTION, body)


if __name__ == "__main__":
    main()
