"""Reading throughput: RosbagReader and inspect_log on the real logs.

    .venv/bin/python benchmarks/bench_info.py --data ../shared/data [--repeat 3]

For each log: the raw ``rosbags`` record iteration (decompression + index, no decoding) as a
floor, a full ``RosbagReader.messages()`` pass (decode + convert to core messages), and
``inspect_log``. Best of ``--repeat`` runs (the machine is shared; the best run is the least
disturbed). Prints a table and replaces the ``## Reading throughput (bench-info)`` section of
``benchmarks/RESULTS.md``, leaving the other sections alone.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from results_file import RESULTS, write_section
from rosbags.highlevel import AnyReader

from surveyor.io.log_info import inspect_log
from surveyor.io.rosbag import RosbagReader

LOGS = [
    "slam2d/intel.sort.bag",
    "slam2d/aces.sort.bag",
    "slam2d/fr079.sort.bag",
    "fusion/husky_imu_odom_gps.bag",
    "fusion/jackal_imu_odom.bag",
    "laser/hokuyo_scans.bag",
    "trajectories/nav2_turtlebot.mcap",
]
SECTION = "## Reading throughput (bench-info)"


def best_of(n: int, fn: Callable[[], int]) -> tuple[float, int]:
    best = float("inf")
    out = 0
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def raw_pass(path: Path) -> int:
    with AnyReader([path]) as r:
        return sum(1 for _ in r.messages())


def reader_pass(path: Path) -> int:
    with RosbagReader(path) as r:
        for _ in r.messages():
            pass
        if r.report.total_skipped:
            print(f"  note: {r.report.summary()}", file=sys.stderr)
        return r.report.total_read


def info_pass(path: Path) -> int:
    return inspect_log(path).messages_read


def bench_index_free(path: Path, repeat: int) -> tuple[str, int, float, float] | None:
    """The same log with its index pointer zeroed (an unfinished recording): the scan path."""
    if not path.exists():
        return None
    data = bytearray(path.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at : at + 8] = bytes(8)
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / path.name
        p.write_bytes(bytes(data))
        t_read, n = best_of(repeat, lambda: reader_pass(p))
        t_info, _ = best_of(repeat, lambda: info_pass(p))
    name = f"{path.name}, index removed (scan)"
    print(f"{name:36s} {n:8d} {'':5s} {'':6s} {t_read:7.2f} {n / t_read:8.0f} {t_info:7.2f}")
    return name, n, t_read, t_info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True, help="the shared data folder")
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (best is kept)")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()

    rows = []
    header = (
        f"{'log':36s} {'records':>8s} {'MB':>5s} {'raw s':>6s} {'read s':>7s} "
        f"{'rec/s':>8s} {'info s':>7s} {'rec/s':>8s}"
    )
    print(header)
    for name in LOGS:
        path = args.data / name
        if not path.exists():
            print(f"{name:36s} missing, skipped")
            continue
        mb = path.stat().st_size / 1e6
        t_raw, _ = best_of(args.repeat, lambda p=path: raw_pass(p))
        t_read, n = best_of(args.repeat, lambda p=path: reader_pass(p))
        t_info, n_info = best_of(args.repeat, lambda p=path: info_pass(p))
        assert n == n_info, (n, n_info)
        rows.append((name, n, mb, t_raw, t_read, t_info))
        print(
            f"{name:36s} {n:8d} {mb:5.1f} {t_raw:6.2f} {t_read:7.2f} {n / t_read:8.0f} "
            f"{t_info:7.2f} {n / t_info:8.0f}"
        )
    if not rows:
        sys.exit("no logs found under " + str(args.data))
    scan_row = bench_index_free(args.data / LOGS[0], args.repeat)
    tot_n = sum(r[1] for r in rows)
    tot_read = sum(r[4] for r in rows)
    tot_info = sum(r[5] for r in rows)
    print(
        f"{'all':36s} {tot_n:8d} {'':5s} {'':6s} {tot_read:7.2f} {tot_n / tot_read:8.0f} "
        f"{tot_info:7.2f} {tot_n / tot_info:8.0f}"
    )
    if args.no_write:
        return

    lines = [
        f"Command: `.venv/bin/python benchmarks/bench_info.py --data {args.data} "
        f"--repeat {args.repeat}`  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"rosbags {importlib.metadata.version('rosbags')}, numpy "
        f"{importlib.metadata.version('numpy')}, {os.cpu_count()} cores "
        f"({platform.machine()}, shared with other jobs); best of {args.repeat} runs.",
        "",
        "*raw*: rosbags record iteration only (decompression + index, no decoding), the floor. "
        "*read*: `RosbagReader.messages()` over every supported topic (decode + convert to core "
        "messages). *info*: `inspect_log` (read + all stamp/frame/range checks). Records are "
        "log messages (a TFMessage counts once).",
        "",
        "| log | records | MB | raw s | read s | read records/s | info s | info records/s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, n, mb, t_raw, t_read, t_info in rows:
        lines.append(
            f"| {name} | {n} | {mb:.1f} | {t_raw:.2f} | {t_read:.2f} | {n / t_read:,.0f} | "
            f"{t_info:.2f} | {n / t_info:,.0f} |"
        )
    lines.append(
        f"| **all** | {tot_n} | | | {tot_read:.2f} | {tot_n / tot_read:,.0f} | "
        f"{tot_info:.2f} | {tot_n / tot_info:,.0f} |"
    )
    if scan_row is not None:
        name, n, t_read, t_info = scan_row
        lines += [
            "",
            "Index-free path (`io/rosbag1_scan.py`, used for unfinished or truncated ROS 1 bags): "
            "the same log with its index pointer zeroed; includes the extra listing pass.",
            "",
            "| log | records | read s | read records/s | info s | info records/s |",
            "|---|---:|---:|---:|---:|---:|",
            f"| {name} | {n} | {t_read:.2f} | {n / t_read:,.0f} | {t_info:.2f} | "
            f"{n / t_info:,.0f} |",
        ]
    write_section(SECTION, "\n".join(lines))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
