"""3D LiDAR odometry (issue 16): ours against kiss-icp on KITTI, our ICP against small_gicp.

    .venv/bin/python benchmarks/bench_lidar_odometry.py [--data ../shared/data] [--repeat 3]

KITTI 00 frames 0-5 (``3d/kitti``, six HDL-64 sweeps, about 4.3 m of ground-truth path):
``LidarOdometry()`` with its defaults and ``kiss_icp.KissICP`` with its default config
(voxel = max_range / 100, as its loader derives it; one thread, like ours), both fed the raw
sweeps (no KITTI vertical-angle correction, no deskewing: the sweeps carry no times). Figures:
end-point drift (% of the path) and rotation error against the derived velodyne poses,
per-frame relative pose errors, the per-frame steps the odometries, small_gicp's GICP
(scan to scan) and the poses take, the end
point of ours against kiss-icp's, and scans/s (wall, best of ``--repeat`` runs after a warm-up;
the machine is shared, so the load average is printed). Note: for frames 0-14 the KITTI 00
poses advance a constant 0.860 m/frame, a fill-in; every registration finds the car speeding
up from about 0.69 m/frame, so the drift against the poses measures mostly the poses.

Registration pair (``3d/registration``, small_gicp's test data): our ICP (map voxel 1 m,
source voxel 1.5 m, threshold 3 m) against small_gicp ICP and GICP (0.25 m downsampling,
1 m correspondence distance, one thread), from identity; error against T_target_source.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from surveyor.mapping3d.lidar_odometry import LidarOdometry
from surveyor.mapping3d.registration import align_points_to_map
from surveyor.mapping3d.voxel_downsample import voxel_downsample
from surveyor.mapping3d.voxel_hash_map import VoxelHashMap

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import write_section  # noqa: E402

SECTION = "## 3D LiDAR odometry (bench-lidar-odometry)"


def read_kitti(d: Path) -> tuple[list[np.ndarray], np.ndarray]:
    scans = [
        np.fromfile(d / f"{i:06d}.bin", dtype=np.float32).reshape(-1, 4)[:, :3].astype(float)
        for i in range(6)
    ]
    rows = np.loadtxt(d / "poses_velo_frames000000-000005.DERIVED.txt").reshape(-1, 3, 4)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3] = rows
    return scans, poses


def read_ply_xyz(path: Path) -> np.ndarray:
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    n = int(next(h for h in header if h.startswith("element vertex")).split()[2])
    k = sum(h.startswith("property float") for h in header)
    return np.frombuffer(data, "<f4", n * k, end).reshape(n, k)[:, :3].astype(float)


def rotation_deg(m: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(m[:3, :3]) - 1) / 2, -1, 1))))


def run_ours(scans: list[np.ndarray]) -> np.ndarray:
    odo = LidarOdometry()
    return np.array([odo.register_frame(s) for s in scans])


def run_kiss(scans: list[np.ndarray]) -> np.ndarray:
    from kiss_icp.config.parser import KISSConfig
    from kiss_icp.kiss_icp import KissICP

    config = KISSConfig()
    config.mapping.voxel_size = config.data.max_range / 100.0
    config.registration.max_num_threads = 1
    k = KissICP(config)
    out = []
    for s in scans:
        k.register_frame(s, np.zeros(0))
        out.append(k.last_pose.copy())
    return np.array(out)


def trajectory_figures(est: np.ndarray, truth: np.ndarray) -> dict:
    steps = np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1)
    rel = [np.linalg.solve(est[i - 1], est[i]) for i in range(1, len(est))]
    rel_gt = [np.linalg.solve(truth[i - 1], truth[i]) for i in range(1, len(truth))]
    err = [np.linalg.solve(g, e) for g, e in zip(rel_gt, rel, strict=True)]
    end = np.linalg.solve(truth[-1], est[-1])
    return {
        "drift_pct": float(100 * np.linalg.norm(est[-1, :3, 3] - truth[-1, :3, 3]) / steps.sum()),
        "end_rotation_error_deg": rotation_deg(end),
        "rpe_trans_cm": [float(100 * np.linalg.norm(e[:3, 3])) for e in err],
        "rpe_rot_deg": [rotation_deg(e) for e in err],
        "step_m": [float(np.linalg.norm(r[:3, 3])) for r in rel],
        "path_m": float(steps.sum()),
    }


def best_rate(
    fn: Callable[[list[np.ndarray]], np.ndarray], scans: list[np.ndarray], repeat: int
) -> float:
    fn(scans[:2])  # warm-up: numba compiles (or loads its cache) on the first call
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(scans)
        best = min(best, time.perf_counter() - t)
    return len(scans) / best


def gicp_steps(scans: list[np.ndarray]) -> list[float]:
    """Per-frame step (m) of small_gicp's GICP, each sweep against the one before: a third
    opinion on how far the car moved, independent of both odometries."""
    import small_gicp

    return [
        float(np.linalg.norm(small_gicp.align(a, b, num_threads=1).T_target_source[:3, 3]))
        for a, b in zip(scans[:-1], scans[1:], strict=True)
    ]


def kitti(data: Path, repeat: int) -> dict:
    scans, truth = read_kitti(data / "3d" / "kitti")
    ours, kiss = run_ours(scans), run_kiss(scans)
    return {
        "ours": {
            **trajectory_figures(ours, truth),
            "scans_per_s": best_rate(run_ours, scans, repeat),
        },
        "kiss_icp": {
            **trajectory_figures(kiss, truth),
            "scans_per_s": best_rate(run_kiss, scans, repeat),
        },
        "ground_truth_step_m": trajectory_figures(truth, truth)["step_m"],
        "gicp_scan_to_scan_step_m": gicp_steps(scans),
        "ours_vs_kiss_end_pct": float(
            100
            * np.linalg.norm(ours[-1, :3, 3] - kiss[-1, :3, 3])
            / trajectory_figures(truth, truth)["path_m"]
        ),
    }


def registration_pair(data: Path) -> dict:
    import small_gicp

    d = data / "3d" / "registration"
    source, target = read_ply_xyz(d / "source.ply"), read_ply_xyz(d / "target.ply")
    truth = np.loadtxt(d / "T_target_source.txt")

    def score(pose: np.ndarray, seconds: float) -> dict:
        e = np.linalg.solve(truth, pose)
        return {"trans_mm": float(1000 * np.linalg.norm(e[:3, 3])), "rot_deg": rotation_deg(e),
                "ms": 1000 * seconds}  # fmt: skip

    def ours() -> np.ndarray:
        m = VoxelHashMap(1.0, 20)
        m.add_points(voxel_downsample(target, 0.5))
        return align_points_to_map(voxel_downsample(source, 1.5), m, np.eye(4), 3.0, 1 / 9).pose

    out = {}
    for name, fn in {
        "ours (point-to-point, Geman-McClure)": ours,
        "small_gicp ICP": lambda: (
            small_gicp.align(target, source, registration_type="ICP", num_threads=1).T_target_source
        ),
        "small_gicp GICP": lambda: (
            small_gicp.align(
                target, source, registration_type="GICP", num_threads=1
            ).T_target_source
        ),
    }.items():
        fn()  # warm-up
        t = time.perf_counter()
        pose = fn()
        out[name] = score(pose, time.perf_counter() - t)
    return out


def downsample_timing(data: Path) -> dict:
    """Our voxel downsampling against kiss-icp's and small_gicp's on one KITTI sweep (ms)."""
    import small_gicp
    from kiss_icp.voxelization import voxel_down_sample

    pts = read_kitti(data / "3d" / "kitti")[0][0]
    fns = {
        "ours": lambda: voxel_downsample(pts, 0.5),
        "kiss_icp": lambda: voxel_down_sample(pts, 0.5),
        "small_gicp": lambda: small_gicp.voxelgrid_sampling(pts, 0.5, num_threads=1),
    }
    out = {}
    for name, fn in fns.items():
        fn()
        t = time.perf_counter()
        for _ in range(5):
            fn()
        out[name] = 1000 * (time.perf_counter() - t) / 5
    return out


def run(data: Path = Path("../shared/data"), repeat: int = 3) -> dict:
    """Every figure of this benchmark, printed as it is measured."""
    load = os.getloadavg()[0]
    res = {"load_average_start": load, "kitti": kitti(data, repeat)}
    res["registration_pair"] = registration_pair(data)
    res["downsample_ms"] = downsample_timing(data)
    res["load_average_end"] = os.getloadavg()[0]
    _print(res)
    return res


def _print(res: dict) -> None:
    k = res["kitti"]
    print(f"load average {res['load_average_start']:.1f} -> {res['load_average_end']:.1f}")
    print(f"KITTI 00 frames 0-5, {k['ours']['path_m']:.2f} m of ground-truth path")
    print("| odometry | drift (% of path) | end rotation error (°) | scans/s |")
    print("|---|---:|---:|---:|")
    for name in ("ours", "kiss_icp"):
        r = k[name]
        print(f"| {name} | {r['drift_pct']:.2f} | {r['end_rotation_error_deg']:.3f} | "
              f"{r['scans_per_s']:.1f} |")  # fmt: skip
    print(f"end point, ours against kiss-icp: {k['ours_vs_kiss_end_pct']:.2f} % of the path")
    print("| frame | GT step (m) | ours step | kiss step | GICP step | ours RPE (cm / °) "
          "| kiss RPE (cm / °) |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|")
    o, q = k["ours"], k["kiss_icp"]
    for i, g in enumerate(k["ground_truth_step_m"]):
        print(f"| {i + 1} | {g:.3f} | {o['step_m'][i]:.3f} | {q['step_m'][i]:.3f} | "
              f"{k['gicp_scan_to_scan_step_m'][i]:.3f} | "
              f"{o['rpe_trans_cm'][i]:.1f} / {o['rpe_rot_deg'][i]:.3f} | "
              f"{q['rpe_trans_cm'][i]:.1f} / {q['rpe_rot_deg'][i]:.3f} |")  # fmt: skip
    print("Registration pair (error against T_target_source, time for one alignment)")
    print("| method | translation (mm) | rotation (°) | time (ms) |")
    print("|---|---:|---:|---:|")
    for name, r in res["registration_pair"].items():
        print(f"| {name} | {r['trans_mm']:.1f} | {r['rot_deg']:.3f} | {r['ms']:.0f} |")
    ds = ", ".join(f"{n} {ms:.1f}" for n, ms in res["downsample_ms"].items())
    print(f"voxel downsampling of one KITTI sweep at 0.5 m (ms): {ds}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        res = run(args.data, args.repeat)
    text = buf.getvalue()
    print(text, end="")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    if not args.no_write:
        head = (
            "Command: `make bench-lidar-odometry` (`.venv/bin/python "
            "benchmarks/bench_lidar_odometry.py --data ../shared/data`); "
            f"{time.strftime('%Y-%m-%d')}, 2 cores shared with other jobs. Ours: "
            "`LidarOdometry()` defaults; kiss-icp 1.3 defaults (voxel max_range / 100, 1 thread);"
            " the KITTI poses are `poses_velo_frames000000-000005.DERIVED.txt`.\n\n"
        )
        out: list[str] = []
        for ln in text.splitlines():  # tables set off by blank lines, text lines kept apart
            table = ln.startswith("|")
            if out and table != out[-1].startswith("|"):
                out.append("")
            out.append(ln)
        body = "\n".join(out)
        write_section(SECTION, head + body)


if __name__ == "__main__":
    main()
