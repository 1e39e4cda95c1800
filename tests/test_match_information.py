"""Match information: a corridor fixes the position across it, not along it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surveyor.localization.match_information import match_covariance, match_information
from surveyor.mapping.probability_grid import ProbabilityGrid, probability_to_value
from surveyor.mapping.range_insertion import RangeDataInserter
from tests.room_scans import build_grid, room_segments, scan_points

RES = 0.05


def _corridor() -> np.ndarray:
    """Two 30 m walls 2 m apart, along x."""
    return np.array([(-15.0, 0.0, 15.0, 0.0), (-15.0, 2.0, 15.0, 2.0)]) + 0.025


def _grid(segments: np.ndarray, poses: np.ndarray, centre) -> ProbabilityGrid:
    g = ProbabilityGrid.centered(RES, np.asarray(centre, float), 200)
    build_grid(g, RangeDataInserter(), segments, poses)
    return g


def _sigmas(cov: np.ndarray) -> np.ndarray:
    return np.sqrt(np.linalg.eigvalsh(cov[:2, :2]))


def _corridor_grid() -> ProbabilityGrid:
    """Cells of the corridor: its walls occupied (0.9), between them free (0.1)."""
    xs = np.arange(-300, 300)
    ys = np.arange(-20, 60)
    p = np.full((len(ys), len(xs)), 0.5)
    centre_y = (ys + 0.5) * RES
    p[(centre_y > 0.0) & (centre_y < 2.0)] = 0.1
    p[np.isclose(centre_y, 0.025) | np.isclose(centre_y, 2.025)] = 0.9
    values = probability_to_value(p).astype(np.uint16)
    return ProbabilityGrid(RES, (xs[0] * RES, ys[0] * RES), values=values)


def test_corridor_is_uncertain_along_it():
    segs = _corridor()
    g = _corridor_grid()
    pose = np.array([0.4, 1.0, 0.0])
    # Within 4 m only: a scan in a corridor sees its walls, not its far ends.
    pts = scan_points(pose, segs)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < 4.0]
    info = match_information(g, pts, pose)
    cov = match_covariance(info, 0.0, 0.05, math.radians(1.0), 2.0)
    along, across = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
    assert across == pytest.approx(0.05, rel=0.05)
    assert along > 10 * across


def test_room_is_fixed_in_every_direction():
    segs = room_segments()
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.uniform(2.5, 4.5, 20), rng.uniform(2.5, 3.5, 20), np.zeros(20)])
    g = _grid(segs, poses, (4.0, 3.0))
    pose = np.array([3.6, 2.9, 0.2])
    cov = match_covariance(
        match_information(g, scan_points(pose, segs), pose), 0.0, 0.05, math.radians(1.0), 2.0
    )
    lo, hi = _sigmas(cov)
    assert lo == pytest.approx(0.05, rel=0.05)
    assert hi < 3 * lo


def test_map_rotation_turns_the_uncertain_direction():
    info = np.diag([1.0, 400.0, 100.0])  # weak along the grid's x
    cov = match_covariance(info, math.pi / 2, 0.05, math.radians(1.0), 2.0)
    assert cov[1, 1] > 50 * cov[0, 0]  # the grid's x is the map's y


def test_singular_information_gives_the_maximum():
    cov = match_covariance(np.zeros((3, 3)), 0.0, 0.05, math.radians(1.0), 2.0)
    assert np.allclose(np.sqrt(np.diag(cov)[:2]), 2.0)
