"""Time the 2D SLAM kernels on real scans: insertion, least squares, correlative, branch and bound.

A submap is built from the first minutes of a SLAM-corrected CARMEN log (fr079: 360 beams at
4.5 scans/s; intel: 180 beams, about one scan per metre) at the logged poses; then the next
scans are matched against it from perturbed poses, with the logged pose as the reference.
Prints CPU times (process time: the machine is shared) and accuracies; writes nothing.

    .venv/bin/python benchmarks/bench_scan_matching.py [--data ../shared/data] [--log fr079]
    .venv/bin/python benchmarks/bench_scan_matching.py --log intel --minutes 12
"""

from __future__ import annotations

import argparse
import gzip
import math
import time
from pathlib import Path

import numpy as np

from surveyor.core import se2
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter, split_returns
from surveyor.mapping.scan_matching import (
    BranchAndBoundMatcher,
    BranchAndBoundOptions,
    LeastSquaresMatcher,
    RealTimeCorrelativeMatcher,
)
from surveyor.mapping.scan_matching.discrete_scans import angular_step

LOGS = {"fr079": "freiburg-079-corrected.log.gz", "intel": "intel-corrected.log.gz"}
MAX_RANGE = 30.0


def read_flaser(path: Path) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(stamp, laser pose, ranges) per FLASER line; 180° spread evenly over the beams."""
    out = []
    with gzip.open(path, "rt") as f:
        for line in f:
            if not line.startswith("FLASER"):
                continue
            tok = line.split()
            n = int(tok[1])
            ranges = np.array(tok[2 : 2 + n], dtype=np.float64)
            pose = np.array(tok[2 + n : 5 + n], dtype=np.float64)
            out.append((float(tok[-1]), pose, ranges))
    return out


def scan_points(ranges: np.ndarray) -> np.ndarray:
    n = len(ranges)
    a = -math.pi / 2 + np.arange(n) * (math.pi / n)
    return np.stack([ranges * np.cos(a), ranges * np.sin(a)], axis=1)


def timed(fn, repeat: int = 1):
    # CPU time of this process: the machine is shared, and every kernel is single-threaded.
    t = time.process_time()
    for _ in range(repeat):
        r = fn()
    return r, (time.process_time() - t) / repeat


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--data", type=Path, default=Path(__file__).parents[1] / ".." / "shared" / "data"
    )
    ap.add_argument("--log", choices=sorted(LOGS), default="fr079")
    ap.add_argument("--minutes", type=float, default=2.0, help="log time put into the submap")
    ap.add_argument("--matched", type=int, default=45, help="scans after it to match")
    args = ap.parse_args()
    scans = read_flaser(args.data / "carmen" / LOGS[args.log])
    t0 = scans[0][0]
    span = 60.0 * args.minutes
    build = [s for s in scans if s[0] - t0 <= span]
    test = [s for s in scans if s[0] - t0 > span][: args.matched]
    print(f"{args.log}: {len(build)} scans of {span:.0f} s build the submap; {len(test)} matched")

    inserter = RangeDataInserter()
    grid = ProbabilityGrid.centered(0.05, build[0][1][:2])
    # Warm-up (numba compile or cache load) outside the timings.
    warm = ProbabilityGrid.centered(0.05, build[0][1][:2])
    inserter.insert(warm, scan_points(build[0][2])[:10], build[0][1][:2])
    t_ins = 0.0
    for _, pose, ranges in build:
        pts = se2.transform_points(pose, scan_points(ranges))
        hits, misses = split_returns(pts, pose[:2], 0.1, MAX_RANGE, 5.0)
        t = time.process_time()
        inserter.insert(grid, hits, pose[:2], misses)
        t_ins += time.process_time() - t
    ny, nx = grid.shape
    print(f"insertion: {1e3 * t_ins / len(build):.3f} ms/scan, grid {nx} x {ny} cells")

    ls = LeastSquaresMatcher()
    rt = RealTimeCorrelativeMatcher()
    items = []
    for _, pose, ranges in test:
        pts = scan_points(ranges)
        r = np.hypot(pts[:, 0], pts[:, 1])
        items.append((pose, np.ascontiguousarray(pts[(r > 0.1) & (r < MAX_RANGE)])))
    npts = np.mean([len(p) for _, p in items])
    far = np.median([np.hypot(p[:, 0], p[:, 1]).max() for _, p in items])
    n_ang = 2 * math.ceil(math.radians(30) / angular_step(0.05, far)) + 1
    print(
        f"matched scans: {npts:.0f} points each (raw, no voxel filter), median farthest point"
        f" {far:.1f} m -> {n_ang} angles in a 30 deg window"
    )

    def run(name, fn, perturb, repeat=1):
        rng = np.random.default_rng(7)  # same perturbations for every matcher
        fn(items[0][0], items[0][1], items[0][0])  # warm-up
        errs, times = [], []
        for pose, pts in items:
            d = rng.uniform(-1, 1, 3) * perturb
            start = se2.compose(pose, d)
            res, dt = timed(lambda p=pose, q=pts, s=start: fn(p, q, s), repeat)
            times.append(dt)
            if res is None:
                errs.append((np.inf, np.inf))
                continue
            e = se2.between(pose, res)
            errs.append((math.hypot(e[0], e[1]), abs(math.degrees(e[2]))))
        e = np.array(errs)
        ok = np.isfinite(e[:, 0])
        if not ok.any():
            print(f"{name}: {1e3 * np.mean(times):.3f} ms/scan, found 0/{len(e)}")
            return
        print(
            f"{name}: {1e3 * np.mean(times):.3f} ms/scan (median {1e3 * np.median(times):.3f}),"
            f" found {ok.sum()}/{len(e)}, median error {100 * np.median(e[ok, 0]):.2f} cm /"
            f" {np.median(e[ok, 1]):.3f} deg, max {100 * e[ok, 0].max():.2f} cm /"
            f" {e[ok, 1].max():.3f} deg"
        )

    run(
        "least squares (start 5 cm / 1 deg off, prior = start)",
        lambda pose, pts, start: ls.match(grid, pts, start).pose,
        np.array([0.05, 0.05, math.radians(1)]),
        repeat=5,
    )
    run(
        "least squares (start 5 cm / 1 deg off, prior = truth)",
        lambda pose, pts, start: ls.match(grid, pts, start, prior_pose=pose).pose,
        np.array([0.05, 0.05, math.radians(1)]),
        repeat=5,
    )
    run(
        "real-time correlative 0.1 m / 20 deg (start 8 cm / 10 deg off)",
        lambda pose, pts, start: rt.match(grid, pts, start).pose,
        np.array([0.08, 0.08, math.radians(10)]),
    )
    run(
        "real-time correlative + least squares",
        lambda pose, pts, start: ls.match(grid, pts, rt.match(grid, pts, start).pose).pose,
        np.array([0.08, 0.08, math.radians(10)]),
    )

    BranchAndBoundMatcher(warm)  # warm-up
    bb, dt = timed(lambda: BranchAndBoundMatcher(grid))
    lv = bb.grids.levels
    print(f"precomputation grids: {1e3 * dt:.1f} ms, {lv.shape[0]} levels of {lv.shape[2]} x")
    print(f"  {lv.shape[1]} cells, {lv.nbytes / 1e6:.1f} MB")
    cartographer_tree = BranchAndBoundMatcher(grid, BranchAndBoundOptions(angle_block_lag=None))
    quantile_95 = BranchAndBoundMatcher(
        grid, BranchAndBoundOptions(angular_step_range_quantile=0.95)
    )
    for label, matcher, every in [
        ("", bb, 1),
        (", every 3rd point", bb, 3),
        (", angular step from the 95th range percentile", quantile_95, 1),
        (", Cartographer's tree (angle_block_lag=None)", cartographer_tree, 1),
        (", Cartographer's tree, every 3rd point", cartographer_tree, 3),
    ]:
        nodes: list[int] = []

        def bb_local(pose, pts, start, matcher=matcher, every=every, nodes=nodes):
            r = matcher.match(pts[::every], start)
            if r is not None:
                nodes.append(r.nodes)
            return None if r is None else r.pose

        run(
            f"branch and bound local 7 m / 30 deg (start 2 m / 25 deg off{label})",
            bb_local,
            np.array([2.0, 2.0, math.radians(25)]),
        )
        print(f"  median nodes scored: {np.median(nodes):.0f}")
    sub = items[:: max(1, len(items) // 5)]
    times, errs = [], []
    for pose, pts in sub:
        r, dt = timed(lambda pts=pts: bb.match_full_submap(pts))
        times.append(dt)
        if r is not None:
            e = se2.between(pose, r.pose)
            errs.append(f"{100 * math.hypot(e[0], e[1]):.1f} cm/{abs(math.degrees(e[2])):.2f} deg")
        else:
            errs.append("none")
    print(
        f"branch and bound global (whole submap, 360 deg): {1e3 * np.mean(times):.0f} ms/scan"
        f" over {len(sub)} scans; errors {', '.join(errs)}"
    )


if __name__ == "__main__":
    main()
