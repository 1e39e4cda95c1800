"""What several benchmarks share: the machine's load, and a `surveyor` command run and timed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

SURVEYOR = str(Path(sys.executable).with_name("surveyor"))


def load_average() -> str:
    """The 1-minute load average, for a benchmark's Date line."""
    return f"{os.getloadavg()[0]:.1f}"


def run_surveyor(*args: str) -> tuple[str, float]:
    """``surveyor ARGS``: its stdout and wall seconds; stops the benchmark when it fails."""
    t0 = time.perf_counter()
    done = subprocess.run([SURVEYOR, *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"surveyor {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout, time.perf_counter() - t0
