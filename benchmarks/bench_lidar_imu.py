"""LiDAR + IMU without wheel odometry (issue 18): heading RMS and ATE against LiDAR only.

    .venv/bin/python benchmarks/bench_lidar_imu.py [--out DIR] [--no-write]

Simulated office runs (``surveyor sim office --seed 1``, whole route unless said), each mapped
three ways with ``surveyor map --no-odometry``:
- LiDAR only: ``--no-imu`` (no gyro, no leveling; the prediction repeats the last motion);
- LiDAR + IMU: the defaults (the gyro turns the prediction, the IMU levels the scans);
- LiDAR + gyro: ``--set local_slam.use_imu_gravity_alignment=false`` (the gyro only).
Scored by ``surveyor eval ate TRAJ ground_truth.tum --align se2 --json`` (rot_rmse_deg is the
heading RMS). Target: heading RMS lower with the IMU than LiDAR only. Also given: the heading RMS
of local SLAM's own node poses (state.npz, before the pose graph; their mean offset removed),
which is what the gyro and the leveling act on.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
from pathlib import Path

import numpy as np
from bench_cli import load_average as _load
from bench_cli import run_surveyor as _run
from results_file import write_section

SECTION = "## LiDAR + IMU without odometry (bench-lidar-imu)"
FAST = ["--set", "robot.max_yaw_rate=2.5", "--set", "robot.max_yaw_accel=8"]
FAST += ["--set", "lidar.beams=180"]
SCENARIOS = {
    "fast turns (2.5 rad/s), 180 beams": FAST,
    "fast turns, 180 beams, first 30 s (the test's run)": [*FAST, "--duration", "30"],
    "office defaults (1.2 rad/s, 360 beams)": [],
}
VARIANTS = {
    "LiDAR only": ["--no-imu"],
    "LiDAR + IMU": [],
    "LiDAR + gyro (no leveling)": ["--set", "local_slam.use_imu_gravity_alignment=false"],
}


def _scenario(out: Path, k: int, sim_args: list[str]) -> list[dict]:
    sim = out / f"s{k}_sim"
    _run("sim", "office", "-o", str(sim), "--seed", "1", *sim_args)
    rows = []
    for j, (name, extra) in enumerate(VARIANTS.items()):
        target = out / f"s{k}_v{j}"
        _, wall = _run("map", str(sim), "-o", str(target), "--quiet", "--no-odometry", *extra)
        text, _ = _run(
            "eval", "ate", str(target / "trajectory.tum"), str(sim / "ground_truth.tum"),
            "--align", "se2", "--json",
        )  # fmt: skip
        a = json.loads(text)
        rep = json.loads((target / "report.json").read_text())
        local = _local_heading_rms(target / "state.npz", sim / "ground_truth.tum")
        rows.append(
            dict(variant=name, wall=wall, source=rep["prediction"]["source"], local=local, **a)
        )
    return rows


def _local_heading_rms(state: Path, truth: Path) -> float:
    """Heading RMS (°) of local SLAM's node poses against the truth, their mean offset removed."""
    with np.load(state) as z:
        stamps, poses = z["node_stamp"], z["node_local_pose"]
    gt = np.loadtxt(truth)
    qx, qy, qz, qw = gt[:, 4:8].T
    gt_yaw = np.unwrap(np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
    err = np.unwrap(poses[:, 2]) - np.interp(stamps, gt[:, 0], gt_yaw)
    return float(np.degrees(np.sqrt(np.mean((err - err.mean()) ** 2))))


def _table(rows: list[dict]) -> list[str]:
    lines = [
        "| mapping | prediction | heading RMS (°) | heading max (°) | ATE RMSE (m) | ATE max (m) "
        "| local SLAM heading RMS (°) | wall (s) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['source']} | {r['rot_rmse_deg']:.2f} | "
            f"{r['rot_max_deg']:.1f} | {r['ate_rmse_m']:.3f} | {r['ate_max_m']:.2f} | "
            f"{r['local']:.2f} | {r['wall']:.0f} |"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("benchmarks/out/lidar_imu"))
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    load0 = _load()
    args.out.mkdir(parents=True, exist_ok=True)
    body = [
        "Command: `make bench-lidar-imu` (`.venv/bin/python benchmarks/bench_lidar_imu.py`).  ",
        f"Date: {dt.date.today()}; Python {platform.python_version()}, {os.cpu_count()} cores "
        f"(shared: 1-min load average {load0} at the start, LOAD_END at the end).  ",
        "Dataset: `surveyor sim office --seed 1` with the settings named per table, mapped "
        "with `surveyor map --no-odometry` (+ `--no-imu` for LiDAR only, + "
        "`--set local_slam.use_imu_gravity_alignment=false` for the gyro alone); scored by "
        "`surveyor eval ate ... --align se2` against ground_truth.tum; local SLAM heading RMS: "
        "the node poses before the pose graph (state.npz), their mean offset removed.",
        "",
    ]
    verdicts = []
    for k, (title, sim_args) in enumerate(SCENARIOS.items()):
        rows = _scenario(args.out, k, sim_args)
        body += [f"**{title}** (`{' '.join(sim_args) or 'defaults'}`)", "", *_table(rows), ""]
        lidar, imu = rows[0]["rot_rmse_deg"], rows[1]["rot_rmse_deg"]
        gyro = rows[2]["rot_rmse_deg"]
        met = "met" if imu < lidar else "missed"
        verdicts.append(
            f"- {title}: heading RMS {lidar:.2f}° LiDAR only, {imu:.2f}° LiDAR + IMU "
            f"({gyro:.2f}° gyro without leveling): target {met}."
        )
        print("\n".join(_table(rows)), flush=True)
    body += ["Target (heading RMS lower with the IMU than LiDAR only):", *verdicts]
    text = "\n".join(body).replace("LOAD_END", _load())
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
