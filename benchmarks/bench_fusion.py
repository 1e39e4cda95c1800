"""Odometry fusion: wheel-only vs IMU-aided vs EKF/UKF, against GPS (real) and truth (sim).

    .venv/bin/python benchmarks/bench_fusion.py --data ../shared/data [--sim-seconds 300]

Real logs (``fusion/``): the Husky log's trajectories compared with its own GPS track (ENU about
the first fix, SE(2)-aligned, seed 002 §3.3 / Table 4.1 figures: mean, max, std of the
horizontal error). The fused figure that counts is the odom filter's, which never sees the GPS;
the global filter that fuses GPS is listed separately and is no independent check. The Jackal
log has no GPS: counts and speed only. Simulated runs (``surveyor.sim``, loop world, lidar off):
heading and position error against exact ground truth, differential drive (/odom) and
Ackermann (raw /wheel_state through the WheelOdometer). Writes the
``## Odometry fusion vs GPS (bench-fusion)`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from results_file import RESULTS, write_section

from surveyor.core import se2
from surveyor.core.config import load_config
from surveyor.core.messages import Message
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_comparison import compare_estimates
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_run import FusionResult, fuse_messages
from surveyor.odometry.fusion_topics import FusionTopics
from surveyor.pipelines.odometry_job import fuse_log
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world

SECTION = "## Odometry fusion vs GPS (bench-fusion)"
HUSKY = "fusion/husky_imu_odom_gps.bag"
JACKAL = "fusion/jackal_imu_odom.bag"


def _cfg(*overrides: str) -> FusionConfig:
    return load_config(FusionConfig, None, list(overrides))


def _timed_fuse(path: Path, *overrides: str) -> tuple[FusionResult, float]:
    t0 = time.perf_counter()
    r = fuse_log(path, _cfg(*overrides))
    return r, time.perf_counter() - t0


def husky_rows(path: Path) -> list[dict[str, Any]]:
    rows = []
    for kind in ("ekf", "ukf"):
        r, wall = _timed_fuse(path, f"filter.kind={kind}", "fuse.gps=true")
        assert r.gps is not None and r.fused_global is not None
        est: dict[str, Trajectory] = {"wheel": r.wheel}
        if r.imu_aided is not None:
            est["imu_aided"] = r.imu_aided
        est[f"fused {kind.upper()} (wheel + IMU, no GPS)"] = r.fused
        est[f"fused {kind.upper()} + GPS (global filter) *"] = r.fused_global
        glob = f"fused {kind.upper()} + GPS (global filter) *"
        comp = compare_estimates(est, r.gps, in_enu=frozenset({glob}))
        rej = r.report()["gate_rejections"]
        for name, c in comp.items():
            if kind == "ukf" and name in ("wheel", "imu_aided"):
                continue  # the same for both filters
            s = c.summary()
            gate = ""
            if name.startswith("fused"):
                which = "global" if name == glob else "odom"
                n = rej.get(which, {})
                gate = ", ".join(f"{k} {v}" for k, v in n.items() if v) or "none"
            rows.append(
                dict(
                    estimate=name,
                    mean=s["mean_m"],
                    max=s["max_m"],
                    std=s["std_m"],
                    fixes=s["fixes"],
                    gate=gate,
                    wall=wall if name.startswith("fused") else None,
                    rtf=r.info["log_seconds"] / wall,
                )
            )
    return rows


class _Sink:
    def __init__(self) -> None:
        self.messages: list[tuple[str, Message]] = []

    def write(self, topic: str, message: object, log_time: float | None = None) -> None:
        if not isinstance(message, list):
            self.messages.append((topic, message))  # type: ignore[arg-type]


def _truth(sim: SimResult, stamps: np.ndarray) -> np.ndarray:
    start = sim.motion.pose[0]
    return se2.compose(se2.inverse(start), sim.motion.pose_at(stamps - sim.config.clock.start_time))


def sim_rows(kind: str, seconds: float, seed: int) -> list[dict[str, Any]]:
    scfg = load_config(
        SimConfig, None, ["lidar.enabled=false", f"robot.kind={kind}", f"duration={seconds}"]
    )
    sink = _Sink()
    sim = simulate(get_world("loop"), scfg, seed=seed, sink=sink)
    if kind == "diff_drive":
        topics = FusionTopics("/odom", "Odometry", "/imu", None, None)
    else:
        topics = FusionTopics("/wheel_state", "WheelState", "/imu", None, None)
    rows = []
    for fk in ("ekf", "ukf"):
        t0 = time.perf_counter()
        r = fuse_messages(sink.messages, topics, _cfg(f"filter.kind={fk}"))
        wall = time.perf_counter() - t0
        named: dict[str, Trajectory] = {f"fused {fk.upper()}": r.fused}
        bias = {f"fused {fk.upper()}": r.info["rest_gyro_bias"]["rad_s"]}
        if fk == "ekf":
            named = {"wheel": r.wheel, "imu_aided": r.imu_aided, **named}  # type: ignore[dict-item]
            bias["imu_aided"] = r.info["imu_aided_gyro_bias"]["rad_s"][2]  # the up axis is z
        for name, traj in named.items():
            gt = _truth(sim, traj.stamps)
            est = traj.se2()
            he = se2.wrap_angle(est[:, 2] - gt[:, 2])
            pe = np.linalg.norm(est[:, :2] - gt[:, :2], axis=1)
            rows.append(
                dict(
                    run=f"{kind}, {sim.duration:.0f} s, {sim.path_length:.0f} m",
                    estimate=name,
                    heading_rms=float(np.degrees(np.sqrt(np.mean(he * he)))),
                    heading_final=float(np.degrees(he[-1])),
                    pos_max=float(pe.max()),
                    pos_final=float(pe[-1]),
                    bias=bias.get(name),
                    wall=wall if name.startswith("fused") else None,
                    rtf=sim.duration / wall,
                )
            )
    return rows


def _husky_lines(husky: Path) -> list[str]:
    """The Husky section: every estimate against the log's GPS."""
    rows = husky_rows(husky)
    lines = [
        f"**{HUSKY}** (Clearpath Husky, 395 s, ~395 m outdoors): error vs. its own GPS "
        "(`/fix`, 989 fixes, ENU about the first fix, SE(2)-aligned per estimate; "
        "seed 002 Table 4.1 statistics). *wheel*: the robot's `/odom` poses; *imu_aided*: "
        "wheel speed along the IMU yaw (`yaw_from_imu`, gyro bias = mean over the samples "
        "where the wheels stood still, else over quiet IMU windows, taken over the whole "
        "log, so not causal); *fused*: the odom-frame filter, wheel speed + IMU yaw rate "
        "(gyro bias: a causal running estimate at rest and on quiet straight stretches), "
        "**no GPS**.  ",
        "\\* the global (map → odom) filter fuses this same GPS: its error is not an "
        "independent check and is compared unaligned (it lives in ENU).",
        "",
        "| estimate | mean (m) | max (m) | std (m) | fixes | gate rejections | wall (s) |"
        " real-time factor |",
        "|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        wall = f"{r['wall']:.2f}" if r["wall"] is not None else ""
        rtf = f"{r['rtf']:.0f}x" if r["wall"] is not None else ""
        lines.append(
            f"| {r['estimate']} | {r['mean']:.3f} | {r['max']:.3f} | {r['std']:.3f} | "
            f"{r['fixes']} | {r['gate']} | {wall} | {rtf} |"
        )
        print(
            f"husky {r['estimate']:44s} mean {r['mean']:.3f} max {r['max']:.3f} "
            f"std {r['std']:.3f} gate [{r['gate']}]"
        )
    lines.append("")
    return lines


def _jackal_lines(jackal: Path) -> list[str]:
    """The Jackal line: counts, gate rejections, rest gyro bias, wall time."""
    r, wall = _timed_fuse(jackal)
    rep = r.report()
    read = ", ".join(f"{t} {n}" for t, n in rep["messages_read"].items())
    rest = rep["rest_gyro_bias"]
    gate = ", ".join(f"{k} {v}" for k, v in rep["gate_rejections"]["odom"].items())
    lines = [
        f"**{JACKAL}** (no GPS): read {read}; skipped {sum(r.skipped.values())}; gate "
        f"rejections {gate}; gyro bias at rest "
        f"{rest['rad_s']:.4f} rad/s from {rest['rest_samples']} samples; "
        f"{wall:.2f} s wall ({rep['log_seconds'] / wall:.0f}x real time).",
        "",
    ]
    print(f"jackal: {read}; {wall:.2f} s")
    return lines


def _sim_lines(seconds: float, seed: int) -> list[str]:
    """The simulated runs against exact ground truth."""
    sim = sim_rows("diff_drive", seconds, seed)
    sim += sim_rows("ackermann", seconds, seed)
    lines = [
        f"**Simulated** (`surveyor.sim`, loop world, seed {seed}, lidar off; default "
        "noise: diff-drive wheels 0.2 % left scale + 0.0005 m/s right bias + 0.01 m/s noise, "
        "Ackermann 1 % speed scale + 0.002 rad steering bias; gyro bias 0.001 rad/s + "
        "0.002 rad/s noise at 100 Hz). Error against exact ground truth in the odom frame. "
        "Differential drive reads `/odom`; Ackermann integrates raw `/wheel_state` "
        "(speed + steering) with the WheelOdometer. The robot never stops, so the gyro bias "
        "comes from quiet straight stretches only: *imu_aided*'s whole-log estimate "
        "(non-causal) lands closer to the true 0.001 rad/s than the filters' causal one, "
        "which also takes in the gentle path corrections the wheels cannot resolve.",
        "",
        "| run | estimate | heading RMS (°) | final heading (°) | max pos. (m) | final pos. (m) "
        "| gyro bias used (rad/s) | wall (s) | real-time factor |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in sim:
        wall = f"{r['wall']:.2f}" if r["wall"] is not None else ""
        rtf = f"{r['rtf']:.0f}x" if r["wall"] is not None else ""
        bias = f"{r['bias']:.5f}" if r["bias"] is not None else ""
        lines.append(
            f"| {r['run']} | {r['estimate']} | {r['heading_rms']:.2f} | "
            f"{r['heading_final']:.2f} | {r['pos_max']:.3f} | {r['pos_final']:.3f} | "
            f"{bias} | {wall} | {rtf} |"
        )
        print(
            f"sim {r['run']:32s} {r['estimate']:10s} heading rms {r['heading_rms']:.2f}° "
            f"final {r['heading_final']:.2f}° pos max {r['pos_max']:.3f} m"
        )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True, help="the shared data folder")
    ap.add_argument("--sim-seconds", type=float, default=300.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()

    lines = [
        f"Command: `make bench-fusion` (= `.venv/bin/python benchmarks/bench_fusion.py --data "
        f"{args.data}`); default `FusionConfig` unless stated.  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"{os.cpu_count()} cores ({platform.machine()}, shared with other jobs). Wall time is "
        "the whole `fuse_log` pass (reading + both filters + the IMU-aided track), one run.",
        "",
    ]
    husky = args.data / HUSKY
    if husky.exists():
        lines += _husky_lines(husky)
    else:
        print(f"{husky} missing, skipped")
    jackal = args.data / JACKAL
    if jackal.exists():
        lines += _jackal_lines(jackal)
    lines += _sim_lines(args.sim_seconds, args.seed)
    if args.no_write:
        return
    if not husky.exists() and not jackal.exists():
        sys.exit("no fusion logs found under " + str(args.data))
    write_section(SECTION, "\n".join(lines))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
