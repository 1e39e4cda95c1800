"""Localization in the simulated office, against exact ground truth: tracking with unmapped
boxes and people, global localization (10 seeds, 10 start points), kidnapping (10 seeds) and a
car-like robot with the Ackermann motion model.

    .venv/bin/python benchmarks/bench_localize_sim.py [--out DIR] [--fresh] [--no-write]

Every run goes through the CLI (``surveyor sim``, ``surveyor map``, ``surveyor localize``);
runs whose ``report.json`` exists in ``--out`` are reused unless ``--fresh``. The map is
seed 1's SLAM run of the whole route; the truth is put into its frame by fitting seed 1's truth
to its trajectory. Errors are against the nearest true pose (a kidnapping makes the truth
jump). Replaces the ``## Localization in the simulated office (bench-localize-sim)`` section of
``benchmarks/RESULTS.md`` unless ``--no-write``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from results_file import write_section

from surveyor.core import se2
from surveyor.core.se3 import se3_to_se2
from surveyor.io.tum import read_tum
from surveyor.localization.correction_filter import fit_correction

SECTION = "## Localization in the simulated office (bench-localize-sim)"
SURVEYOR = [sys.executable, "-m", "surveyor.cli.main"]
CROWD = ["--obstacles", "6", "--people", "3"]
SEEDS = range(2, 12)
STARTS = range(0, 100, 10)
CONVERGED_M, SETTLE_M, RECOVER_M = 0.2, 10.0, 15.0


def run(args: list[str], out: Path, fresh: bool, product: str = "report.json") -> Path:
    if fresh or not (out / product).exists():
        subprocess.run([*SURVEYOR, *args, "-o", str(out)], check=True, capture_output=True)
    return out


def sim(root: Path, name: str, seed: int, fresh: bool, *extra: str) -> Path:
    args = ["sim", "office", "--seed", str(seed), *extra]
    return run(args, root / name, fresh, "ground_truth.tum")


def world_to_map(slam_run: Path, sim_run: Path) -> np.ndarray:
    slam, truth = read_tum(slam_run / "trajectory.tum"), read_tum(sim_run / "ground_truth.tum")
    m, ok = truth.at(slam.stamps)
    return fit_correction(list(zip(se3_to_se2(m)[ok], slam.se2()[ok], strict=True)))


def start_pose(t_wm: np.ndarray, sim_run: Path, after_s: float = 0.0) -> str:
    truth = read_tum(sim_run / "ground_truth.tum")
    i = int(np.searchsorted(truth.stamps, truth.stamps[0] + after_s))
    return ",".join(f"{v:.5f}" for v in se2.compose(t_wm, truth.se2()[i]))


@dataclass
class Errors:
    stamps: np.ndarray
    d: np.ndarray  # m
    dth: np.ndarray  # deg
    travel: np.ndarray  # m, true distance travelled (jumps removed)

    def ate(self, keep: np.ndarray | None = None) -> float:
        d = self.d if keep is None else self.d[keep]
        return float(np.sqrt(np.mean(d**2)))

    def heading(self, keep: np.ndarray | None = None) -> float:
        a = self.dth if keep is None else self.dth[keep]
        return float(np.sqrt(np.mean(a**2)))


def errors(t_wm: np.ndarray, sim_run: Path, loc: Path) -> Errors:
    est, truth = read_tum(loc / "trajectory.tum"), read_tum(sim_run / "ground_truth.tum")
    i = np.clip(np.searchsorted(truth.stamps, est.stamps), 0, len(truth.stamps) - 1)
    g, e = se2.compose(t_wm, truth.se2()[i]), est.se2()
    step = np.hypot(*np.diff(g[:, :2], axis=0).T)
    step[step > 1.0] = 0.0
    dth = np.degrees(np.abs(np.angle(np.exp(1j * (g[:, 2] - e[:, 2])))))
    travel = np.concatenate([[0.0], np.cumsum(step)])
    return Errors(est.stamps, np.hypot(*(g[:, :2] - e[:, :2]).T), dth, travel)


def report(loc: Path) -> dict:
    return json.loads((loc / "report.json").read_text())


def localize(mp: Path, log: Path, out: Path, fresh: bool, *extra: str) -> Path:
    return run(["localize", str(mp), str(log), "--quiet", *extra], out, fresh)


def tracking(root: Path, mp: Path, t_wm: np.ndarray, fresh: bool) -> list[str]:
    s2 = sim(root, "s2_crowd", 2, fresh, *CROWD)
    pose = f"--initial-pose={start_pose(t_wm, s2)}"
    rows = ["| method | ATE (m) | max (m) | heading RMS (°) | wall (s) | real-time factor |"]
    rows.append("|---|---:|---:|---:|---:|---:|")
    for method in ("frozen", "amcl"):
        loc = localize(mp, s2, root / f"track_{method}", fresh, pose, "--method", method)
        e, r = errors(t_wm, s2, loc), report(loc)
        rows.append(
            f"| {method} | {e.ate():.4f} | {e.d.max():.3f} | {e.heading():.3f} | "
            f"{r['wall_seconds']:.1f} | {r['real_time_factor']:.1f}x |"
        )
    return rows


def global_row(label: str, e: Errors, r: dict) -> tuple[str, bool]:
    settled = e.travel >= SETTLE_M
    ok = bool(settled.any() and e.d[settled].max() < CONVERGED_M)
    if "amcl" in r:
        conv = r["amcl"].get("converged_after_m")
        conv_text = f"{conv:.2f} m" if conv is not None else "—"
    else:
        fixed = r.get("frozen", {}).get("fixed_at")
        conv_text = f"{fixed - e.stamps[0]:.1f} s" if fixed is not None else "—"
    row = (
        f"| {label} | {'yes' if ok else 'no'} | {e.d[settled].max():.3f} | "
        f"{e.ate(settled):.4f} | {e.heading(settled):.3f} | {conv_text} | "
        f"{r['wall_seconds']:.1f} |"
    )
    return row, ok


def global_runs(root: Path, mp: Path, t_wm: np.ndarray, fresh: bool) -> tuple[list[str], str]:
    head = [
        "| run | converged | max error after 10 m (m) | ATE after 10 m (m) | heading RMS (°) "
        "| converged after (AMCL: travel; frozen: time of the fix) | wall (s) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    rows, tally = list(head), {}
    for method in ("amcl", "frozen"):
        n = 0
        for seed in SEEDS:
            s = sim(root, f"g{seed}", seed, fresh, "--set", "duration=40")
            loc = localize(
                mp, s, root / f"global_{method}_{seed}", fresh, "--global", "--method", method
            )
            row, ok = global_row(f"{method}, seed {seed}", errors(t_wm, s, loc), report(loc))
            rows.append(row)
            n += ok
        tally[f"{method}, 10 seeds"] = n
    s2 = sim(root, "s2_crowd", 2, fresh, *CROWD)
    n = 0
    for start in STARTS:
        loc = localize(
            mp, s2, root / f"global_start_{start}", fresh, "--global", "--start", str(start)
        )
        row, ok = global_row(f"amcl, crowd run from {start} s", errors(t_wm, s2, loc), report(loc))
        rows.append(row)
        n += ok
    tally["amcl, 10 start points (boxes and people)"] = n
    summary = "; ".join(f"{k}: {v} of 10" for k, v in tally.items())
    return rows, summary


def kidnap_runs(root: Path, mp: Path, t_wm: np.ndarray, fresh: bool) -> tuple[list[str], str]:
    rows = [
        "| seed | kidnapped at (s) | jump (m) | lost events before | detected after (m) "
        "| recovered after (m) | ATE after recovery (m) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    recovered = 0
    for seed in SEEDS:
        at = 25 + 5 * (seed - 2)
        s = sim(root, f"k{seed}", seed, fresh, *CROWD, "--kidnap-at", str(at))
        loc = localize(
            mp, s, root / f"kidnap_{seed}", fresh, f"--initial-pose={start_pose(t_wm, s)}"
        )
        e, r = errors(t_wm, s, loc), report(loc)
        k = yaml.safe_load((s / "kidnap.yaml").read_text())
        ik = int(np.searchsorted(e.stamps, k["stamp"]))
        events = r["amcl"]["events"]
        before = sum(ev["stamp"] < k["stamp"] for ev in events)
        lost = [ev for ev in events if ev["event"] == "lost" and ev["stamp"] >= k["stamp"]]
        det = "—"
        if lost:
            det = f"{e.travel[np.searchsorted(e.stamps, lost[0]['stamp'])] - e.travel[ik]:.2f}"
        bad = np.nonzero(e.d[ik:] >= CONVERGED_M)[0]
        last_bad = ik + int(bad[-1]) if len(bad) else ik - 1
        rec_m = e.travel[min(last_bad + 1, len(e.d) - 1)] - e.travel[ik]
        back = last_bad + 1 < len(e.d)
        recovered += bool(back and rec_m <= RECOVER_M)
        after = np.arange(len(e.d)) > last_bad
        rows.append(
            f"| {seed} | {at} | {k['jump_m']:.1f} | {before} | {det} | "
            f"{f'{rec_m:.2f}' if back else 'never'} | "
            f"{e.ate(after) if after.any() else float('nan'):.4f} |"
        )
    return rows, f"recovered within {RECOVER_M:.0f} m: {recovered} of 10"


def ackermann_runs(root: Path, fresh: bool) -> list[str]:
    car = ["--set", "robot.kind=ackermann"]
    c1 = sim(root, "car1", 1, fresh, *car)
    c2 = sim(root, "car2", 2, fresh, *car, *CROWD)
    mp = run(["map", str(c1), "--quiet"], root / "car_map", fresh)
    t_wm = world_to_map(mp, c1)
    robot = yaml.safe_load((c2 / "sim_config.yaml").read_text())["robot"]
    pose = f"--initial-pose={start_pose(t_wm, c2)}"
    ack = [
        "--set=robot_model_type=ackermann",
        f"--set=wheelbase={robot['wheelbase']}",
        f"--set=max_steering_angle={robot['max_steering']}",
    ]
    variants = {
        "amcl, differential model": [],
        "amcl, ackermann model": ack,
        "amcl, ackermann model, curvature not clamped": [*ack[:2], "--set=max_steering_angle=1.5"],
        "frozen": ["--method", "frozen"],
    }
    rows = [
        "| method | ATE (m) | max (m) | heading RMS (°) | wall (s) |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, extra in variants.items():
        slug = label.replace(", ", "_").replace(" ", "_")
        loc = localize(mp, c2, root / f"car_{slug}", fresh, pose, *extra)
        e, r = errors(t_wm, c2, loc), report(loc)
        rows.append(
            f"| {label} | {e.ate():.4f} | {e.d.max():.3f} | {e.heading():.3f} | "
            f"{r['wall_seconds']:.1f} |"
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("benchmarks/out/localize_sim"))
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    root, fresh = args.out, args.fresh
    load = os.getloadavg()[0]
    s1 = sim(root, "s1", 1, fresh)
    mp = run(["map", str(s1), "--quiet"], root / "map", fresh)
    t_wm = world_to_map(mp, s1)
    track = tracking(root, mp, t_wm, fresh)
    glob, glob_summary = global_runs(root, mp, t_wm, fresh)
    kid, kid_summary = kidnap_runs(root, mp, t_wm, fresh)
    car = ackermann_runs(root, fresh)
    body = "\n".join(
        [
            "Command: `make bench-localize-sim` (`benchmarks/bench_localize_sim.py`)  ",
            f"Date: {dt.date.today().isoformat()}; 1-min load average {load:.1f} at the start "
            f"(2 cores, shared); wall times move with the load.",
            "",
            "Map: `surveyor sim office --seed 1` mapped by `surveyor map`. Errors against the "
            "simulator's truth put into the map frame through seed 1's SLAM run.",
            "",
            "Tracking: seed 2 with 6 unmapped boxes and 3 people (`--obstacles 6 --people 3`), "
            "from the true start pose (issue: ATE ≤ 0.05 m, heading RMS ≤ 1°):",
            "",
            *track,
            "",
            f"Global localization (`--global`; seeds 2-11 over 40 s, and the crowded seed-2 run "
            f"from 10 start points): converged = every pose after the first 10 m of travel "
            f"within 0.2 m. {glob_summary} (issue: ≥ 9 of 10).",
            "",
            *glob,
            "",
            "Kidnapping (`--kidnap-at T` with boxes and people, AMCL from the true start pose): "
            "detected = the first `lost` event after the jump, recovered = every later pose "
            f"within 0.2 m; distances are true travel since the jump. {kid_summary}.",
            "",
            *kid,
            "",
            "Car-like robot (`--set robot.kind=ackermann`, the world's car route; map of seed 1, "
            "localization of seed 2 with boxes and people; issue: ATE ≤ 0.10 m with the "
            "Ackermann model):",
            "",
            *car,
        ]
    )
    print(body)
    if not args.no_write:
        write_section(SECTION, body)


if __name__ == "__main__":
    main()
