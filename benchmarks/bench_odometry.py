"""Wheel-odometry integrators (Euler, RK2, exact) against the simulator's ground truth.

    .venv/bin/python benchmarks/bench_odometry.py --data ../shared/data [--no-write]

Simulated runs (lidar and IMU off; ``surveyor.sim.simulate``, seed 7, each world's route once):
a differential drive in ``office`` (``/wheel_ticks`` encoder counts) and an Ackermann car in
``loop`` (``/wheel_state`` speed + steering). Wheel measurements are noise-free, so what is
left is the integrator, encoder quantisation and the sampling of the wheel signals; one more
row per robot uses the simulator's default wheel noise, for scale. Rates: the native 50 Hz,
and coarse 5 Hz and 1 Hz. Ticks are cumulative, so the coarse diff-drive streams are the 50 Hz
stream decimated; an Ackermann speed is the mean over its own interval, so the coarse Ackermann
streams are simulated with ``odometry.rate`` at the coarse rate (the same true motion).

Errors are of the odometry anchored at the true start pose: final position and heading error
(no alignment), ATE RMSE (``surveyor.eval.ate``, SE(2)-aligned and unaligned) and the largest
heading error. Also: the BreezySLAM rover's real encoder log integrated, and the IMU yaw of the
Jackal bag. Replaces the ``## Odometry integrators (bench-odometry)`` section of
``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from results_file import RESULTS, write_section

from surveyor.core import se2
from surveyor.core.messages import Imu, Odometry, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.eval.alignment import Alignment
from surveyor.eval.ate import ate
from surveyor.io.log_reader import open_log
from surveyor.odometry.imu_mechanization import imu_arrays, yaw_from_imu
from surveyor.odometry.planar_integration import INTEGRATORS
from surveyor.odometry.wheel_odometry import WheelOdometer, integrate_wheel_states
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world

SECTION = "## Odometry integrators (bench-odometry)"
SEED = 7
NATIVE = 50.0
COARSE = (5.0, 1.0)
NOISE_FREE = {
    "wheel_scale_error": [0.0, 0.0],
    "wheel_bias": [0.0, 0.0],
    "wheel_noise": 0.0,
    "speed_scale_error": 0.0,
    "speed_noise": 0.0,
    "steering_bias": 0.0,
    "steering_noise": 0.0,
}


class WheelSink:
    def __init__(self) -> None:
        self.states: list[WheelState] = []

    def write(self, topic: str, message: object, log_time: float | None = None) -> None:
        if isinstance(message, WheelState):
            self.states.append(message)


def run_sim(kind: str, world: str, rate: float, noisy: bool) -> tuple[SimResult, list[WheelState]]:
    odometry: dict[str, object] = {"rate": rate}
    if not noisy:
        odometry |= NOISE_FREE
    cfg = SimConfig.model_validate(
        {
            "robot": {"kind": kind},
            "lidar": {"enabled": False},
            "imu": {"enabled": False},
            "odometry": odometry,
        }
    )
    sink = WheelSink()
    return simulate(get_world(world), cfg, seed=SEED, sink=sink), sink.states


@dataclass
class Row:
    robot: str
    world: str
    rate: float
    wheels: str
    method: str
    samples: int
    final_m: float
    ate_se2_m: float
    ate_none_m: float
    final_deg: float
    max_deg: float


def score(res: SimResult, states: list[WheelState], method: str) -> tuple[float, ...]:
    stamps, poses = integrate_wheel_states(
        states, WheelParams.for_sim(res.config.robot, res.config.odometry), method
    )  # type: ignore[arg-type]
    est = se2.compose(res.motion.pose[0], poses)
    truth = res.motion.pose_at(stamps - res.config.clock.start_time)
    final = float(np.linalg.norm(est[-1, :2] - truth[-1, :2]))
    head = np.degrees(np.abs(se2.wrap_angle(est[:, 2] - truth[:, 2])))
    e, r = Trajectory.from_se2(stamps, est), Trajectory.from_se2(stamps, truth)
    a_se2 = ate(e, r, Alignment.SE2, max_diff=1e-6).summary()["ate_rmse_m"]
    a_none = ate(e, r, Alignment.NONE, max_diff=1e-6).summary()["ate_rmse_m"]
    return final, float(a_se2), float(a_none), float(head[-1]), float(head.max())


def bench_sim() -> tuple[list[Row], dict[str, float]]:
    rows: list[Row] = []
    info: dict[str, float] = {}
    for kind, world in (("diff_drive", "office"), ("ackermann", "loop")):
        base, native = run_sim(kind, world, NATIVE, noisy=False)
        info[f"{kind}_duration"] = base.duration
        info[f"{kind}_length"] = base.path_length
        streams: list[tuple[float, str, SimResult, list[WheelState]]] = [
            (NATIVE, "noise-free", base, native)
        ]
        for rate in COARSE:
            if kind == "diff_drive":
                streams.append((rate, "noise-free", base, native[:: int(NATIVE / rate)]))
            else:
                res, states = run_sim(kind, world, rate, noisy=False)
                assert np.allclose(res.motion.pose, base.motion.pose)  # same truth
                streams.append((rate, "noise-free", res, states))
        noisy, noisy_states = run_sim(kind, world, NATIVE, noisy=True)
        streams.append((NATIVE, "default noise", noisy, noisy_states))
        for rate, wheels, res, states in streams:
            for m in INTEGRATORS:
                rows.append(Row(kind, world, rate, wheels, m, len(states), *score(res, states, m)))
        # throughput of the batch integration and of the streaming odometer
        p = WheelParams.for_sim(base.config.robot, base.config.odometry)
        t0 = time.perf_counter()
        integrate_wheel_states(native, p)
        info[f"{kind}_batch_us"] = (time.perf_counter() - t0) / len(native) * 1e6
        odo = WheelOdometer(p)
        t0 = time.perf_counter()
        for s in native:
            odo.update(s)
        info[f"{kind}_stream_us"] = (time.perf_counter() - t0) / len(native) * 1e6
        info[f"{kind}_samples"] = len(native)
    return rows, info


def bench_rover(data: Path) -> list[str]:
    path = data / "laser" / "rover_exp1.dat"
    if not path.exists():
        return [f"`{path}` missing: rover not measured."]
    with open_log(path) as reader:
        states = [m for _, m in reader.messages(["/wheels"])]
    p = WheelParams.rover()
    lines = [
        f"Real encoder log: `laser/rover_exp1.dat` (BreezySLAM rover, {len(states)} tick "
        f"readings over {states[-1].stamp - states[0].stamp:.1f} s, ~10 Hz; "
        f"`WheelParams.rover()`: r {p.wheel_radius} m, half track {p.half_track} m, "
        f"{p.ticks_per_rev} ticks/rev). No ground truth: path length, end pose, total turning.",
        "",
        "| method | path length (m) | end x (m) | end y (m) | end yaw (°) | total turning (°) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for m in INTEGRATORS:
        stamps, poses = integrate_wheel_states(states, p, m)  # type: ignore[arg-type]
        length = Trajectory.from_se2(stamps, poses).path_length()
        turn = np.degrees(np.abs(np.diff(np.unwrap(poses[:, 2]))).sum())
        x, y, th = poses[-1]
        lines.append(
            f"| {m} | {length:.2f} | {x:.3f} | {y:.3f} | {np.degrees(th):.2f} | {turn:.0f} |"
        )
    return lines


def bench_jackal_yaw(data: Path) -> list[str]:
    path = data / "fusion" / "jackal_imu_odom.bag"
    if not path.exists():
        return [f"`{path}` missing: IMU yaw not measured."]
    imu: list[Imu] = []
    odom: list[Odometry] = []
    with open_log(path) as reader:
        for _, msg in reader.messages():
            if isinstance(msg, Imu):
                imu.append(msg)
            elif isinstance(msg, Odometry):
                odom.append(msg)
    t, g, a, q = imu_arrays(imu)
    yaw_from_imu(t[:10], g[:10], a[:10])  # load the numba kernel before timing
    t0 = time.perf_counter()
    yaw_gyro = yaw_from_imu(t, g, a)
    t_gyro = time.perf_counter() - t0
    yaw_own = yaw_from_imu(t, g, a, q)

    def rel(y: np.ndarray) -> np.ndarray:
        u = np.unwrap(y)
        return u - u[0]

    d = rel(yaw_gyro) - rel(yaw_own)
    ot = np.array([m.stamp for m in odom])
    odo_yaw = rel(np.array([m.pose2d[2] for m in odom]))
    w_odom = np.array([m.angular_velocity[2] for m in odom])
    slope, offset = np.polyfit(np.interp(ot, t, g[:, 2]), w_odom, 1)
    return [
        f"IMU yaw on `fusion/jackal_imu_odom.bag` ({len(imu)} IMU samples, "
        f"{t[-1] - t[0]:.1f} s): `yaw_from_imu` from the gyro alone (tilt-corrected quaternion "
        f"integration, no bias correction) vs. the IMU's own orientation: largest difference "
        f"of the yaw change {np.degrees(np.abs(d).max()):.2f}°, at the end "
        f"{np.degrees(d[-1]):.2f}°, over a total yaw change of {np.degrees(rel(yaw_own)[-1]):.0f}°"
        f" ({t_gyro * 1e3:.0f} ms for the whole record, numba kernel loaded). The bag's wheel "
        f"odometry (skid-steered Jackal) turns {np.degrees(odo_yaw[-1]):.0f}° over the same "
        f"{ot[-1] - ot[0]:.1f} s: a least-squares fit of its yaw rate against the gyro's z rate "
        f"gives slope {slope:.2f} and offset {offset:+.2f} rad/s, so its yaw is far off and "
        "only the sign and timing of its turns agree with the IMU.",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True, help="the shared data folder")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()

    rows, info = bench_sim()
    print(
        f"{'robot':10s} {'rate':>5s} {'wheels':14s} {'method':6s} {'final m':>8s} "
        f"{'ATE se2':>8s} {'ATE none':>8s} {'final °':>8s} {'max °':>7s}"
    )
    for r in rows:
        print(
            f"{r.robot:10s} {r.rate:5.0f} {r.wheels:14s} {r.method:6s} {r.final_m:8.4f} "
            f"{r.ate_se2_m:8.4f} {r.ate_none_m:8.4f} {r.final_deg:8.3f} {r.max_deg:7.3f}"
        )
    rover = bench_rover(args.data)
    jackal = bench_jackal_yaw(args.data)
    print("\n".join(rover))
    print("\n".join(jackal))
    if args.no_write:
        return

    lines = [
        "Command: `make bench-odometry` (= `.venv/bin/python benchmarks/bench_odometry.py "
        f"--data {args.data}`)  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"numpy {np.__version__}; single run (deterministic: seed {SEED}).",
        "",
        "Dataset: `surveyor.sim.simulate`, seed 7, each world's route once, lidar and IMU off. "
        f"Differential drive in `office` ({info['diff_drive_duration']:.1f} s, "
        f"{info['diff_drive_length']:.1f} m, `/wheel_ticks`, 2048 ticks/rev); Ackermann in "
        f"`loop` ({info['ackermann_duration']:.1f} s, {info['ackermann_length']:.1f} m, "
        "`/wheel_state` speed + steering). *noise-free*: `odometry.wheel_*`/`speed_*`/"
        "`steering_*` errors set to 0; *default noise*: the simulator's default wheel errors. "
        "Coarse diff-drive rates decimate the 50 Hz ticks; coarse Ackermann rates re-simulate "
        "with `odometry.rate` at that rate (same true motion), since a speed sample is the mean "
        "over its own interval. Defaults: speed held from the interval's end sample, steering "
        "the mean of its two end samples. Errors are of the odometry anchored at the true "
        "start pose; ATE is `surveyor.eval.ate` RMSE, SE(2)-aligned and unaligned; heading "
        "errors in degrees.",
        "",
        "| robot | rate (Hz) | wheels | integrator | samples | final pos. err (m) | "
        "ATE SE2 (m) | ATE unaligned (m) | final heading err (°) | max heading err (°) |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.robot} | {r.rate:.0f} | {r.wheels} | {r.method} | {r.samples} | "
            f"{r.final_m:.4f} | {r.ate_se2_m:.4f} | {r.ate_none_m:.4f} | {r.final_deg:.3f} | "
            f"{r.max_deg:.3f} |"
        )
    lines += [
        "",
        "Throughput (same run, one pass, 2 shared cores): `integrate_wheel_states` "
        f"{info['diff_drive_batch_us']:.1f} µs/message (ticks, {info['diff_drive_samples']:.0f} "
        f"messages) and {info['ackermann_batch_us']:.1f} µs/message (speed + steering); "
        f"streaming `WheelOdometer.update` {info['diff_drive_stream_us']:.0f} / "
        f"{info['ackermann_stream_us']:.0f} µs/message.",
        "",
        *rover,
        "",
        *jackal,
    ]
    write_section(SECTION, "\n".join(lines))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    sys.exit(main())
