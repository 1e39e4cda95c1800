"""A tiny synthetic room and an exact numpy ray caster for the mapping tests."""

from __future__ import annotations

import numpy as np

from surveyor.core import se2


def room_segments(shift: float = 0.025) -> np.ndarray:
    """An 8 x 6 m room with a box, a pillar and a wall stub (asymmetric, so poses are
    observable). ``shift`` moves everything off the 5 cm cell edges: 0.025 puts walls on cell
    centres, where a grid represents them without its half-cell quantisation offset."""
    s = np.array(
        [
            (0, 0, 8, 0),
            (8, 0, 8, 6),
            (8, 6, 0, 6),
            (0, 6, 0, 0),
            (5, 1, 6.5, 1),
            (6.5, 1, 6.5, 2.2),
            (6.5, 2.2, 5, 2.2),
            (5, 2.2, 5, 1),
            (1.5, 4, 2, 4),
            (2, 4, 2, 4.6),
            (2, 4.6, 1.5, 4.6),
            (1.5, 4.6, 1.5, 4),
            (3, 0, 3, 1.2),
        ],
        dtype=np.float64,
    )
    return s + shift


def cast(pose: np.ndarray, segments: np.ndarray, n: int = 360, max_range: float = 30.0):
    """Ranges (inf = no return) and beam angles (sensor frame) of a 360° scan from ``pose``."""
    ang = np.linspace(-np.pi, np.pi, n, endpoint=False)
    a = pose[2] + ang
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    p = segments[:, :2]
    e = segments[:, 2:] - segments[:, :2]
    q = p[None] - np.asarray(pose[:2])
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (q[..., 0] * e[None, :, 1] - q[..., 1] * e[None, :, 0]) / den
        u = (q[..., 0] * d[:, None, 1] - q[..., 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    r = np.where(ok, t, np.inf).min(axis=1)
    return np.where(r <= max_range, r, np.inf), ang


def scan_points(pose: np.ndarray, segments: np.ndarray, n: int = 360) -> np.ndarray:
    """``(N, 2)`` returns in the sensor frame."""
    r, ang = cast(pose, segments, n)
    m = np.isfinite(r)
    return np.stack([r[m] * np.cos(ang[m]), r[m] * np.sin(ang[m])], axis=1)


def survey_poses(num: int, seed: int = 0) -> np.ndarray:
    """Poses spread over the free middle of the room."""
    rng = np.random.default_rng(seed)
    xy = np.stack([rng.uniform(2.5, 4.5, num), rng.uniform(2.5, 3.5, num)], axis=1)
    return np.concatenate([xy, rng.uniform(-np.pi, np.pi, (num, 1))], axis=1)


def build_grid(grid, inserter, segments: np.ndarray, poses: np.ndarray) -> None:
    for p in poses:
        inserter.insert(grid, se2.transform_points(p, scan_points(p, segments)), p[:2])
