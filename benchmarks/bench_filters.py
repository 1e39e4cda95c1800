"""Point filters, multi-LiDAR merging and the laserscan virtualizer: what each costs.

    .venv/bin/python benchmarks/bench_filters.py --data ../shared/data [--quick] [--no-write]

1. Cost of each filter per 10k points, on 10k synthetic points and on a KITTI sweep.
2. The ellipse/range ratio (issue #4 item 5: ellipse <= 1.1x range) on the same points, 10k /
   100k / 1M points, for three layouts. Range and ellipse alternate sample by sample, so both see
   the same machine load; each sample times a batch of calls (the timer's own cost stays out of
   the ratio). Reported: the ratio of the medians and the median of the paired ratios, for the
   public functions (what a caller pays, Python call included), for the numba kernels alone,
   and for "mask + compaction" (``points[mask]``, what a filter chain pays).
3. Merging (two virtual lidars made from the KITTI sweep) and the virtualizer on the sweep.

Wall-clock medians (``perf_counter``): the calls are microseconds long, below the useful
resolution of process time; medians are robust to the other jobs on this shared machine.
Prints everything and replaces the ``## Point filters (bench-filters)`` section of
``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import math
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from results_file import RESULTS, write_section

from surveyor.core import se3
from surveyor.core.messages import LaserScan, PointCloud, TransformStamped
from surveyor.core.transform_tree import TransformTree
from surveyor.sensors import point_filters as pf
from surveyor.sensors.cloud_to_scan import VirtualScanOptions, cloud_to_scan
from surveyor.sensors.filter_chain import FilterChain, FilterChainOptions
from surveyor.sensors.scan_merge import merge_to_cloud, merge_to_scan

SECTION = "## Point filters (bench-filters)"
KITTI = "3d/kitti/000000.bin"
# Seed 000 Fig. 15: range filter radius 10; ellipse centre (5, 0), 60° clockwise, axes 7 and 5.
RANGE = {"min_range": 10.0, "max_range": math.inf}
ELLIPSE = {"a": 7.0, "b": 5.0, "center": (5.0, 0.0), "angle": -math.pi / 3}
FOOTPRINT = np.array(
    [[-0.5, -0.3], [0.3, -0.35], [0.6, -0.2], [0.7, 0.0], [0.6, 0.2], [0.3, 0.35], [-0.5, 0.3]]
)


def batch_seconds(fn: Callable[[], object], calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def calls_per_sample(n: int) -> int:
    # ~0.1-1 ms per sample: long against the timer, short against scheduler slices.
    return max(1, 200_000 // max(n, 1))


def median_time(fn: Callable[[], object], n: int, samples: int) -> float:
    fn()  # compile / warm caches
    k = calls_per_sample(n)
    return float(np.median([batch_seconds(fn, k) for _ in range(samples)]))


def paired(a: Callable[[], object], b: Callable[[], object], n: int, samples: int):
    """Medians of a and b, the median of the per-sample b/a ratios (alternating a, b), and the
    ratio of the best samples (the least disturbed, on a loaded machine)."""
    a(), b()
    k = calls_per_sample(n)
    ta, tb = [], []
    for i in range(samples):
        if i % 2:  # alternate which goes first, so neither always follows the other
            tb.append(batch_seconds(b, k))
            ta.append(batch_seconds(a, k))
        else:
            ta.append(batch_seconds(a, k))
            tb.append(batch_seconds(b, k))
    ta, tb = np.array(ta), np.array(tb)
    ratios = (float(np.median(tb / ta)), float(tb.min() / ta.min()))
    return float(np.median(ta)), float(np.median(tb)), *ratios


def load_kitti(data: Path) -> np.ndarray | None:
    path = data / KITTI
    if not path.exists():
        return None
    return np.fromfile(path, dtype=np.float32).reshape(-1, 4)


def synthetic(n: int, cols: int, dtype: type, seed: int = 0) -> np.ndarray:
    """Scan-like points: ranges 0.3-60 m (denser near the sensor), z -2..4 m."""
    rng = np.random.default_rng(seed)
    r = 0.3 + 60.0 * rng.random(n) ** 2
    a = rng.uniform(-math.pi, math.pi, n)
    cols_ = [r * np.cos(a), r * np.sin(a), rng.uniform(-2, 4, n), rng.uniform(0, 100, n)]
    return np.ascontiguousarray(np.column_stack(cols_[:cols]).astype(dtype))


def filter_calls(p: np.ndarray, inten: np.ndarray) -> dict[str, Callable[[], object]]:
    avf = pf.AdaptiveVoxelFilterOptions()
    return {
        "range (r >= 10 m)": lambda: pf.range_filter(p, **RANGE),
        "ellipse (seed Fig. 15)": lambda: pf.ellipse_filter(p, **ELLIPSE),
        "box (footprint, keep outside)": lambda: pf.box_filter(
            p, np.array([-0.5, -0.35]), np.array([0.7, 0.35]), keep_inside=False
        ),
        "polygon (7-vertex footprint)": lambda: pf.polygon_filter(p, FOOTPRINT),
        "intensity (>= 20)": lambda: pf.intensity_filter(inten, 20.0),
        "voxel 0.1 m (indices)": lambda: pf.voxel_filter_indices(p, 0.1),
        "adaptive voxel (defaults)": lambda: pf.adaptive_voxel_filter_indices(p, avf),
    }


CHAIN = FilterChainOptions.model_validate(
    {
        "filters": [
            {"type": "range", "min_range": 0.3, "max_range": 50.0},
            {"type": "polygon", "vertices": FOOTPRINT.tolist()},
            {"type": "ellipse", **ELLIPSE},
            {"type": "intensity", "min_intensity": 0.05},
            {"type": "voxel", "size": 0.1},
        ]
    }
)


def two_lidars(sweep: np.ndarray) -> tuple[TransformTree, list[PointCloud], np.ndarray]:
    """The sweep split into a front and a rear lidar, each in its own mounted frame."""
    mounts = {
        "lidar_front": se3.from_translation_quat([1.2, 0.1, 1.8], se3.from_rpy(0.0, 0.02, 0.1)),
        "lidar_rear": se3.from_translation_quat([-1.0, -0.1, 1.7], se3.from_rpy(0.0, 0.0, 3.0)),
    }
    tree = TransformTree()
    for frame, m in mounts.items():
        t, q = se3.to_translation_quat(m)
        tree.add(TransformStamped(0.0, "base_link", frame, t, q, static=True))
    xyz = sweep[:, :3].astype(np.float64)
    front = xyz[:, 0] >= 0
    clouds, truth = [], []
    for frame, sel in (("lidar_front", front), ("lidar_rear", ~front)):
        local = se3.transform_points(se3.inverse(mounts[frame]), xyz[sel])
        clouds.append(PointCloud(0.0, frame, local.astype(np.float32), sweep[sel, 3].copy()))
        truth.append(xyz[sel])
    return tree, clouds, np.concatenate(truth)


def two_scans() -> tuple[TransformTree, list[LaserScan]]:
    tree = TransformTree()
    scans = []
    for k, (frame, yaw) in enumerate((("laser_front", 0.0), ("laser_rear", math.pi))):
        t, q = se3.to_translation_quat(se3.se2_to_se3(np.array([0.5 - k, 0.0, yaw])))
        tree.add(TransformStamped(0.0, "base_link", frame, t, q, static=True))
        r = (5.0 + np.sin(np.arange(1081) * 0.01)).astype(np.float32)
        scans.append(LaserScan(0.0, frame, -3 * math.pi / 4, math.radians(0.25), r, 0.05, 30.0))
    return tree, scans


def ratio_case(p: np.ndarray, samples: int) -> dict[str, float]:
    """Range vs. ellipse on ``p``: function, kernel-only and mask+compaction timings."""
    n = len(p)
    r: dict[str, float] = {"samples": samples}
    r["range"], r["ellipse"], r["paired"], r["best"] = paired(
        lambda: pf.range_filter(p, **RANGE), lambda: pf.ellipse_filter(p, **ELLIPSE), n, samples
    )
    # The numba kernels alone, with the arguments the public functions pass them.
    flat, k = p.reshape(-1), p.shape[1]
    buf = np.empty(n, dtype=np.bool_)
    prm_r = np.array((RANGE["min_range"] ** 2, RANGE["max_range"] ** 2), dtype=p.dtype)
    prm_e = np.array(pf.ellipse_constants(**ELLIPSE), dtype=p.dtype)
    _, _, r["kernel"], r["kernel_best"] = paired(
        lambda: pf._range_mask(flat, n, k, prm_r, buf),
        lambda: pf._ellipse_mask_outside(flat, n, k, prm_e, buf),
        n,
        samples,
    )
    _, _, r["compaction"], r["compaction_best"] = paired(
        lambda: p[pf.range_filter(p, **RANGE)],
        lambda: p[pf.ellipse_filter(p, **ELLIPSE)],
        n,
        samples,
    )
    r["ratio"] = r["ellipse"] / r["range"]
    r["kept_range"] = float(pf.range_filter(p, **RANGE).mean())
    r["kept_ellipse"] = float(pf.ellipse_filter(p, **ELLIPSE).mean())
    return r


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    scale = 0.1 if args.quick else 1.0

    def samples(n: int) -> int:
        base = {360: 501, 10_000: 1001, 100_000: 301, 1_000_000: 41}.get(n, 101)
        return max(11, int(base * scale) | 1)

    lines: list[str] = []
    out = lines.append
    sweep = load_kitti(args.data)
    load_start = os.getloadavg()[0]

    # 1. Per-filter cost.
    p10 = synthetic(10_000, 3, np.float64)
    i10 = np.random.default_rng(1).uniform(0, 100, len(p10))
    per_filter = []
    for name, fn in filter_calls(p10, i10).items():
        per_filter.append([name, median_time(fn, 10_000, samples(10_000)) * 1e6])
    chain = FilterChain(CHAIN)
    t_chain = median_time(lambda: chain.apply(p10, i10), 10_000, samples(100_000))
    per_filter.append(["filter chain (5 filters, below)", t_chain * 1e6])
    kitti_cost: dict[str, float] = {}
    if sweep is not None:
        kp = np.ascontiguousarray(sweep[:, :3])
        ki = np.ascontiguousarray(sweep[:, 3])
        nk = len(kp)
        for name, fn in filter_calls(kp, ki).items():
            kitti_cost[name] = median_time(fn, nk, samples(100_000)) * 1e6 * 10_000 / nk
        kitti_cost["filter chain (5 filters, below)"] = (
            median_time(lambda: chain.apply(kp, ki), nk, 101) * 1e6 * 10_000 / nk
        )
    print("per-filter cost, µs per 10k points")
    for name, us in per_filter:
        k = kitti_cost.get(name)
        print(f"  {name:34s} {us:9.1f}   kitti {k:9.1f}" if k else f"  {name:34s} {us:9.1f}")

    # 2. Ellipse / range ratio.
    ratio_rows = []
    layouts = [("(N, 2) float64", 2, np.float64), ("(N, 3) float64", 3, np.float64)]
    layouts.append(("(N, 4) float32 (KITTI layout)", 4, np.float32))
    for label, cols, dtype in layouts:
        sizes = (360, 10_000, 100_000, 1_000_000) if cols == 2 else (10_000, 100_000, 1_000_000)
        for n in sizes:
            r = ratio_case(synthetic(n, cols, dtype, seed=n), samples(n))
            ratio_rows.append((label, n, r))
            print(
                f"{label:30s} {n:>8d}  range {r['range'] * 1e6:8.1f} µs  ellipse "
                f"{r['ellipse'] * 1e6:8.1f} µs  ratio {r['ratio']:.3f} paired {r['paired']:.3f} "
                f"best {r['best']:.3f} | kernel {r['kernel']:.3f} best {r['kernel_best']:.3f} | "
                f"+compaction {r['compaction']:.3f} best {r['compaction_best']:.3f}"
            )

    # Data kept by each filter on the real sweep (seed 000 Fig. 9 / 15: less loss).
    kept = None
    if sweep is not None:
        kp = np.ascontiguousarray(sweep[:, :3])
        kept = (pf.range_filter(kp, **RANGE).mean(), pf.ellipse_filter(kp, **ELLIPSE).mean())
        print(f"kitti kept: range {kept[0]:.3f}, ellipse {kept[1]:.3f}")

    # 3. Merge and virtualizer.
    merge_rows = []
    if sweep is not None:
        tree, clouds, truth = two_lidars(sweep)
        m = merge_to_cloud(clouds, tree, "base_link")
        err = float(np.abs(m.cloud.points.astype(np.float64) - truth).max())
        t_mc = median_time(lambda: merge_to_cloud(clouds, tree, "base_link"), len(sweep), 31)
        opt = VirtualScanOptions(z_min=-1.3, z_max=0.5, angle_increment=math.radians(0.25))
        t_ms = median_time(lambda: merge_to_scan(clouds, tree, "base_link", opt), len(sweep), 31)
        velo = PointCloud(0.0, "velodyne", np.ascontiguousarray(sweep[:, :3]), sweep[:, 3].copy())
        scan = cloud_to_scan(velo, opt)
        t_v = median_time(lambda: cloud_to_scan(velo, opt), len(sweep), 31)
        filled = int(np.isfinite(scan.ranges).sum())
        merge_rows += [
            (
                f"merge_to_cloud: 2 clouds ({len(clouds[0].points)} + {len(clouds[1].points)} "
                "pts) → base_link",
                t_mc,
                f"max error vs. the original sweep {err * 1000:.3f} mm",
            ),
            (
                "merge_to_scan: the same 2 clouds → 1440-beam scan, z in [-1.3, 0.5] m",
                t_ms,
                "",
            ),
            (
                f"cloud_to_scan (virtualizer): sweep ({len(sweep)} pts) → 1440 beams, "
                "z in [-1.3, 0.5] m",
                t_v,
                f"{filled}/1440 beams with a return",
            ),
        ]
    tree2, scans = two_scans()
    opt2 = VirtualScanOptions(angle_increment=math.radians(0.5))
    t_ss = median_time(lambda: merge_to_scan(scans, tree2, "base_link", opt2), 2162, 301)
    merge_rows.append(("merge_to_scan: 2 LaserScans (1081 beams each) → 720 beams", t_ss, ""))
    for name, t, note in merge_rows:
        print(f"{name:80s} {t * 1e3:8.3f} ms  {note}")

    if args.no_write:
        return
    quick = " --quick" if args.quick else ""
    out(f"Command: `.venv/bin/python benchmarks/bench_filters.py --data {args.data}{quick}`  ")
    out(
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, numpy "
        f"{importlib.metadata.version('numpy')}, numba {importlib.metadata.version('numba')}, "
        f"{os.cpu_count()} cores ({platform.machine()}, shared with other jobs: 1-min load "
        f"average {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end). Wall-clock "
        "medians; each sample times a batch of calls (~0.2 M points per sample)."
    )
    out("")
    out(
        "**Cost per 10k points** (µs). *synthetic*: 10k scan-like points, `(N, 3)` float64, "
        "ranges 0.3–60 m. *KITTI*: `../shared/data/"
        + KITTI
        + "` "
        + (f"({len(sweep)} points, float32 x y z; µs per 10k)" if sweep is not None else "(absent)")
        + ". Masks for the geometric filters, survivor indices for the voxel filters; the chain "
        "also compacts points and intensities after each filter."
    )
    out("")
    out("| filter | synthetic 10k | KITTI sweep |")
    out("|---|---:|---:|")
    for name, us in per_filter:
        k = kitti_cost.get(name)
        out(f"| {name} | {us:.1f} | {k:.1f} |" if k is not None else f"| {name} | {us:.1f} | – |")
    out("")
    out(
        "Chain: range [0.3, 50] m → 7-vertex footprint polygon → seed ellipse → intensity ≥ 0.05 "
        "→ voxel 0.1 m."
    )
    out("")
    out(
        "**Ellipse vs. range** on the same points (range: keep r ≥ 10 m; ellipse: seed 000 "
        "Fig. 15, centre (5, 0), 60° clockwise, semi-axes 7 and 5, keep outside). Target: "
        "ellipse ≤ 1.1× range. *function*: `ellipse_filter` / `range_filter` as called (Python "
        "call included): ratio of the medians, median of the paired ratios, ratio of the best "
        "samples. *kernel*: the numba loops alone; *+compaction*: `points[mask]` as well, what "
        "a filter chain pays (paired median / best). Scan-like synthetic points; N = 360 is "
        "the size of one 2D LaserScan."
    )
    out("")
    out(
        "| points | N | samples | range µs | ellipse µs | function: median / paired / best | "
        "kernel: paired / best | +compaction: paired / best | kept: range / ellipse |"
    )
    out("|---|---:|---:|---:|---:|---|---|---|---|")
    for label, n, r in ratio_rows:
        out(
            f"| {label} | {n:,} | {r['samples']:.0f} | {r['range'] * 1e6:.1f} | "
            f"{r['ellipse'] * 1e6:.1f} | {r['ratio']:.3f} / {r['paired']:.3f} / {r['best']:.3f} "
            f"| {r['kernel']:.3f} / {r['kernel_best']:.3f} | {r['compaction']:.3f} / "
            f"{r['compaction_best']:.3f} | {r['kept_range']:.2f} / {r['kept_ellipse']:.2f} |"
        )
    out("")
    over = [
        f"{label} N={n:,} ({r['paired']:.3f})" for label, n, r in ratio_rows if r["paired"] > 1.1
    ]
    out(
        f"Paired function ratio ≤ 1.1 in {len(ratio_rows) - len(over)} of {len(ratio_rows)} "
        f"cases; above: {', '.join(over) if over else 'none'}. Both filters are one numba pass "
        "over the same buffer; per point the ellipse does five fused multiply-adds (Cholesky "
        "form of the rotated quadratic) where the squared-range test does two."
    )
    if kept is not None:
        out("")
        out(
            f"Data kept on the KITTI sweep (seed 000 Fig. 9/15: the ellipse loses less): range "
            f"filter {kept[0]:.1%}, ellipse {kept[1]:.1%}."
        )
    out("")
    out("**Multi-LiDAR merge and virtualizer** (median of 31 runs; 301 for the 2D scans).")
    out("")
    out("| operation | ms | note |")
    out("|---|---:|---|")
    for name, t, note in merge_rows:
        out(f"| {name} | {t * 1e3:.2f} | {note} |")
    if sweep is not None:
        out("")
        out(
            "The two clouds are the KITTI sweep split at x = 0 and expressed in two mounted "
            "frames (front: (1.2, 0.1, 1.8) m, rear: (-1.0, -0.1, 1.7) m turned 172°); merging "
            "them back into `base_link` reproduces the sweep to the error shown (float32 storage)."
        )
    write_section(SECTION, "\n".join(lines))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
