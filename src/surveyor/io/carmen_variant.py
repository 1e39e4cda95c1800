"""Variants of a CARMEN log with FLASER lines: the same scans and PARAMs with other odometry or
stamps, written as a CARMEN log again (the format other SLAM tools read too).

A corrected log's FLASER poses are the truth of its scans; replacing its odometry with a
corrupted replay of that truth (``sim.odometry_corruption``) makes a SLAM input with a known
answer. Stamps can be zeroed to reproduce public logs whose stamps were all written as 0.
"""

from __future__ import annotations

import gzip
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _open(path: Path, mode: str) -> IO[str]:
    if path.suffix == ".gz":
        return gzip.open(path, mode + "t", encoding="ascii", errors="replace")
    return path.open(mode, encoding="ascii", errors="replace")


def _flaser_lines(path: Path) -> Iterator[tuple[str, list[str]]]:
    with _open(path, "r") as f:
        for line in f:
            tok = line.split()
            if tok:
                yield line, tok


def _flaser_tail(tok: list[str]) -> tuple[list[str], list[str]] | None:
    """A well-formed FLASER line's (ranges part, tail) tokens; None for any other line."""
    if tok[0] != "FLASER" or len(tok) < 2 or not tok[1].isdigit():
        return None
    n = int(tok[1])
    if len(tok) != n + 11:
        return None
    return tok[: n + 2], tok[n + 2 :]


def read_flaser_poses(path: str | Path) -> tuple[Array, Array]:
    """Stamps (logger time, s) and laser poses ``(N, 3)`` of the log's well-formed FLASER lines."""
    stamps: list[float] = []
    poses: list[list[float]] = []
    for _line, tok in _flaser_lines(Path(path)):
        parts = _flaser_tail(tok)
        if parts is None:
            continue
        tail = parts[1]
        try:
            poses.append([float(v) for v in tail[0:3]])
            stamps.append(float(tail[8]))
        except ValueError:
            continue
    return np.asarray(stamps, dtype=np.float64), np.asarray(poses, dtype=np.float64).reshape(-1, 3)


def _pose_tokens(pose: Array) -> list[str]:
    return [f"{pose[0]:.6f}", f"{pose[1]:.6f}", f"{pose[2]:.6f}"]


def write_carmen_variant(
    src: str | Path,
    dst: str | Path,
    odometry: Array | None = None,
    zero_stamps: bool = False,
) -> int:
    """Write ``src`` to ``dst`` with each FLASER's poses set to ``odometry`` (one row per
    well-formed FLASER line, in file order) and one ODOM line of that pose beside it; the
    original ODOM lines are left out then. PARAM lines are kept. ``zero_stamps`` writes every
    stamp as 0. Returns the FLASER lines written.
    """
    src, dst = Path(src), Path(dst)
    written = 0
    with _open(dst, "w") as out:
        for line, tok in _flaser_lines(src):
            if tok[0] == "PARAM":
                out.write(line if line.endswith("\n") else line + "\n")
                continue
            if tok[0] == "ODOM" and (odometry is not None or zero_stamps):
                if odometry is not None:
                    continue
                out.write(" ".join([*tok[:7], "0", tok[8], "0"]) + "\n")
                continue
            parts = _flaser_tail(tok)
            if parts is None:
                continue
            head, tail = parts
            if odometry is not None:
                if written >= len(odometry):
                    raise ValueError(f"{src}: more FLASER lines than the {len(odometry)} poses")
                pose = _pose_tokens(odometry[written])
                tail = [*pose, *pose, *tail[6:]]
            if zero_stamps:
                tail = [*tail[:6], "0", tail[7], "0"]
            out.write(" ".join([*head, *tail]) + "\n")
            if odometry is not None:
                out.write(" ".join(["ODOM", *tail[3:6], "0", "0", "0", *tail[6:9]]) + "\n")
            written += 1
    return written
