"""Occupancy octree (issue 16): scan insertion against octomap-python, and the same cells.

    .venv/bin/python benchmarks/bench_octree.py --data ../shared/data [--repeats 3] [--no-write]

Two clouds at 0.1 m, each inserted with free-space rays (OctoMap's ``insertPointCloud``, no
max range) into an empty tree by ``OccupancyOctree.insert_scan`` and by octomap-python's
``OcTree.insertPointCloud``:
- OctoMap's ``scan.dat`` (88206 points of one 3D scan, sensor at the origin);
- a synthetic 100k-point scan: directions uniform on the sphere from a sensor at
  (3, -2, 1.2) m inside a 30 m x 20 m x 4 m box, each ray ending on the box's walls, floor or
  ceiling (ranges 1.3 / 4.0 / 14 m at 5 / 50 / 95 %).
Timed after a numba warm-up, best and median wall (and CPU) seconds over ``--repeats`` runs.
Agreement: finest cells occupied (free) in both trees over those occupied (free) in either
(octomap-python's pruned leaves expanded to finest cells). Target: 100k points in ≤ 1 s.
Replaces the ``## Occupancy octree (bench-octree)`` section of ``benchmarks/RESULTS.md``
(unless ``--no-write``); ``run()`` returns the figures as a dict.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from results_file import RESULTS, write_section

from surveyor.mapping3d.octree import OccupancyOctree
from surveyor.mapping3d.octree_options import OctreeOptions
from surveyor.mapping3d.octree_table import pack_array

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # scan.dat's reader and octomap's cells are the tests' helpers
from tests.test_octree import _octomap_cells, read_scan_dat  # noqa: E402

SECTION = "## Occupancy octree (bench-octree)"
RES = 0.1


def room_cloud(n: int = 100_000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points on the inside of a 30 x 20 x 4 m box seen from (3, -2, 1.2) m, and that
    origin."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.array([3.0, -2.0, 1.2])
    lo, hi = np.array([-15.0, -10.0, 0.0]), np.array([15.0, 10.0, 4.0])
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - o) / d, (lo - o) / d)
    return o + d * t.min(axis=1)[:, None], o


def _timed(fn: Any, repeats: int) -> tuple[Any, list[float], list[float]]:
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return out, walls, cpus


def _ours(points: np.ndarray, origin: np.ndarray) -> OccupancyOctree:
    tree = OccupancyOctree(OctreeOptions(resolution=RES))
    tree.insert_scan(points, origin)
    return tree


def _octomap(points: np.ndarray, origin: np.ndarray) -> Any:
    import octomap

    tree = octomap.OcTree(RES)
    tree.insertPointCloud(points, origin)
    return tree


def _agreement(ours: OccupancyOctree, om: Any) -> dict[str, float]:
    oc, ov = _octomap_cells(om)
    keys, depth, lo = ours.leaves()
    mc = pack_array(keys, depth)
    out: dict[str, float] = {}
    for name, a, b in (("occupied", oc[ov >= 0], mc[lo >= 0]), ("free", oc[ov < 0], mc[lo < 0])):
        both = np.intersect1d(a, b).size
        out[name] = both / max(1, np.union1d(a, b).size)
        out[f"{name}_octomap"], out[f"{name}_ours"] = float(a.size), float(b.size)
    return out


def bench_cloud(points: np.ndarray, origin: np.ndarray, repeats: int) -> dict[str, Any]:
    _ours(points[:100], origin)  # numba warm-up (compiled code is cached on disk)
    ours, walls, cpus = _timed(lambda: _ours(points, origin), repeats)
    om, om_walls, om_cpus = _timed(lambda: _octomap(points, origin), repeats)
    row: dict[str, Any] = {"points": len(points), "ours_wall": walls, "ours_cpu": cpus}
    row.update(octomap_wall=om_walls, octomap_cpu=om_cpus, memory_mb=ours.memory_bytes / 1e6)
    row.update(leaves=ours.num_leaves, octomap_leaves=om.getNumLeafNodes())
    row.update(octomap_memory_mb=om.memoryUsage() / 1e6, **_agreement(ours, om))
    print(
        f"{len(points)} points: ours {min(walls):.3f} s, octomap-python {min(om_walls):.3f} s "
        f"(best of {repeats}); occupied agreement {row['occupied']:.4%}, free {row['free']:.4%}",
        flush=True,
    )
    return row


def run(data: Path | None, repeats: int = 3) -> dict[str, Any]:
    """The figures: per cloud (``scan_dat``, ``synthetic_100k``) the timings (s, one entry
    per repeat), cell counts, agreement ratios and memory."""
    out: dict[str, Any] = {"repeats": repeats, "load_start": os.getloadavg()[0]}
    scan = None if data is None else data / "3d/octomap/scan.dat.bz2"
    if scan is not None and scan.exists():
        out["scan_dat"] = bench_cloud(read_scan_dat(scan), np.zeros(3), repeats)
    out["synthetic_100k"] = bench_cloud(*room_cloud(), repeats)
    out["load_end"] = os.getloadavg()[0]
    return out


def _line(name: str, r: dict[str, Any]) -> str:
    w, ow = np.asarray(r["ours_wall"]), np.asarray(r["octomap_wall"])
    c, oc = np.asarray(r["ours_cpu"]), np.asarray(r["octomap_cpu"])
    return (
        f"| {name} | {r['points']} | {w.min():.3f} / {np.median(w):.3f} ({c.min():.3f}) | "
        f"{ow.min():.3f} / {np.median(ow):.3f} ({oc.min():.3f}) | {ow.min() / w.min():.1f}× | "
        f"{r['occupied']:.4%} ({r['occupied_ours']:.0f} / {r['occupied_octomap']:.0f}) | "
        f"{r['free']:.4%} ({r['free_ours']:.0f} / {r['free_octomap']:.0f}) | "
        f"{r['memory_mb']:.0f} / {r['octomap_memory_mb']:.0f} |"
    )


def report(res: dict[str, Any]) -> str:
    lines = [
        f"Command: `make bench-octree` (`.venv/bin/python benchmarks/bench_octree.py --data "
        f"../shared/data --repeats {res['repeats']}`).  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, numba "
        f"{importlib.metadata.version('numba')}, octomap-python "
        f"{importlib.metadata.version('octomap-python')}, {os.cpu_count()} cores (shared with "
        f"other jobs: 1-min load average {res['load_start']:.1f} at the start, "
        f"{res['load_end']:.1f} at the end).",
        "",
        "Insertion of one scan with free-space rays into an empty tree at 0.1 m (OctoMap's "
        "`insertPointCloud`, no max range). Seconds: best / median wall over the repeats "
        "(best CPU). Agreement: finest cells in both trees over cells in either, ours / "
        "octomap-python's counts. Memory (MB): our leaf table / octomap's `memoryUsage()`. "
        "Target: 100k points in ≤ 1 s.",
        "",
        "| cloud | points | ours (s) | octomap-python (s) | speed-up | occupied cells agree "
        "| free cells agree | memory MB |",
        "|---|---:|---|---|---:|---|---|---|",
    ]
    if "scan_dat" in res:
        lines.append(_line("OctoMap scan.dat", res["scan_dat"]))
    lines.append(_line("synthetic room scan", res["synthetic_100k"]))
    best = min(res["synthetic_100k"]["ours_wall"])
    lines += [
        "",
        f"Target (100k points ≤ 1 s): {best:.3f} s, {'met' if best <= 1.0 else 'missed'}.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    text = report(run(args.data, args.repeats))
    print(text)
    if not args.no_write:
        write_section(SECTION, text)
        print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
