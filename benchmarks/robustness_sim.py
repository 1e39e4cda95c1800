"""The robustness suite's simulated part: ``surveyor sim`` runs with known ground truth, made
harder than the sensor SLAM was tuned on (a 360° scanner at 1°, 30 m range, wheel odometry),
mapped by ``surveyor map`` with the single default configuration.

Each case changes one thing: a 270° or a 240° scanner (a blind sector behind the robot), a low
beam count (90 beams over 360°) or a SICK-like 180° at 1°, a short maximum range in the open
loop world (most rays return nothing), and laser-only mapping (no odometry). Truth: the
simulator's ``ground_truth.tum`` (base_link in the map frame at every scan, true time), scored
as ATE of the run's ``trajectory.tum`` (base_link), SE(2)-aligned, stamps associated.
"""

from __future__ import annotations

import datetime as dt
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from bench_cli import run_surveyor

from surveyor.eval.ate import ate
from surveyor.eval.choices import Alignment
from surveyor.io.tum import read_tum

SECTION = "## Robustness suite, simulated cases (bench-robustness)"
SEEDS = (1, 2)
MUST = 0.05  # m ATE mean, the goal for the suite


@dataclass(frozen=True)
class SimCase:
    """One simulated case: ``surveyor sim WORLD --set SIM_SETS``, then ``surveyor map
    MAP_ARGS``; ``what`` says what it changes, ``why`` what it tests."""

    name: str
    world: str
    sim_sets: tuple[str, ...]
    map_args: tuple[str, ...]
    what: str
    why: str


def _fov(degrees: float) -> str:
    return f"lidar.fov={math.radians(degrees)!r}"


CASES: tuple[SimCase, ...] = (
    SimCase(
        "office-270",
        "office",
        (_fov(270), "lidar.beams=541"),
        (),
        "270°, 541 beams (0.5°)",
        "a 90° blind sector behind the robot: after a turn back, scans share less wall",
    ),
    SimCase(
        "office-240",
        "office",
        (_fov(240), "lidar.beams=683"),
        (),
        "240°, 683 beams (0.35°, URG-04LX-like)",
        "a 120° blind sector: doorways are crossed with the wall behind unseen",
    ),
    SimCase(
        "office-90-beams",
        "office",
        ("lidar.beams=90",),
        (),
        "360°, 90 beams (4°)",
        "a low beam count: few points per wall, furniture a beam or two wide",
    ),
    SimCase(
        "office-sick-180",
        "office",
        (_fov(180), "lidar.beams=181"),
        (),
        "180°, 181 beams (1°, SICK LMS-like)",
        "a front-only scanner: half the circle blind, the classic indoor SICK",
    ),
    SimCase(
        "loop-8m",
        "loop",
        ("lidar.max_range=8.0",),
        (),
        "360°, 360 beams, max range 8 m",
        "the yard's outer wall is 9.5 m off the route, the block 7.5 m: 90 % of the rays "
        "return nothing (14 % at the default 30 m; seed 1), matching leans on the block's "
        "near side and a few posts",
    ),
    SimCase(
        "office-laser-only",
        "office",
        (),
        ("--no-odometry",),
        "360°, 360 beams, no odometry (IMU kept)",
        "laser-only mapping: every motion guess comes from scan matching",
    ),
)


class MappedRun(Protocol):
    """What the tables read of a ``surveyor map`` run (``bench_robustness.Run``)."""

    name: str
    out: Path
    wall: float
    report: dict[str, object]


def simulate(root: Path, case: SimCase, seed: int) -> Path:
    """``surveyor sim`` of ``case`` with ``seed`` into ``root``; the folder, reused if done."""
    folder = root / f"{case.name}-s{seed}"
    if not (folder / "ground_truth.tum").exists():
        sets = [a for s in case.sim_sets for a in ("--set", s)]
        run_surveyor("sim", case.world, "-o", str(folder), "--seed", str(seed), *sets)
    return folder


def sim_specs(out: Path) -> list[tuple[str, Path, Path, tuple[str, ...]]]:
    """(run name, log, map output, map args) of every case and seed, simulated first."""
    specs: list[tuple[str, Path, Path, tuple[str, ...]]] = []
    for case in CASES:
        for seed in SEEDS:
            log = simulate(out / "sim_cases", case, seed)
            name = f"sim/{case.name}/s{seed}"
            specs.append((name, log, out / "sim" / f"{case.name}-s{seed}", case.map_args))
    return specs


def sim_ate(out: Path, sim: Path) -> dict[str, Any]:
    """ATE summary of ``out``'s base_link trajectory against the simulator's truth, with
    ``worst_at_s``: when (s from the first scan) the largest error is."""
    est, truth = read_tum(out / "trajectory.tum"), read_tum(sim / "ground_truth.tum")
    res = ate(est, truth, Alignment.SE2)
    worst_at = float(res.stamps[int(np.argmax(res.trans))] - res.stamps[0])
    return dict(res.summary()) | {"worst_at_s": worst_at}


def sim_table(runs: dict[str, MappedRun], logs: dict[str, Path]) -> list[str]:
    """The simulated cases' table and verdict; ``logs`` maps a run name to its sim folder."""
    rows = [
        "| world | scanner | seed | profile | ATE mean (m) | ATE RMSE (m) | ATE max (m) | "
        "target (m) | loop closures | wall (s) |",
        "|---|---|---:|---|---:|---:|---:|---|---:|---:|",
    ]
    misses: list[str] = []
    for case in CASES:
        for seed in SEEDS:
            key = f"sim/{case.name}/s{seed}"
            r = runs[key]
            s = sim_ate(r.out, logs[key])
            if s["ate_mean_m"] > MUST:
                misses.append(
                    f"{case.name}/s{seed} {s['ate_mean_m']:.3f} m > {MUST} (max "
                    f"{s['ate_max_m']:.2f} m at {s['worst_at_s']:.1f} s)"
                )
            rows.append(
                f"| {case.world} | {case.what} | {seed} | {r.report.get('profile') or 'none'} | "
                f"{s['ate_mean_m']:.3f} | {s['ate_rmse_m']:.3f} | {s['ate_max_m']:.3f} | "
                f"≤ {MUST} | {r.report.get('loop_closure_constraints')} | {r.wall:.0f} |"
            )
    return rows + ["", *_why()] + ["", _verdict(misses)]


def _why() -> list[str]:
    return [
        f"- {c.name} (`{' '.join(c.sim_sets + c.map_args) or 'defaults'}`): {c.why}." for c in CASES
    ]


def _verdict(misses: list[str]) -> str:
    if not misses:
        return "Every case meets its target."
    return "Missed: " + "; ".join(misses) + "."


def sim_body(
    runs: dict[str, MappedRun], logs: dict[str, Path], workers: int, loads: tuple[str, str]
) -> list[str]:
    """The section's text below its heading; ``loads``: the 1-min load average at the start
    and at the end of the simulated runs."""
    return [
        "Command: `make bench-robustness` (`.venv/bin/python benchmarks/bench_robustness.py "
        "--only sim` for this section alone).  ",
        f"Date: {dt.date.today()}; Python {sys.version.split()[0]}, 2 cores, {workers} runs at "
        f"a time (1-min load average {loads[0]} at the start, {loads[1]} at the end). One "
        "default configuration; the profile column is what `surveyor map` chose from the log. "
        "Every log: `surveyor sim WORLD --seed N --set ...` (differential drive, the world's "
        "route once, wheel odometry and IMU on). ATE of `trajectory.tum` (base_link) against "
        "the simulator's `ground_truth.tum` (base_link at every scan, exact), SE(2)-aligned, "
        "stamps associated.",
        "",
        *sim_table(runs, logs),
    ]
