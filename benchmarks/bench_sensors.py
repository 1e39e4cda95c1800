"""Sensor adaptability: virtual IMU cost, dispatch throughput, clock-sync time and accuracy.

    .venv/bin/python benchmarks/bench_sensors.py --data ../shared/data [--repeat 3]

Measures (best of ``--repeat`` runs; the machine is shared):

* virtual IMU: cost per generated message, bare (``virtual_imu_message``) and inside the
  stream filter (``VirtualImu`` filling a log without IMU at 100 Hz); seed 000 reports 0.15 ms;
* ordered dispatch: messages per second through ``OrderedDispatcher`` (IMU 100 Hz, odometry
  50 Hz, scans 10 Hz, 1 % of the scans 0.2 s late) and through the whole ``SensorPipeline``;
* clock sync: time of the prescan pass (reading) and of ``estimate_clock_offsets`` alone, and
  the error against the known truth, on seed 000's case (intel.sort.bag's first 300 s with an
  IMU 207,314,117 s ahead, as in ``tests/sensor_logs.py``), on simulated offsets (office world,
  100 s) and on a real IMU + odometry log (husky, no truth: the estimate is reported);
* ``surveyor preprocess`` end to end on the seed 000 log and on the full intel.sort.bag.

Prints a table and replaces the ``## Sensor adaptability (bench-sensors)`` section of
``benchmarks/RESULTS.md``, leaving the other sections alone.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from results_file import RESULTS, write_section

from surveyor.core.messages import Imu, LaserScan, Message, Odometry
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.pipelines.log_source import prescan_log
from surveyor.sensors.clock_sync import ClockSyncOptions, estimate_clock_offsets
from surveyor.sensors.ordered_dispatch import OrderedDispatcher
from surveyor.sensors.sensor_pipeline import SensorOptions, SensorPipeline
from surveyor.sensors.virtual_imu import VirtualImu, VirtualImuOptions, virtual_imu_message
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the seed 000 test log is built by the tests' helper
from tests.sensor_logs import write_intel_imu_log  # noqa: E402

SECTION = "## Sensor adaptability (bench-sensors)"
Q = np.array([0.0, 0.0, 0.0, 1.0])


def best_of(n: int, fn: Callable[[], object]) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# --- virtual IMU -------------------------------------------------------------------------------


def bench_virtual(repeat: int) -> dict[str, float]:
    n = 100_000
    t_bare, _ = best_of(
        repeat, lambda: [virtual_imu_message(i * 0.01, "imu_link") for i in range(n)]
    )
    scans = [
        ("/scan", LaserScan(0.1 * i, "laser", 0.0, 0.1, np.ones(8, np.float32)))
        for i in range(10_000)
    ]

    def stream() -> int:
        v = VirtualImu(VirtualImuOptions(rate=100.0))
        for topic, msg in scans:
            v.process(topic, msg)
        v.flush()
        return v.generated

    t_stream, generated = best_of(repeat, stream)
    assert isinstance(generated, int)
    # what the filter costs for the scans it only passes through (almost no grid instants)
    v_pass = VirtualImu(VirtualImuOptions(rate=1e-3))
    t_pass, _ = best_of(repeat, lambda: [v_pass.process(t, m) for t, m in scans])
    return {
        "bare_ms": 1e3 * t_bare / n,
        "stream_ms": 1e3 * t_stream / generated,
        "stream_net_ms": 1e3 * max(t_stream - t_pass, 0.0) / generated,
        "generated": generated,
    }


# --- dispatch ----------------------------------------------------------------------------------


def _stream(seconds: float) -> list[tuple[str, Message, float]]:
    rng = np.random.default_rng(0)
    ev: list[tuple[float, str, Message]] = []
    for t in np.arange(0.0, seconds, 0.01):
        ev.append((t, "/imu", Imu(t, "imu", np.zeros(3), np.array([0.0, 0.0, 9.8]))))
    for t in np.arange(0.0, seconds, 0.02):
        ev.append((t, "/odom", Odometry(t, "odom", "base_link", np.zeros(3), Q.copy())))
    for t in np.arange(0.0, seconds, 0.1):
        late = 0.2 if rng.random() < 0.01 else 0.0
        ev.append((t + late, "/scan", LaserScan(t, "laser", 0.0, 0.1, np.ones(8, np.float32))))
    ev.sort(key=lambda e: e[0])
    for _, _, m in ev:  # away from 0: a zero stamp means "unset" to the field repair
        m.stamp += 1000.0
    return [(topic, m, recv + 1000.0) for recv, topic, m in ev]


def bench_dispatch(repeat: int) -> dict[str, float]:
    msgs = _stream(1800.0)  # 30 min: 288k messages

    def dispatch() -> int:
        d = OrderedDispatcher()
        n = 0
        for topic, m, _ in msgs:
            n += len(d.push(topic, m))
        return n + len(d.flush())

    t_d, n = best_of(repeat, dispatch)
    opt = SensorOptions()
    opt.virtual_imu.enabled = "off"

    def pipeline() -> int:
        return sum(1 for _ in SensorPipeline(opt).run(msgs, {"/imu": 0.0}))

    t_p, n_p = best_of(repeat, pipeline)
    assert n == n_p == len(msgs), (n, n_p, len(msgs))
    return {"messages": len(msgs), "dispatch_per_s": n / t_d, "pipeline_per_s": n_p / t_p}


# --- clock sync --------------------------------------------------------------------------------


def _sync_case(path: Path, repeat: int) -> tuple[float, float, dict]:
    def scan():
        with open_log(path) as r:
            return prescan_log(r, SensorOptions())

    t_scan, pre = best_of(repeat, scan)
    t_est, _ = best_of(repeat, lambda: estimate_clock_offsets(pre.samples, ClockSyncOptions()))
    return t_scan, t_est, pre.offsets


def bench_sync(data: Path, tmp: Path, repeat: int) -> list[dict]:
    rows = []
    bag = data / "slam2d" / "intel.sort.bag"
    if bag.exists():
        for receive in ("stamps", "latency"):
            log = write_intel_imu_log(bag, tmp / f"intel_{receive}.mcap", receive=receive)
            t_scan, t_est, off = _sync_case(log.path, repeat)
            rows.append(
                {
                    "case": f"seed 000: intel 300 s, IMU 207,314,117 s ahead, log times {receive}",
                    "topic": "/imu",
                    "method": off["/imu"].method,
                    "error_ms": 1e3 * (off["/imu"].seconds - log.true_imu_offset),
                    "bound": "< 10 ms (one IMU period)",
                    "scan_s": t_scan,
                    "est_s": t_est,
                    "path": log.path,
                }
            )
    offsets = {"lidar": 0.02, "odometry": -0.15, "wheels": 0.05, "imu": 0.3137}
    cfg = SimConfig(duration=100.0)
    for k, v in offsets.items():
        setattr(cfg.clock.offsets, k, v)
    sim_path = tmp / "sim.mcap"
    with Ros2McapWriter(sim_path) as w:
        simulate(get_world("office"), cfg, seed=4, sink=w)
    t_scan, t_est, off = _sync_case(sim_path, repeat)
    truth = {
        "/imu": offsets["lidar"] - offsets["imu"],
        "/odom": offsets["lidar"] - offsets["odometry"],
        "/wheel_ticks": offsets["lidar"] - offsets["wheels"],
    }
    worst = max(truth, key=lambda t: abs(off[t].seconds - truth[t]))
    for topic in truth:
        rows.append(
            {
                "case": "simulator clock offsets (office, 100 s, seed 4)",
                "topic": topic,
                "method": off[topic].method,
                "error_ms": 1e3 * (off[topic].seconds - truth[topic]),
                "bound": "< 5 ms",
                "scan_s": t_scan,
                "est_s": t_est,
                "path": sim_path if topic == worst else None,
            }
        )
    husky = data / "fusion" / "husky_imu_odom_gps.bag"
    if husky.exists():
        t_scan, t_est, off = _sync_case(husky, repeat)
        o = off["/imu/data"]
        rows.append(
            {
                "case": f"husky_imu_odom_gps.bag (real, no truth): estimate "
                f"{o.seconds * 1e3:+.1f} ms, confidence {o.confidence:.2f}",
                "topic": "/imu/data",
                "method": o.method,
                "error_ms": None,
                "bound": "-",
                "scan_s": t_scan,
                "est_s": t_est,
                "path": None,
            }
        )
    return rows


# --- preprocess end to end ---------------------------------------------------------------------


def bench_preprocess(path: Path, tmp: Path, extra: list[str], repeat: int) -> tuple[float, float]:
    exe = str(Path(sys.executable).with_name("surveyor"))
    out = tmp / f"pp_{path.stem}.mcap"

    def run() -> None:
        subprocess.run(
            [exe, "preprocess", str(path), "-o", str(out), "--quiet", *extra],
            check=True,
            stdout=subprocess.DEVNULL,
        )

    wall, _ = best_of(repeat, run)
    with open_log(out) as r:  # the repaired log: its log times are the synchronized stamps
        span = r.end_time - r.start_time  # type: ignore[attr-defined]
    return wall, span


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True, help="the shared data folder")
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (best is kept)")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()

    v = bench_virtual(args.repeat)
    print(
        f"virtual IMU: {v['bare_ms'] * 1e3:.1f} us/message bare, {v['stream_ms'] * 1e3:.1f} us "
        f"in the stream filter ({v['generated']} generated)"
    )
    d = bench_dispatch(args.repeat)
    print(
        f"dispatch: {d['dispatch_per_s']:,.0f} msg/s, whole pipeline {d['pipeline_per_s']:,.0f} "
        f"msg/s ({d['messages']} messages)"
    )
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        rows = bench_sync(args.data, tmp, args.repeat)
        for r in rows:
            err = "-" if r["error_ms"] is None else f"{r['error_ms']:+.2f} ms"
            print(
                f"sync {r['case']}: {r['topic']} {r['method']} {err}; prescan {r['scan_s']:.2f} s, "
                f"estimate {r['est_s'] * 1e3:.0f} ms"
            )
        pp = []
        seed_log = next((r["path"] for r in rows if r["path"] and "stamps" in r["case"]), None)
        if seed_log is not None:
            wall, span = bench_preprocess(seed_log, tmp, [], args.repeat)
            pp.append(
                (
                    "seed 000 log (intel 300 s + IMU 207,314,117 s ahead, read topic by topic)",
                    wall,
                    span,
                )
            )
        intel = args.data / "slam2d" / "intel.sort.bag"
        if intel.exists():
            wall, span = bench_preprocess(intel, tmp, ["--virtual-imu", "off"], args.repeat)
            pp.append(("intel.sort.bag, full (67,462 records), `--virtual-imu off`", wall, span))
            wall_v, _ = bench_preprocess(intel, tmp, [], args.repeat)
            pp.append(
                ("intel.sort.bag, full, virtual IMU auto (adds 100 Hz virtual IMU)", wall_v, span)
            )
        for name, wall, span in pp:
            print(f"preprocess {name}: {wall:.1f} s wall, {span / wall:.0f}x real time")
    if args.no_write:
        return

    lines = [
        f"Command: `.venv/bin/python benchmarks/bench_sensors.py --data {args.data} "
        f"--repeat {args.repeat}`  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"{os.cpu_count()} cores ({platform.machine()}, shared with other jobs); best of "
        f"{args.repeat} runs. Datasets: `slam2d/intel.sort.bag` (first 300 s, IMU synthesized "
        "from its odometry yaw rate with noise by `tests/sensor_logs.py`), the simulator "
        "(`office` world), `fusion/husky_imu_odom_gps.bag`; dispatch on a synthetic stream.",
        "",
        "| measurement | value | target |",
        "|---|---:|---|",
        f"| virtual IMU message, bare (`virtual_imu_message`) | {v['bare_ms'] * 1e3:.1f} µs | "
        "≤ 150 µs (seed 000: 0.15 ms) |",
        f"| virtual IMU message in the stream filter (no-IMU log, 100 Hz, "
        f"{v['generated']:,} generated; all filter time / messages generated) | "
        f"{v['stream_ms'] * 1e3:.1f} µs | ≤ 150 µs |",
        f"| same, less the filter's pass-through cost for the scans | "
        f"{v['stream_net_ms'] * 1e3:.1f} µs | |",
        f"| ordered dispatch (`OrderedDispatcher`, {d['messages']:,} messages, 1 % of scans "
        f"0.2 s late) | {d['dispatch_per_s']:,.0f} msg/s | |",
        f"| whole `SensorPipeline` (repair + offset + dispatch) | {d['pipeline_per_s']:,.0f} "
        "msg/s | |",
        "",
        "Clock sync: *prescan* is the reading pass that collects stamps, receive times and yaw "
        "rates; *estimate* is `estimate_clock_offsets` on those arrays (FFT cross-correlation).",
        "",
        "| case | topic | method | error | bound | prescan s | estimate ms |",
        "|---|---|---|---:|---|---:|---:|",
    ]
    for r in rows:
        err = "-" if r["error_ms"] is None else f"{r['error_ms']:+.2f} ms"
        lines.append(
            f"| {r['case']} | {r['topic']} | {r['method']} | {err} | {r['bound']} | "
            f"{r['scan_s']:.2f} | {r['est_s'] * 1e3:.0f} |"
        )
    if pp:
        lines += [
            "",
            "`surveyor preprocess` end to end (process wall time, both passes, writing the MCAP):",
            "",
            "| input | wall s | real-time factor |",
            "|---|---:|---:|",
        ]
        lines += [f"| {name} | {wall:.1f} | {span / wall:.0f}x |" for name, wall, span in pp]
    write_section(SECTION, "\n".join(lines))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
