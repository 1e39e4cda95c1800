"""Several trajectories in one map (issue #17), with the single default configuration.

- Seed 000 Table 5 on intel: `surveyor map intel.sort.bag --split N` cuts the log into N
  trajectories of equal duration (no odometry across the cuts, start poses unknown) mapped into
  one map; its relation error over the whole log at the scanner, against the unsplit run, must be
  ≤ 1.2×, every part linked, and the wall time ≤ 1.3× the unsplit run's.
- Two simulated robots in one world (`surveyor sim office --robots 2`): one map, each robot's
  ATE under one alignment for both ≤ 0.05 m.

Replaces the ``## Several trajectories in one map (bench-multi-trajectory)`` section of
``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from pathlib import Path

from bench_cli import load_average, run_surveyor
from results_file import write_section

from surveyor.eval.ate import ate_in_one_frame
from surveyor.eval.relation_metric import relation_errors
from surveyor.io.relations_file import read_relations
from surveyor.io.tum import read_tum

SECTION = "## Several trajectories in one map (bench-multi-trajectory)"
OUT = Path(__file__).resolve().parent / "out" / "multi_trajectory"
SPLITS = (1, 2, 3)
ERROR_MUST, WALL_MUST = 1.2, 1.3  # ratios to the unsplit run
ATE_MUST = 0.05  # m, each simulated robot
SIM_SECONDS = 120.0


def split_table(data: Path) -> list[str]:
    log, rel = (
        data / "slam2d" / "intel.sort.bag",
        read_relations(data / "slam2d" / "intel.relations"),
    )
    rows = [
        "| split | relation error (m) | ratio | wall (s) | wall ratio | "
        "parts linked (after s, searches) |",
        "|---:|---:|---:|---:|---:|---|",
    ]
    base_err = base_wall = 0.0
    misses: list[str] = []
    for n in SPLITS:
        out = OUT / f"intel-split{n}"
        _, wall = run_surveyor("map", str(log), "-o", str(out), "--quiet", "--split", str(n))
        report = json.loads((out / "report.json").read_text())
        err = float(relation_errors(read_tum(out / "scan_poses.tum"), rel).trans.mean())
        if n == 1:
            base_err, base_wall = err, wall
        links = report["trajectories"][1:]
        linked = ", ".join(
            f"{t['trajectory']}: {t['linked_after_s']:.1f} s, {t['searches']}"
            if t["linked"]
            else f"{t['trajectory']}: NOT linked"
            for t in links
        )
        ratio, wall_ratio = err / base_err, wall / base_wall
        if n > 1 and ratio > ERROR_MUST:
            misses.append(f"split {n} error ratio {ratio:.2f} > {ERROR_MUST}")
        if n > 1 and wall_ratio > WALL_MUST:
            misses.append(f"split {n} wall ratio {wall_ratio:.2f} > {WALL_MUST}")
        if any(not t["linked"] for t in links):
            misses.append(f"split {n}: a part not linked")
        rows.append(
            f"| {n} | {err:.4f} | {ratio:.2f} | {wall:.0f} | {wall_ratio:.2f} | {linked or '-'} |"
        )
    return rows + ["", _verdict(misses)]


def base_error(data: Path) -> float:
    """The unsplit run's relation error (split_table ran it)."""
    rel = read_relations(data / "slam2d" / "intel.relations")
    return float(
        relation_errors(read_tum(OUT / "intel-split1" / "scan_poses.tum"), rel).trans.mean()
    )


def resume_row(data: Path, base_err: float) -> list[str]:
    """intel stopped at half its scans (as Ctrl-C would) and resumed with ``--resume``."""
    from surveyor.pipelines.map_job import map_log

    log, rel = (
        data / "slam2d" / "intel.sort.bag",
        read_relations(data / "slam2d" / "intel.relations"),
    )
    half = len(read_tum(OUT / "intel-split1" / "scan_poses.tum")) // 2
    seen = {"scans": 0}

    def progress(done: int, total: int, sec: float) -> None:
        seen["scans"] = done

    def stop() -> bool:  # true once half the scans were matched
        return seen["scans"] >= half

    stopped, resumed = OUT / "intel-stopped", OUT / "intel-resumed"
    map_log(log, stopped, progress=progress, stop=stop)
    _, wall = run_surveyor("map", str(log), "--resume", str(stopped), "-o", str(resumed), "--quiet")
    err = float(relation_errors(read_tum(resumed / "scan_poses.tum"), rel).trans.mean())
    ratio = err / base_err
    verdict = "met" if ratio <= 1.1 else "missed"
    return [
        f"Stopped after {half} scans and resumed (`--resume`): relation error {err:.4f} m, "
        f"{ratio:.2f}× the uninterrupted run (must ≤ 1.1: {verdict}); the resumed run took "
        f"{wall:.0f} s.",
    ]


def robots_table() -> list[str]:
    sim = OUT / "robots"
    run_surveyor(
        "sim",
        "office",
        "-o",
        str(sim),
        "--robots",
        "2",
        "--seed",
        "3",
        "--duration",
        f"{SIM_SECONDS:g}",
    )
    logs = [sim / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    out = OUT / "robots-map"
    _, wall = run_surveyor("map", *map(str, logs), "-o", str(out), "--quiet")
    report = json.loads((out / "report.json").read_text())
    pairs = [
        (read_tum(out / f"trajectory_{k}.tum"), read_tum(logs[k].parent / "ground_truth.tum"))
        for k in (0, 1)
    ]
    rows = ["| robot | ATE mean (m) | ATE max (m) | must |", "|---:|---:|---:|---|"]
    misses = []
    for k, err in enumerate(ate_in_one_frame(pairs)):
        s = err.summary()
        rows.append(f"| {k} | {s['ate_mean_m']:.4f} | {s['ate_max_m']:.4f} | ≤ {ATE_MUST} |")
        if s["ate_mean_m"] > ATE_MUST:
            misses.append(f"robot {k} ATE {s['ate_mean_m']:.3f} m > {ATE_MUST}")
    link = report["trajectories"][1]
    rows += [
        "",
        f"Robot 1 starts half way round the route; linked {link['linked_after_s']:.1f} s after its "
        f"start ({link['searches']} searches); both logs mapped in {wall:.0f} s.",
        "",
        _verdict(misses),
    ]
    return rows


def _verdict(misses: list[str]) -> str:
    return "Every target met." if not misses else "Missed: " + "; ".join(misses) + "."


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    args = ap.parse_args()
    if not (args.data / "slam2d" / "intel.sort.bag").exists():
        sys.exit(f"no intel.sort.bag under {args.data / 'slam2d'}")
    load0 = load_average()
    body = [
        "Command: `make bench-multi-trajectory` (`.venv/bin/python "
        "benchmarks/bench_multi_trajectory.py --data ../shared/data`).  ",
        f"Date: {dt.date.today()}; Python {sys.version.split()[0]}, 2 cores, one run at a time "
        f"(1-min load average {load0} at the start).",
        "",
        "**Seed 000 Table 5 on intel** (`slam2d/intel.sort.bag`, `surveyor map --split N`): mean "
        "relation translation error at the scanner over all of intel's relations (those across "
        f"the cuts included), ratio to the unsplit run (must ≤ {ERROR_MUST}), wall time ratio "
        f"(must ≤ {WALL_MUST}); each later part: seconds of log after its start until agreeing "
        "matches linked it, and the wide searches made until then.",
        "",
        *split_table(args.data),
        "",
        *resume_row(args.data, base_error(args.data)),
        "",
        f"**Two simulated robots** (`surveyor sim office --robots 2 --duration {SIM_SECONDS:g}`, "
        "mapped as `surveyor map robot_0/sim.mcap robot_1/sim.mcap`): ATE of each robot's "
        "trajectory_K.tum against its ground truth under one SE(2) alignment for both.",
        "",
        *robots_table(),
    ]
    write_section(SECTION, "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
