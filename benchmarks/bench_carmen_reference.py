"""How far the CARMEN corrected poses, the robustness suite's truth, are from the best map we make.

The corrected logs (``../shared/data/carmen/``) hold the scans of three of the Freiburg benchmark
bags (``../shared/data/slam2d/``), one in about seventeen, on a clock offset by a constant: the
bag scan whose ranges equal the log's first scan gives it. At those scans this compares, SE(2)
aligned, ATE mean in m:

- the corrected poses with the full-rate bag map's scan poses (``surveyor map`` of the bag, the
  run scored on the benchmark's relations): how far the truth is from a map that is right to a
  few centimetres over every relation;
- the suite's perfect-odometry SLAM run with the same bag map, and with the corrected poses (the
  suite's figure).

It also checks every corrected pose's heading against its neighbours: each scan is scored on a
hits-only grid of the scans 2 to 30 places before and after it, put at their corrected poses, at
its own corrected pose and turned about it by up to ±60°. A scan that scores at least
``TURNED_GAIN`` times better turned by more than ``TURNED_MIN_DEG`` has a corrected heading its
own neighbours contradict. The scans are the log's own FLASER ranges.

Needs the robustness suite's outputs (``make bench-robustness``); writes the
``## CARMEN corrected poses against the bag maps (bench-carmen-reference)`` section.
"""

from __future__ import annotations

import argparse
import datetime as dt
import gzip
import sys
from pathlib import Path

import numpy as np
from results_file import write_section
from rosbags.highlevel import AnyReader
from scipy import ndimage

from surveyor.core import se2
from surveyor.core.trajectory import Trajectory
from surveyor.eval.ate import ate_in_order
from surveyor.eval.choices import Alignment
from surveyor.io.carmen_variant import read_flaser_poses
from surveyor.io.tum import read_tum

SECTION = "## CARMEN corrected poses against the bag maps (bench-carmen-reference)"
OUT = Path(__file__).resolve().parent / "out" / "robustness"
# suite name: (CARMEN file stem, bag stem or None)
LOGS = {
    "intel": ("intel", "intel"),
    "aces": ("aces", "aces"),
    "fr079": ("freiburg-079", "fr079"),
    "csail": ("csail", None),
}
NEIGHBOURS = 30  # scans each side that make the grid a scan is checked on
CELL = 0.05  # m
TURNS_DEG = np.arange(-60.0, 60.5, 0.5)
TURNED_MIN_DEG = 3.0
TURNED_GAIN = 1.3
MAX_RANGE = 40.0  # m; longer ranges are CARMEN's no-return values


def clock_offset(carmen: Path, bag: Path) -> float:
    """Bag stamp minus log stamp of the log's first scan (found by its ranges)."""
    with gzip.open(carmen, "rt") as f:
        first = next(line.split() for line in f if line.startswith("FLASER"))
    n = int(first[1])
    ranges, stamp = np.array(first[2 : 2 + n], float), float(first[-1])
    with AnyReader([bag]) as r:
        cons = [c for c in r.connections if c.msgtype == "sensor_msgs/msg/LaserScan"]
        for c, _t, raw in r.messages(connections=cons):
            m = r.deserialize(raw, c.msgtype)
            got = np.asarray(m.ranges, float)
            if len(got) >= n and np.abs(got[:n] - ranges).max() < 1e-3:
                return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - stamp
    raise SystemExit(f"{bag}: no scan equals the first scan of {carmen}")


def ate_mean(poses: np.ndarray, ref: np.ndarray) -> float:
    """ATE mean (m) of ``poses`` against ``ref``, paired in order (the logs' stamps can be
    coarse), SE(2) aligned."""
    order = np.arange(len(poses), dtype=np.float64)
    s = ate_in_order(Trajectory.from_se2(order, poses), ref, Alignment.SE2).summary()
    return float(s["ate_mean_m"])


def bag_poses_at(bag_run: Path, stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bag map's scan poses at ``stamps`` and the mask of those it has."""
    x, ok = read_tum(bag_run / "scan_poses.tum").sorted().at(stamps, max_gap=0.5)
    return np.c_[x[:, 0, 3], x[:, 1, 3], np.arctan2(x[:, 1, 0], x[:, 0, 0])], ok


def flaser_scans(log: Path) -> list[np.ndarray]:
    """Every FLASER scan's returns (N, 2) in the laser frame, in file order: n ranges over
    180° from -90° (the CARMEN reader's convention without a fov PARAM)."""
    scans = []
    with gzip.open(log, "rt") as f:
        for line in f:
            if not line.startswith("FLASER"):
                continue
            tok = line.split()
            n = int(tok[1])
            r = np.array(tok[2 : 2 + n], float)
            a = np.linspace(-np.pi / 2, np.pi / 2, n)
            ok = (r > 0.05) & (r < MAX_RANGE)
            scans.append(np.c_[r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])])
    return scans


def contradicted_headings(
    poses: np.ndarray, scans: list[np.ndarray]
) -> list[tuple[int, float, float, float]]:
    """(scan, turn °, score at the corrected pose, score turned) of the scans whose corrected
    heading their neighbours contradict (see the module)."""
    out = []
    for k, scan in enumerate(scans):
        near = range(max(0, k - NEIGHBOURS), min(len(scans), k + NEIGHBOURS + 1))
        world = [se2.transform_points(poses[j], scans[j]) for j in near if abs(j - k) > 1]
        pts = np.vstack(world)
        lo = pts.min(axis=0) - 1.0
        shape = ((pts.max(axis=0) + 1.0 - lo) / CELL).astype(int) + 1
        grid = np.zeros((shape[1], shape[0]))
        ij = ((pts - lo) / CELL).astype(int)
        grid[ij[:, 1], ij[:, 0]] = 1.0
        grid = ndimage.gaussian_filter(grid, 1.5)
        grid /= grid.max()
        turned = se2.compose(
            np.broadcast_to(poses[k], (len(TURNS_DEG), 3)),
            np.c_[np.zeros((len(TURNS_DEG), 2)), np.radians(TURNS_DEG)],
        )
        scores = []
        for pose in turned:
            q = ((se2.transform_points(pose, scan) - lo) / CELL).astype(int)
            ok = (q >= 0).all(axis=1) & (q[:, 0] < shape[0]) & (q[:, 1] < shape[1])
            scores.append(float(grid[q[ok, 1], q[ok, 0]].mean()) if ok.any() else 0.0)
        here, best = scores[len(TURNS_DEG) // 2], int(np.argmax(scores))
        turn = float(TURNS_DEG[best])
        if abs(turn) > TURNED_MIN_DEG and scores[best] >= TURNED_GAIN * here:
            out.append((k, turn, here, scores[best]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    args = ap.parse_args()
    rows = [
        "| log | scans | clock offset (s) | in the bag map | corrected vs bag map | "
        "perfect SLAM vs bag map | perfect SLAM vs corrected | headings contradicted | "
        "median turn (°) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    lines = []
    for name, (stem, bag) in LOGS.items():
        log = args.data / "carmen" / f"{stem}-corrected.log.gz"
        perfect = OUT / "perfect" / name
        if not log.exists() or not (perfect / "scan_poses.tum").exists():
            print(f"{name}: skipped, needs {log} and {perfect} (make bench-robustness)")
            continue
        stamps, truth = read_flaser_poses(log)
        stamps = np.asarray(stamps, float)
        slam = read_tum(perfect / "scan_poses.tum").se2()
        vs_corrected = ate_mean(slam, truth)
        cells = ["–", "–", "–", "–"]
        if bag is not None and (OUT / "full" / name / "scan_poses.tum").exists():
            off = clock_offset(log, args.data / "slam2d" / f"{bag}.sort.bag")
            ref, ok = bag_poses_at(OUT / "full" / name, stamps + off)
            cells = [
                f"{off:.4f}",
                str(np.count_nonzero(ok)),
                f"{ate_mean(truth[ok], ref[ok]):.3f}",
                f"{ate_mean(slam[ok], ref[ok]):.3f}",
            ]
        bad = contradicted_headings(truth, flaser_scans(log))
        med = f"{np.median([abs(b[1]) for b in bad]):.1f}" if bad else "–"
        rows.append(
            f"| {name} | {len(truth)} | {' | '.join(cells)} | {vs_corrected:.3f} | "
            f"{len(bad)} | {med} |"
        )
        worst = sorted(bad, key=lambda b: b[2] - b[3])[:5]
        if worst:
            lines.append(
                f"- {name}: "
                + "; ".join(f"scan {k} {t:+.1f}° ({a:.2f} → {b:.2f})" for k, t, a, b in worst)
            )
        print(rows[-1], flush=True)
    body = [
        "Command: `make bench-carmen-reference` (`.venv/bin/python "
        "benchmarks/bench_carmen_reference.py --data ../shared/data`), on the outputs of "
        "`make bench-robustness` (its full-rate bag runs and perfect-odometry CARMEN runs).  ",
        f"Date: {dt.date.today().isoformat()}; Python {sys.version.split()[0]}.",
        "",
        "ATE mean (m), SE(2) aligned, at the log's scans. The bag map is `surveyor map` of the "
        "full-rate bag (its relation error at the scanner is in the section Robustness "
        "suite); it and the corrected poses are paired by the clock offset, found "
        "from the ranges of the log's first scan, and compared at the scans the bag map has "
        "(in the bag map). Headings contradicted: scans that score "
        f"≥ {TURNED_GAIN}× better turned by more than {TURNED_MIN_DEG:g}° about their corrected "
        f"pose, on a grid of the scans 2–{NEIGHBOURS} places either side at their corrected "
        "poses.",
        "",
        *rows,
        "",
        *(["Worst contradicted headings (score at the corrected pose → turned):", ""] + lines),
    ]
    write_section(SECTION, "\n".join(body))


if __name__ == "__main__":
    main()
