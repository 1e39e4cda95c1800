# ruff: noqa: E501  (markdown table rows of RESULTS.md are kept one per line)
"""3D terrain mapping (issue 16) on the simulated terrain lap: LiDAR odometry drift against the
truth (ours and kiss-icp), ground marks against the labels, the terrain octree against the true
occupancy (with the odometry's poses and with the true ones), speed; plus the KITTI sweeps and
the registration pair of ``bench_lidar_odometry``. Writes its section of RESULTS.md.

The log: ``surveyor sim terrain -o benchmarks/out/map3d/sim --seed 0`` (one 106-m lap, 896
sweeps of a 16-beam LiDAR with per-point times, a 200 Hz IMU), made once and reused.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.eval.occupancy_compare import cell_keys, occupied_cell_scores
from surveyor.eval.odometry_drift import odometry_drift
from surveyor.io.log_reader import open_log
from surveyor.io.sim3d_files import read_labels, read_occupancy
from surveyor.io.tum import read_tum
from surveyor.mapping3d.lidar_odometry import LidarOdometry
from surveyor.pipelines.map3d_job import run_map3d

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import write_section  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "benchmarks" / "out" / "map3d"
SECTION = "## 3D terrain mapping (bench-map3d)"
LENGTHS = (10.0, 50.0, 100.0)


def simulate(folder: Path) -> Path:
    if not (folder / "sim.mcap").exists():
        from typer.testing import CliRunner

        from surveyor.cli.main import app

        r = CliRunner().invoke(app, ["sim", "terrain", "-o", str(folder), "--seed", "0"])
        if r.exit_code:
            raise SystemExit(r.output)
    return folder


def drift(est: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    est = np.linalg.inv(est[0]) @ est
    truth = np.linalg.inv(truth[0]) @ truth
    out = {
        f"{int(L)}m_pct": odometry_drift(est, truth, lengths=(L,)).translation_pct for L in LENGTHS
    }
    d = odometry_drift(est, truth, lengths=(100.0,))
    out |= {"rot_deg_per_m": d.rotation_deg_per_m, "end_m": d.end_error_m, "path_m": d.distance_m}
    return out


def odometry_only(sim: Path) -> dict[str, Any]:
    """Ours (LidarOdometry, defaults, no IMU) and kiss-icp (defaults, deskew on) on the sweeps."""
    from kiss_icp.config.parser import KISSConfig
    from kiss_icp.kiss_icp import KissICP

    with open_log(sim / "sim.mcap") as r:
        clouds = [
            (m.stamp, np.asarray(m.points, np.float64), m.times) for _, m in r.messages(["/points"])
        ]
    dense = read_tum(sim / "ground_truth_dense.tum")
    stamps = np.array([c[0] for c in clouds])
    res: dict[str, Any] = {}
    odo = LidarOdometry()
    t0 = time.perf_counter()
    ours = np.array([odo.register_frame(p, t, s) for s, p, t in clouds])
    wall = time.perf_counter() - t0
    truth, _ = dense.at(stamps)
    res["ours"] = drift(ours, truth) | {"scans_per_s": len(clouds) / wall}
    cfg = KISSConfig()
    cfg.data.max_range = 100.0
    cfg.data.deskew = True
    cfg.mapping.voxel_size = 1.0
    cfg.registration.max_num_threads = 1
    k = KissICP(cfg)
    poses = []
    t0 = time.perf_counter()
    for _, p, t in clouds:
        k.register_frame(p, t / 0.1)  # kiss-icp wants times as sweep fractions
        poses.append(k.last_pose.copy())
    wall = time.perf_counter() - t0
    end_truth, _ = dense.at(stamps + 0.1)  # kiss-icp's poses are at the sweep's end
    res["kiss_icp"] = drift(np.array(poses), end_truth) | {"scans_per_s": len(clouds) / wall}
    return res


def mapping(sim: Path) -> dict[str, Any]:
    occ = read_occupancy(sim / "occupancy.npz")
    _, labels = read_labels(sim / "labels.npz")
    masks: list[np.ndarray] = []
    run = run_map3d(
        sim / "sim.mcap", OUT / "odometry", observer=lambda f, o: masks.append(o.ground_mask)
    )
    rep = run.report
    est = read_tum(OUT / "odometry" / "trajectory.tum")
    truth = read_tum(sim / "ground_truth.tum")
    t, _ = truth.at(est.stamps)
    centres, _ = run.mapper.octree.occupied_centers(depth=16)
    f1_odo = occupied_cell_scores(cell_keys(centres, occ.resolution, t[0]), occ.observed_keys)
    ground = np.concatenate(labels) == 0
    marked = np.concatenate(masks)
    tp = float((ground & marked).sum())
    per = [((lab == 0) & m).sum() / max(m.sum(), 1) for lab, m in zip(labels, masks, strict=True)]
    rec = [
        ((lab == 0) & m).sum() / max((lab == 0).sum(), 1)
        for lab, m in zip(labels, masks, strict=True)
    ]
    given = run_map3d(
        sim / "sim.mcap", OUT / "true_poses", poses=read_tum(sim / "ground_truth_dense.tum")
    )
    centres, _ = given.mapper.octree.occupied_centers(depth=16)
    f1_true = occupied_cell_scores(cell_keys(centres, occ.resolution), occ.observed_keys)
    return {
        "report": rep,
        "drift": drift(est.matrices(), t),
        "f1_odometry": f1_odo.summary(),
        "f1_true_poses": f1_true.summary(),
        "true_poses_scans_per_s": given.report["scans_per_second"],
        "ground": {
            "precision": tp / marked.sum(), "recall": tp / ground.sum(),
            "min_sweep_precision": float(min(per)), "min_sweep_recall": float(min(rec)),
        },
    }  # fmt: skip


def report(m: dict[str, Any], o: dict[str, Any], k: dict[str, Any] | None) -> str:
    r, d = m["report"], m["drift"]
    ou, ki = o["ours"], o["kiss_icp"]
    load = os.getloadavg()[0]
    lines = [
        "Command: `make bench-map3d` (`.venv/bin/python benchmarks/bench_map3d.py --data ../shared/data`).  ",
        f"Date: {time.strftime('%Y-%m-%d')}; 2 cores (1-min load average {load:.1f} at the end).",
        "Log: `surveyor sim terrain --seed 0` (a 106-m lap of the built-in 40 × 40 m terrain: 12 % ramp, 0.15 m curb, hills, walls, crates, poles; a 16-beam LiDAR at 10 Hz with per-point times, 0.4° azimuth steps, ~9 900 points per sweep, 1.5 cm range noise; a 200 Hz IMU). Drift is the KITTI definition (translational error over sub-sequences of the given length, % of the length); targets: ≤ 1 %, ≥ 10 scans/s, F1 ≥ 0.9, ground precision and recall ≥ 0.95.",
        "",
        "| LiDAR odometry on the lap | drift 10 m | 50 m | 100 m | rot. °/m | end error (m) | scans/s |",
        "|---|---:|---:|---:|---:|---:|---:|",
        f"| `surveyor map3d` (ours, IMU gyro prior, deskew) | {d['10m_pct']:.2f} % | {d['50m_pct']:.2f} % | {d['100m_pct']:.2f} % | {d['rot_deg_per_m']:.4f} | {d['end_m']:.3f} | {r['scans_per_second']:.1f} (whole job) |",
        f"| ours, odometry alone (no IMU) | {ou['10m_pct']:.2f} % | {ou['50m_pct']:.2f} % | {ou['100m_pct']:.2f} % | {ou['rot_deg_per_m']:.4f} | {ou['end_m']:.3f} | {ou['scans_per_s']:.1f} |",
        f"| kiss-icp 1.3 (defaults, deskew, 1 thread; vs truth at sweep end) | {ki['10m_pct']:.2f} % | {ki['50m_pct']:.2f} % | {ki['100m_pct']:.2f} % | {ki['rot_deg_per_m']:.4f} | {ki['end_m']:.3f} | {ki['scans_per_s']:.1f} |",
        "",
    ]
    f_o, f_t, g = m["f1_odometry"], m["f1_true_poses"], m["ground"]
    lines += [
        "| terrain octree (0.1 m) vs true occupied voxels (`observed_keys`) | precision | recall | F1 | map cells |",
        "|---|---:|---:|---:|---:|",
        f"| scans at the true poses (`--poses ground_truth_dense.tum`) | {f_t['precision']:.3f} | {f_t['recall']:.3f} | {f_t['f1']:.3f} | {f_t['map_cells']} |",
        f"| scans at the LiDAR odometry's poses (end to end) | {f_o['precision']:.3f} | {f_o['recall']:.3f} | {f_o['f1']:.3f} | {f_o['map_cells']} |",
        "",
        f"Ground marks (DoN) of every sweep against the labels: precision {g['precision']:.4f}, recall {g['recall']:.4f} (worst sweep {g['min_sweep_precision']:.3f} / {g['min_sweep_recall']:.3f}).",
        f"Whole job: {r['scans_mapped']} scans in {r['wall_seconds_mapping']:.1f} s of mapping ({r['scans_per_second']:.1f} scans/s, {r['real_time_factor']:.2f}x real time; with true poses {m['true_poses_scans_per_s']:.1f} scans/s); octree {r['octree']['leaves']} leaves, {r['octree']['memory_mb']:.0f} MB; cloud {r['cloud_points']} points.",
    ]
    if k is not None:
        ko, kk = k["ours"], k["kiss_icp"]
        lines += [
            "",
            f"KITTI 00 sweeps 0–5 (`../shared/data/3d/kitti`, 124k points each): ours {ko['drift_pct']:.2f} %, kiss-icp {kk['drift_pct']:.2f} % of the {ko['path_m']:.2f} m the given poses travel; our end point is {k['ours_vs_kiss_end_pct']:.2f} % of the path from kiss-icp's; {ko['scans_per_s']:.1f} scans/s (kiss-icp {kk['scans_per_s']:.1f}). Every registration (ours, kiss-icp, small_gicp GICP sweep to sweep) finds steps of 0.69–0.74 m where the given poses step 0.86 m, so the 1 % bound cannot be checked against these poses (see bench-lidar-odometry).",
        ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    sim = simulate(OUT / "sim")
    m = mapping(sim)
    o = odometry_only(sim)
    k = None
    if (args.data / "3d" / "kitti").is_dir():
        from bench_lidar_odometry import kitti

        k = kitti(args.data, 3)
    text = report(m, o, k)
    print(text)
    if not args.no_write:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
