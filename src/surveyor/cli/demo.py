"""``make demo``: simulate the office world, inspect the log, score odometry against ground truth.

Runs the real sub-commands one after another, so what it shows is what a user gets.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path


def _surveyor(*args: str) -> None:
    cmd = [sys.executable, "-m", "surveyor.cli.main", *args]
    print("\n$ surveyor " + " ".join(args), flush=True)
    subprocess.run(cmd, check=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="demo_out", type=Path)
    parser.add_argument("--world", default="office")
    parser.add_argument("--seed", default="1")
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    try:
        _surveyor("sim", args.world, "-o", str(out), "--seed", args.seed)
        _surveyor("info", str(out / "sim.mcap"))
        _surveyor("map", str(out / "sim.mcap"), "-o", str(out / "map"))
        _surveyor(
            "eval",
            "ate",
            str(out / "map" / "trajectory.tum"),
            str(out / "ground_truth.tum"),
            "--align",
            "se2",
        )
        _surveyor(
            "trajectory", str(out / "sim.mcap"), "--topic", "/odom", "-o", str(out / "odom.tum")
        )
        _surveyor(
            "eval", "ate", str(out / "odom.tum"), str(out / "ground_truth.tum"), "--align", "se2"
        )
    except subprocess.CalledProcessError as e:
        print(f"demo step failed with exit code {e.returncode}", file=sys.stderr)
        return 1
    print(
        f"\nResults in {out.resolve()}:\n"
        "  map/map.png, map/map.pgm + map/map.yaml  the occupancy grid (map_server format)\n"
        "  map/trajectory.tum   the SLAM trajectory (first ATE above)\n"
        "  odom.tum             wheel odometry alone (second ATE: the drift SLAM removed)\n"
        "  sim.mcap             the simulated log (open it in Foxglove), ground_truth.tum"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
