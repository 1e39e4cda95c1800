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
        f"\nResults in {out.resolve()}: sim.mcap (open it in Foxglove), ground_truth.tum, "
        "odom.tum (wheel odometry; its ATE above is the drift SLAM has to remove)."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
