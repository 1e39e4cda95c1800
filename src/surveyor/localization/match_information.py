"""How well a scan-to-grid match pins the pose down, direction by direction.

In a corridor a scan matched against a submap fixes the position across the corridor to a
few centimetres; along it only the doors and the far end constrain it. A fused filter that gave
such a match the same covariance in every direction would become sure of the along-corridor
position without any evidence, then reject the matches that do fix it later (the same position
seen from a cross corridor). The curvature of the match cost says which direction is which: the
Gauss-Newton information ``JᵀJ`` of the grid's smoothed probability at the scan's points, with
``J`` the gradient with respect to the pose. Its inverse is the shape of the covariance; its
best-fixed direction gets the nominal match standard deviation, the others more in proportion.
"""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_matching.least_squares import interpolate


def match_information(grid: ProbabilityGrid, points: F64, pose: F64) -> F64:
    """``JᵀJ`` (3, 3) of the match cost ``Σ (1 − M(pose ∘ p))²`` at ``pose`` (grid frame)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    q = np.asarray(points, float)[:, :2]
    rx = c * q[:, 0] - s * q[:, 1]
    ry = s * q[:, 0] + c * q[:, 1]
    _, grad = interpolate(grid, np.column_stack([rx + pose[0], ry + pose[1]]))
    j = np.column_stack([grad[:, 0], grad[:, 1], -grad[:, 0] * ry + grad[:, 1] * rx])
    return j.T @ j


def match_covariance(
    information: F64,
    map_rotation: float,
    sigma_translation: float,
    sigma_rotation: float,
    max_sigma_translation: float,
) -> F64:
    """The covariance (3, 3) of a matched pose in the map frame, whose grid is turned by
    ``map_rotation`` from the map: the translation block shaped by ``information``, its
    best-fixed direction ``sigma_translation``, no direction above ``max_sigma_translation``;
    the heading ``sigma_rotation``."""
    floor = sigma_translation**2
    cov = np.diag([max_sigma_translation**2] * 2 + [sigma_rotation**2])
    try:
        shape = np.linalg.inv(information)[:2, :2]  # translation, heading marginalised
        vals, vecs = np.linalg.eigh(0.5 * (shape + shape.T))
    except np.linalg.LinAlgError:
        return cov
    if not np.all(np.isfinite(vals)) or vals[0] <= 0.0:
        return cov
    scaled = np.clip(vals * (floor / vals[0]), floor, max_sigma_translation**2)
    c, s = np.cos(map_rotation), np.sin(map_rotation)
    rot = np.array([[c, -s], [s, c]]) @ vecs
    cov[:2, :2] = rot @ np.diag(scaled) @ rot.T
    return cov
