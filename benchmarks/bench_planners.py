"""Global planners: what one Hybrid-A* and one A* plan cost on a large map.

    .venv/bin/python benchmarks/bench_planners.py [--pairs 8] [--no-write]

A synthetic 100 m × 100 m town at 0.05 m (2000 × 2000 cells): outer walls, a grid of
buildings (8-14 m blocks) with 6-10 m streets between them, and small obstacles (bollards,
parked boxes) scattered on the streets; a costmap_2d-like inflation gradient around every
obstacle (inscribed radius 0.3 m, cost ⌊252 · exp(−3 (d − 0.3))⌋ up to 1.5 m). Start and goal
pairs are drawn in the streets 75-85 m apart with random headings, each one clear of the car's
footprint (4.5 m × 1.8 m, rear axle 1 m from the back, turning radius 5 m).

Per planner: wall-clock p50 / max over the pairs after a numba warm-up, expansions, path
length against the straight line. Hybrid-A* is timed twice: the plan alone on a planner built
for the map (the per-map distance-to-obstacle transform done once), and building the planner
(that transform). Prints everything and replaces the ``## Planners (bench-planners)`` section of
``benchmarks/RESULTS.md`` (unless ``--no-write``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import math
import os
import platform
import time

import numpy as np
from results_file import RESULTS, write_section
from scipy import ndimage

from surveyor.navigation.costmap import INSCRIBED, LETHAL, Costmap
from surveyor.navigation.grid_planner import GridPlannerOptions, plan_grid
from surveyor.navigation.hybrid_astar import HybridAStarOptions, HybridAStarPlanner

SECTION = "## Planners (bench-planners)"
SIZE, RES = 100.0, 0.05
INSCRIBED_R, INFLATION_R, SCALING = 0.3, 1.5, 3.0


def town(seed: int = 0) -> Costmap:
    """Buildings on a street grid, scattered small obstacles, an inflation gradient."""
    rng = np.random.default_rng(seed)
    n = int(round(SIZE / RES))
    lethal = np.zeros((n, n), bool)
    lethal[:4], lethal[-4:], lethal[:, :4], lethal[:, -4:] = True, True, True, True
    edges = [5.0]
    while edges[-1] < SIZE - 20:
        edges.append(edges[-1] + rng.uniform(6, 10) + rng.uniform(8, 14))
    for x0 in edges:
        for y0 in edges:
            w, h = rng.uniform(8, 14, 2)
            if rng.random() < 0.15:  # an open square now and then
                continue
            ix, iy = int(x0 / RES), int(y0 / RES)
            lethal[iy : iy + int(h / RES), ix : ix + int(w / RES)] = True
    for x, y in rng.uniform(3, SIZE - 3, (300, 2)):
        s = int(rng.uniform(0.2, 1.0) / RES)
        ix, iy = int(x / RES), int(y / RES)
        lethal[iy : iy + s, ix : ix + s] = True
    d = ndimage.distance_transform_edt(~lethal) * RES
    costs = np.zeros((n, n), np.uint8)
    ramp = (d > INSCRIBED_R) & (d <= INFLATION_R)
    costs[ramp] = np.floor(252 * np.exp(-SCALING * (d[ramp] - INSCRIBED_R))).astype(np.uint8)
    costs[(d <= INSCRIBED_R) & ~lethal] = INSCRIBED
    costs[lethal] = LETHAL
    return Costmap(costs, RES, (0.0, 0.0))


def pairs(planner: HybridAStarPlanner, count: int, seed: int = 1) -> list[tuple]:
    """Start/goal poses 75-85 m apart, both clear of the footprint and of inflated cells."""
    rng = np.random.default_rng(seed)
    cm = planner.costmap
    out: list[tuple] = []
    while len(out) < count:
        a = np.r_[rng.uniform(5, SIZE - 5, 2), rng.uniform(-math.pi, math.pi)]
        ang, dist = rng.uniform(-math.pi, math.pi), rng.uniform(75, 85)
        b = np.r_[a[:2] + dist * np.array([math.cos(ang), math.sin(ang)]), rng.uniform(-3, 3)]
        if not (np.all(b[:2] > 5) and np.all(b[:2] < SIZE - 5)):
            continue
        if any(planner.collides(p) or cm.cost_at(p[:2])[0] > 0 for p in (a, b)):
            continue
        out.append((a, b))
    return out


def run(pair_count: int) -> dict:
    cm = town()
    opt = HybridAStarOptions()
    planner = HybridAStarPlanner(cm, opt)
    todo = pairs(planner, pair_count)
    planner.plan(*todo[0])  # numba warm-up (compiled code is cached on disk)
    plan_grid(cm, todo[0][0], todo[0][1])
    t0 = time.perf_counter()
    planner = HybridAStarPlanner(cm, opt)
    build = time.perf_counter() - t0
    rows = []
    for a, b in todo:
        line = float(np.hypot(*(b[:2] - a[:2])))
        t0 = time.perf_counter()
        hp = planner.plan(a, b)
        th = time.perf_counter() - t0
        t0 = time.perf_counter()
        gp = plan_grid(cm, a, b, GridPlannerOptions())
        tg = time.perf_counter() - t0
        t0 = time.perf_counter()
        plan_grid(cm, a, b, GridPlannerOptions(algorithm="dijkstra"))
        td = time.perf_counter() - t0
        rows.append(
            {
                "line": line,
                "hybrid": th,
                "hybrid_len": hp.length,
                "hybrid_exp": hp.expansions,
                "reverse": bool(np.any(hp.directions < 0)),
                "astar": tg,
                "astar_len": gp.length,
                "astar_exp": gp.expansions,
                "dijkstra": td,
            }
        )
        r = rows[-1]
        print(
            f"{line:5.1f} m apart | hybrid {th * 1e3:7.1f} ms, {hp.expansions:6d} exp, "
            f"{hp.length:6.1f} m{' (reverse)' if r['reverse'] else ''} | A* {tg * 1e3:6.1f} ms, "
            f"{gp.expansions:7d} exp, {gp.length:6.1f} m | Dijkstra {td * 1e3:6.1f} ms"
        )
    free = float(np.mean(cm.costs == 0))
    return {"rows": rows, "build": build, "free": free, "opt": opt}


def stat(rows: list[dict], key: str, scale: float = 1e3) -> str:
    a = np.asarray([r[key] for r in rows]) * scale
    return f"{np.percentile(a, 50):.0f} / {a.max():.0f}"


def report(res: dict, pair_count: int, load: tuple[float, float]) -> str:
    rows, opt = res["rows"], res["opt"]
    ratio_h = [r["hybrid_len"] / r["line"] for r in rows]
    ratio_a = [r["astar_len"] / r["line"] for r in rows]
    lines = [
        f"Command: `.venv/bin/python benchmarks/bench_planners.py --pairs {pair_count}`  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, numpy "
        f"{importlib.metadata.version('numpy')}, numba {importlib.metadata.version('numba')}, "
        f"{os.cpu_count()} cores ({platform.machine()}, shared with other jobs: 1-min load "
        f"average {load[0]:.1f} at the start, {load[1]:.1f} at the end).",
        "",
        f"Synthetic 100 m × 100 m town at 0.05 m (2000 × 2000 cells, {res['free']:.0%} free): "
        "buildings on a street grid, 300 small obstacles, inflation to 1.5 m. "
        f"{len(rows)} start/goal pairs 75-85 m apart with random headings. Hybrid-A*: car "
        f"{opt.length} × {opt.width} m, turning radius {opt.min_turning_radius} m, "
        f"{opt.heading_bins} heading bins, {opt.xy_resolution} m lattice, reverse allowed, "
        f"obstacle heuristic on a {opt.heuristic_resolution} m grid. A* / Dijkstra: 8-connected, "
        "cost weight 1, smoothing on. Wall-clock ms per plan, p50 / max over the pairs after a "
        "numba warm-up. Target: Hybrid-A* ≤ 1 s per plan.",
        "",
        "| planner | ms p50 / max | expansions p50 / max | length / straight line p50 / max |",
        "|---|---|---|---|",
        f"| Hybrid-A* | {stat(rows, 'hybrid')} | {stat(rows, 'hybrid_exp', 1)} | "
        f"{np.median(ratio_h):.3f} / {max(ratio_h):.3f} |",
        f"| A* | {stat(rows, 'astar')} | {stat(rows, 'astar_exp', 1)} | "
        f"{np.median(ratio_a):.3f} / {max(ratio_a):.3f} |",
        f"| Dijkstra | {stat(rows, 'dijkstra')} | (whole reachable map) | same path cost as A* |",
        "",
        f"Building the Hybrid-A* planner for the map (the distance-to-obstacle transform of the "
        f"footprint test, once per costmap): {res['build'] * 1e3:.0f} ms. A plan includes the "
        "obstacle heuristic for its goal (Dijkstra on the coarse grid). "
        f"{sum(r['reverse'] for r in rows)} of {len(rows)} Hybrid-A* paths drive in reverse "
        "somewhere. The machine is shared: with a 1-min load average above its 2 cores, the "
        "figures stretch with the load.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=8, help="start/goal pairs")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    res = run(args.pairs)
    h = np.asarray([r["hybrid"] for r in res["rows"]])
    print(f"hybrid p50 {np.median(h) * 1e3:.0f} ms max {h.max() * 1e3:.0f} ms")
    if args.no_write:
        return
    write_section(SECTION, report(res, args.pairs, (load0, os.getloadavg()[0])))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
