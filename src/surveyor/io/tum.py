"""TUM (``t x y z qx qy qz qw``) and KITTI (12 numbers: row-major 3x4 ``[R|t]``) trajectories.

Readers skip and count bad rows (wrong column count, non-numeric, NaN/inf, zero quaternion)
in a ``ReadReport``, or raise ``InputError`` on the first one with ``strict=True``. Comment
(``#``) and blank lines are ignored; commas count as separators. Rows keep the file order
(they are not sorted).
Writers print every number with Python's shortest round-trip repr, so write → read is exact.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.io.read_report import ReadReport


def _text_lines(path: Path) -> Iterator[tuple[int, str]]:
    """Non-blank, non-comment lines with their 1-based line numbers."""
    try:
        with path.open("r", encoding="utf-8", errors="replace") as f:
            for n, line in enumerate(f, start=1):
                text = line.strip()
                if text and not text.startswith("#"):
                    yield n, text
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e}") from e


def _numeric_rows(
    path: Path,
    ncols: int,
    what: str,
    report: ReadReport,
    strict: bool,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], int]:
    """Rows of numbers, their data-row indices and line numbers, and the number of data rows.

    Bad rows are skipped (and counted) or raise with ``strict``.
    """
    rows: list[list[float]] = []
    kept: list[int] = []
    lines: list[int] = []
    total = 0

    def bad(reason: str, n: int, detail: str = "") -> None:
        if strict:
            raise InputError(str(path), reason + (f" ({detail})" if detail else ""), f"line {n}")
        report.skip(reason, f"line {n}", detail)

    for n, text in _text_lines(path):
        total += 1
        parts = text.replace(",", " ").split()
        if len(parts) != ncols:
            bad(f"{what} row without {ncols} numbers", n, f"{len(parts)} found")
            continue
        try:
            vals = [float(v) for v in parts]
        except ValueError:
            bad(f"{what} row that is not numeric", n, text[:40])
            continue
        if not all(np.isfinite(vals)):
            bad(f"{what} row with NaN/inf", n)
            continue
        rows.append(vals)
        kept.append(total - 1)
        lines.append(n)
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, ncols)
    return arr, np.asarray(kept, dtype=np.int64), np.asarray(lines, dtype=np.int64), total


def read_tum(
    path: str | Path, report: ReadReport | None = None, *, strict: bool = False
) -> Trajectory:
    """A TUM trajectory file as a ``Trajectory`` (quaternions normalised)."""
    path = Path(path)
    report = report if report is not None else ReadReport(str(path))
    a, _, lines, _ = _numeric_rows(path, 8, "TUM", report, strict)
    zero = np.linalg.norm(a[:, 4:8], axis=1) < 1e-12
    for n in lines[zero]:
        if strict:
            raise InputError(str(path), "TUM row with a zero quaternion", f"line {n}")
        report.skip("TUM row with a zero quaternion", f"line {n}")
    a = a[~zero]
    if len(a) == 0:
        raise InputError(str(path), "no poses in TUM file")
    report.read["poses"] += len(a)
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8])


def _fmt_rows(a: NDArray[np.float64]) -> str:
    return "".join(" ".join(repr(v) for v in row) + "\n" for row in a.tolist())


def write_tum(path: str | Path, traj: Trajectory, header: str | None = None) -> None:
    """Write ``t x y z qx qy qz qw`` rows; ``header`` lines are written as ``#`` comments."""
    path = Path(path)
    a = np.column_stack([traj.stamps, traj.positions, traj.quats])
    text = "".join(f"# {h}\n" for h in header.splitlines()) if header else ""
    try:
        path.write_text(text + _fmt_rows(a))
    except OSError as e:
        raise InputError(str(path), f"cannot write: {e}") from e


def read_kitti(
    path: str | Path,
    times: str | Path | None = None,
    report: ReadReport | None = None,
    *,
    strict: bool = False,
) -> Trajectory:
    """KITTI poses (one ``3x4`` row-major matrix per row), stamped by the ``times`` file.

    Without a times file the stamps are the frame indices 0, 1, 2... (as evo does). The i-th
    pose row pairs with the i-th time row; a bad pose row drops its time with it, so one
    corrupt line does not shift every later stamp.
    """
    path = Path(path)
    report = report if report is not None else ReadReport(str(path))
    a, row_index, _, total = _numeric_rows(path, 12, "KITTI", report, strict)
    if times is None:
        stamps = row_index.astype(np.float64)
    else:
        tpath = Path(times)
        t, _, _, ntimes = _numeric_rows(tpath, 1, "KITTI times", ReadReport(str(tpath)), True)
        if ntimes != total:
            raise InputError(str(tpath), f"{ntimes} times for {total} pose rows in {path.name}")
        stamps = t[row_index, 0]
    if len(a) == 0:
        raise InputError(str(path), "no poses in KITTI file")
    mats = np.tile(np.eye(4), (len(a), 1, 1))
    mats[:, :3, :4] = a.reshape(-1, 3, 4)
    report.read["poses"] += len(a)
    return Trajectory.from_matrices(stamps, mats)


def write_kitti(path: str | Path, traj: Trajectory, times: str | Path | None = None) -> None:
    """Write KITTI pose rows (and, when ``times`` is given, the matching times file)."""
    m = traj.matrices()[:, :3, :4].reshape(-1, 12)
    try:
        Path(path).write_text(_fmt_rows(m))
        if times is not None:
            Path(times).write_text(_fmt_rows(traj.stamps.reshape(-1, 1)))
    except OSError as e:
        raise InputError(str(path), f"cannot write: {e}") from e
