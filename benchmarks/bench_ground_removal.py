"""Ground removal: precision, recall and time per cloud of DoN, the grid baseline and Patchwork++.

    .venv/bin/python benchmarks/bench_ground_removal.py [--quick] [--no-write] [--sim-seconds 120]

Clouds with per-point labels (0 ground, 1 obstacle; ground is the positive class):

* synthetic: ``tests/ground_scenes.py`` — a 16-beam LiDAR (±15°, 2°, 0.13° azimuth steps,
  ~30k points) at poses on a 12 % ramp, beside a hill, at a 0.15 m curb, among boxes, poles
  and walls, with the sensor tilted like the terrain under it;
* simulated: the 3D simulator's terrain world (``surveyor.sim.simulate3d``) when it is in the
  package — every k-th sweep of a drive of ``--sim-seconds``; skipped otherwise.

Time: wall clock per cloud (median over the clouds, after one warm-up call that compiles the
numba kernels), on this shared machine. Patchwork++ (``pypatchworkpp``) is skipped when not
installed. Prints a table and replaces the ``## Ground removal (bench-ground-removal)``
section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from results_file import RESULTS, write_section

from surveyor.core.errors import MissingDependencyError
from surveyor.sensors.ground_removal import GroundRemovalOptions, ground_mask

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for ``tests.*``
from tests.ground_scenes import Scene, lidar_cloud, precision_recall  # noqa: E402

SECTION = "## Ground removal (bench-ground-removal)"
METHODS = ("don", "grid", "patchwork")
Cloud = tuple[NDArray[np.float32], NDArray[np.integer]]
POSES = [  # x, y, yaw: flat, on the ramp, at the curb, beside the hill, on the plateau, ...
    (0.0, 0.0, 0.0),
    (12.0, 0.0, 0.0),
    (6.0, 4.5, 1.2),
    (-10.0, -8.0, 2.5),
    (16.0, 6.0, 3.0),
    (-5.0, 10.0, -1.0),
    (2.0, -6.0, 0.7),
    (-14.0, 3.0, -2.2),
]


def synthetic_clouds(quick: bool) -> tuple[list[Cloud], float]:
    poses = POSES[:3] if quick else POSES
    return [
        lidar_cloud(Scene(), *p, azimuth_step_deg=0.13, seed=i) for i, p in enumerate(poses)
    ], 1.8


def sim_clouds(seconds: float, count: int) -> tuple[list[Cloud], float] | None:
    """Every k-th sweep of the terrain world's drive, or None without the 3D simulator."""
    try:
        from surveyor.sim.config3d import Sim3dConfig
        from surveyor.sim.simulate3d import simulate3d
        from surveyor.sim.terrain_layout import terrain_world
    except ImportError:
        return None

    class Sink:
        def __init__(self) -> None:
            self.points: list[NDArray[np.float32]] = []

        def write(self, topic: str, message: object, log_time: float | None = None) -> None:
            if topic == "/points":
                self.points.append(np.asarray(message.points))  # type: ignore[attr-defined]

    cfg = Sim3dConfig(duration=seconds, tilted={"enabled": False})
    sink = Sink()
    res = simulate3d(terrain_world(), cfg, seed=1, sink=sink)
    step = max(1, len(sink.points) // count)
    clouds = [(sink.points[k], res.labels[k]) for k in range(0, len(sink.points), step)]
    return clouds, float(cfg.lidar.offset[2] + cfg.vehicle.wheel_radius)


def score(method: str, clouds: list[Cloud], height: float) -> dict[str, float] | None:
    opt = GroundRemovalOptions(method=method, sensor_height=height)
    fn: Callable[[NDArray[np.float32]], NDArray[np.bool_]] = lambda p: ground_mask(p, opt)  # noqa: E731
    try:
        fn(clouds[0][0])  # warm-up: numba compiles (or loads its cache) here
    except MissingDependencyError:
        return None
    pr, times = [], []
    for pts, labels in clouds:
        t0 = time.perf_counter()
        mask = fn(pts)
        times.append(time.perf_counter() - t0)
        pr.append(precision_recall(mask, labels))
    a = np.array(pr)
    return {
        "precision": float(a[:, 0].mean()),
        "precision_min": float(a[:, 0].min()),
        "recall": float(a[:, 1].mean()),
        "recall_min": float(a[:, 1].min()),
        "ms_per_cloud": 1e3 * float(np.median(times)),
        "points": float(np.mean([len(c[0]) for c in clouds])),
        "clouds": float(len(clouds)),
    }


def run(quick: bool = False, sim_seconds: float = 120.0) -> dict[str, dict[str, dict[str, float]]]:
    """{set: {method: figures}} for the synthetic set and, when available, the simulator's."""
    sets: dict[str, tuple[list[Cloud], float]] = {"synthetic": synthetic_clouds(quick)}
    sim = sim_clouds(30.0 if quick else sim_seconds, 10 if quick else 40)
    if sim is not None:
        sets["sim3d terrain"] = sim
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name, (clouds, height) in sets.items():
        out[name] = {}
        for method in METHODS:
            r = score(method, clouds, height)
            if r is not None:
                out[name][method] = r
    return out


def table(results: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    lines = [
        "| clouds | method | precision (mean / min) | recall (mean / min) | ms / cloud | points |",
        "|---|---|---|---|---|---|",
    ]
    for name, methods in results.items():
        for m, r in methods.items():
            lines.append(
                f"| {name} ({int(r['clouds'])}) | {m} | {r['precision']:.4f} / "
                f"{r['precision_min']:.4f} | {r['recall']:.4f} / {r['recall_min']:.4f} | "
                f"{r['ms_per_cloud']:.0f} | {int(r['points'])} |"
            )
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 synthetic clouds, 30 s of sim")
    ap.add_argument("--sim-seconds", type=float, default=120.0, help="length of the sim drive")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()
    results = run(args.quick, args.sim_seconds)
    lines = table(results)
    print("\n".join(lines))
    if args.no_write:
        return
    body = [
        "Precision and recall of the ground class against the per-point labels; time is the "
        "median wall clock per cloud on a shared 2-core machine (other jobs running).",
        "",
        *lines,
        "",
        f"Date: {dt.date.today().isoformat()}; Python {platform.python_version()}, "
        f"numpy {np.__version__}.",
    ]
    write_section(SECTION, "\n".join(body))
    print(f"updated {RESULTS}")


if __name__ == "__main__":
    main()
