"""Ground-truth relation files of the Kümmerle benchmark: ``t1 t2 x y z roll pitch yaw``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surveyor.core import se3
from surveyor.core.errors import InputError
from surveyor.io.read_report import ReadReport


@dataclass(slots=True)
class Relations:
    t1: np.ndarray  # (N,)
    t2: np.ndarray  # (N,)
    motion: np.ndarray  # (N, 4, 4) true motion from pose(t1) to pose(t2), in the t1 frame

    def __len__(self) -> int:
        return len(self.t1)


def read_relations(path: str | Path, report: ReadReport | None = None) -> Relations:
    path = Path(path)
    report = report or ReadReport(str(path))
    rows: list[list[float]] = []
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(str(path), f"cannot read relations: {e}") from e
    for n, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.split()
        if len(parts) < 8:
            report.skip("relation row with fewer than 8 numbers", n)
            continue
        try:
            vals = [float(v) for v in parts[:8]]
        except ValueError:
            report.skip("relation row that is not numeric", n)
            continue
        if not np.all(np.isfinite(vals)):
            report.skip("relation row with NaN/inf", n)
            continue
        rows.append(vals)
        report.count("relations")
    if not rows:
        raise InputError(str(path), "no relations in file")
    a = np.asarray(rows)
    quats = np.stack([se3.from_rpy(r, p, y) for r, p, y in a[:, 5:8]])
    motion = se3.from_translation_quat(a[:, 2:5], quats)
    return Relations(a[:, 0], a[:, 1], motion)
