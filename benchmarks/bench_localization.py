"""AMCL: what one filter update costs, with the likelihood-field and the beam laser model.

    .venv/bin/python benchmarks/bench_localization.py [--updates 300] [--no-write]

A synthetic 40 m × 40 m hall at 0.05 m (800 × 800 cells): outer walls, partial inner walls and
scattered boxes. A robot drives a 12 m-radius circle through it; each scan (360 beams, 30 m,
ray cast exactly on the wall segments) comes 0.3 m after the last, so every call is a full
filter update (motion model, laser model, resampling, KLD count, random injection).
2000 particles throughout (min_particles = max_particles = 2000), 60 beams (nav2's max_beams),
resampling at every update (selective_resampling off) so each update pays for it.

Per update: p50 / p95 wall-clock of ``Amcl.update`` over ``--updates`` updates after a numba
warm-up, and the same for its parts (laser model alone, with numba's threads and with one,
motion model alone, resampling alone, ``estimate``). Prints everything and replaces the
``## Localization (bench-localization)`` section of ``benchmarks/RESULTS.md`` (unless
``--no-write``).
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

import numba
import numpy as np
from results_file import RESULTS, write_section

from surveyor.core import se2
from surveyor.io.map_files import OccupancyMap
from surveyor.localization import Amcl, AmclOptions, ScanObservation
from surveyor.localization.motion_models import sample_motion
from surveyor.localization.resampling import resample
from surveyor.sim.lidar import cast_rays

SECTION = "## Localization (bench-localization)"
SIZE, RES, RADIUS, STEP = 40.0, 0.05, 12.0, 0.3
BEAMS, RANGE_MAX, PARTICLES = 360, 30.0, 2000


def hall(seed: int = 0) -> np.ndarray:
    """Wall segments (x1 y1 x2 y2): outer walls, four partial inner walls, 40 boxes kept off
    the robot's circle."""
    rng = np.random.default_rng(seed)
    c = SIZE / 2
    segs = [(0, 0, SIZE, 0), (SIZE, 0, SIZE, SIZE), (SIZE, SIZE, 0, SIZE), (0, SIZE, 0, 0)]
    segs += [(5, 5, 5, 15), (35, 25, 35, 37), (8, 35, 18, 35), (24, 4, 33, 4)]
    boxes = 0
    while boxes < 40:
        x, y = rng.uniform(2, SIZE - 4, 2)
        w, h = rng.uniform(0.4, 2.0, 2)
        corners = np.array([(x, y), (x + w, y), (x + w, y + h), (x, y + h)])
        r = np.hypot(*(corners - c).T)
        if np.all(r > RADIUS + 1.5) or np.all(r < RADIUS - 1.5):
            segs += [(*corners[i], *corners[(i + 1) % 4]) for i in range(4)]
            boxes += 1
    return np.asarray(segs, dtype=np.float64) + 0.025  # walls on cell centres


def rasterise(segments: np.ndarray) -> OccupancyMap:
    """Occupied cells under the segments, everything else free."""
    n = int(round(SIZE / RES)) + 2
    grid = np.zeros((n, n), dtype=np.float32)
    for x1, y1, x2, y2 in segments:
        k = int(math.hypot(x2 - x1, y2 - y1) / (RES / 4)) + 2
        t = np.linspace(0.0, 1.0, k)
        ix = np.floor((x1 + t * (x2 - x1) + RES) / RES).astype(int)
        iy = np.floor((y1 + t * (y2 - y1) + RES) / RES).astype(int)
        grid[np.clip(iy, 0, n - 1), np.clip(ix, 0, n - 1)] = 1.0
    return OccupancyMap(grid, RES, (-RES, -RES, 0.0))


def route(n: int) -> np.ndarray:
    """``n`` poses STEP apart on the circle, heading along it."""
    a = np.arange(n) * STEP / RADIUS
    c = SIZE / 2
    return np.column_stack([c + RADIUS * np.cos(a), c + RADIUS * np.sin(a), a + math.pi / 2])


def scans(poses: np.ndarray, segments: np.ndarray, rng: np.random.Generator):
    ang = np.linspace(-math.pi, math.pi, BEAMS, endpoint=False)
    out = []
    for p in poses:
        r = cast_rays(np.full(BEAMS, p[0]), np.full(BEAMS, p[1]), p[2] + ang, segments, RANGE_MAX)
        r = np.where(np.isfinite(r), r + 0.01 * rng.standard_normal(BEAMS), np.nan)
        out.append(ScanObservation(np.zeros(2), 0.0, ang, r, RANGE_MAX))
    return out


def percentiles(ts: list[float]) -> tuple[float, float]:
    a = np.asarray(ts) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 95))


def timed(fn: Callable[[], object], reps: int) -> list[float]:
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def run_model(model: str, occ: OccupancyMap, segments: np.ndarray, updates: int) -> dict:
    warm = 20
    truth = route(warm + updates + 1)
    rng = np.random.default_rng(1)
    obs = scans(truth, segments, rng)
    odom = [truth[0]]
    for a, b in zip(truth[:-1], truth[1:], strict=True):
        odom.append(se2.compose(odom[-1], se2.between(a, b) * (1 + 0.02 * rng.standard_normal(3))))
    opts = AmclOptions(
        laser_model_type=model,
        min_particles=PARTICLES,
        max_particles=PARTICLES,
        selective_resampling=False,
    )
    t0 = time.perf_counter()
    amcl = Amcl(occ, opts)
    t_init = time.perf_counter() - t0
    amcl.set_pose(truth[0], np.array([0.1, 0.1, 0.05]))
    t_update, errors = [], []
    for k in range(len(truth)):
        t0 = time.perf_counter()
        ran = amcl.update(odom[k], obs[k])
        dt_ = time.perf_counter() - t0
        if k > warm:
            assert ran, "every scan must be a filter update"
            t_update.append(dt_)
            est, _ = amcl.estimate()
            errors.append(float(np.hypot(*(est[:2] - truth[k, :2]))))
    parts = amcl.particles.copy()
    reps = max(50, updates)
    sensor = timed(lambda: amcl.likelihood(parts, obs[-1]), reps)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    serial = timed(lambda: amcl.likelihood(parts, obs[-1]), reps)
    numba.set_num_threads(threads)
    delta = se2.between(truth[-2], truth[-1])
    motion = timed(lambda: sample_motion(parts, delta, opts, amcl.rng), reps)
    w = amcl.likelihood(parts, obs[-1])
    w /= w.sum()

    def one_resample() -> object:
        free = amcl.map.random_free_poses
        return resample(parts, w, 0.05, lambda n: free(n, amcl.rng), amcl._limits, amcl.rng)

    res = timed(one_resample, reps)
    est = timed(amcl.estimate, reps)
    return {
        "init": t_init,
        "update": percentiles(t_update),
        "sensor": percentiles(sensor),
        "serial": percentiles(serial),
        "motion": percentiles(motion),
        "resample": percentiles(res),
        "estimate": percentiles(est),
        "n": len(t_update),
        "err": (float(np.mean(errors)), float(np.max(errors))),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--updates", type=int, default=300, help="timed updates per model (>= 200)")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    load_start = os.getloadavg()[0]
    segments = hall()
    occ = rasterise(segments)
    results = {}
    for model in ("likelihood_field", "beam"):
        r = run_model(model, occ, segments, args.updates)
        results[model] = r
        print(
            f"{model:17s} update p50 {r['update'][0]:.2f} ms p95 {r['update'][1]:.2f} ms | laser "
            f"{r['sensor'][0]:.2f}/{r['sensor'][1]:.2f} (1 thread {r['serial'][0]:.2f}/"
            f"{r['serial'][1]:.2f}) | motion {r['motion'][0]:.2f}/"
            f"{r['motion'][1]:.2f} | resample {r['resample'][0]:.2f}/{r['resample'][1]:.2f} | "
            f"estimate {r['estimate'][0]:.2f}/{r['estimate'][1]:.2f} ms | map precompute "
            f"{r['init'] * 1e3:.0f} ms | error mean {r['err'][0] * 100:.1f} cm max "
            f"{r['err'][1] * 100:.1f} cm over {r['n']} updates"
        )
    if args.no_write:
        return
    write_section(SECTION, report(results, args.updates, load_start, occ))
    print(f"updated {RESULTS}")


def report(results: dict, updates: int, load_start: float, occ: OccupancyMap) -> str:
    lines = [
        f"Command: `.venv/bin/python benchmarks/bench_localization.py --updates {updates}`  ",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, numpy "
        f"{importlib.metadata.version('numpy')}, numba {importlib.metadata.version('numba')} "
        f"({numba.get_num_threads()} threads), {os.cpu_count()} cores ({platform.machine()}, "
        f"shared with other jobs: 1-min load average {load_start:.1f} at the start, "
        f"{os.getloadavg()[0]:.1f} at the end).",
        "",
        f"Synthetic {SIZE:.0f} m × {SIZE:.0f} m hall at {RES} m ({occ.width} × {occ.height} "
        f"cells), {PARTICLES} particles (fixed), {BEAMS}-beam scans of which nav2's max_beams = 60 "
        f"are used, range max {RANGE_MAX:.0f} m; one filter update per scan ({STEP} m apart on a "
        f"{RADIUS:.0f} m circle), resampling at every update. Wall-clock ms per call, p50 / p95 "
        f"over {updates} updates after a numba warm-up. Target: ≤ 5 ms per update with the "
        "likelihood field.",
        "",
        "| laser model | update p50 / p95 | laser model | laser model, 1 thread | motion model | "
        "resampling + KLD | estimate (clusters) | map precompute | tracking error mean / max |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for model, r in results.items():
        keys = ("update", "sensor", "serial", "motion")
        cells = [f"{r[k][0]:.2f} / {r[k][1]:.2f}" for k in keys]
        cells += [f"{r[k][0]:.2f} / {r[k][1]:.2f}" for k in ("resample", "estimate")]
        lines.append(
            f"| {model} | " + " | ".join(cells) + f" | {r['init'] * 1e3:.0f} ms | "
            f"{r['err'][0] * 100:.1f} / {r['err'][1] * 100:.1f} cm |"
        )
    lines += [
        "",
        "The laser models are numba kernels parallel over the particles; the beam model ray "
        "casts every used beam of every particle (sphere tracing on the clearance field, then "
        "cell by cell near obstacles). The update includes the Python around the kernels "
        "(scan preparation, weights, effective sample size, resampling). On this shared "
        "2-core machine the figures move by 2-5× from run to run with the other jobs' load: a "
        "parallel kernel of a fraction of a millisecond waits for its second thread whenever "
        "another process holds that core (runs on the same code gave likelihood-field updates "
        "of 1.4 to 8.8 ms p50); the 1-thread column shows the kernel without that wait.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
