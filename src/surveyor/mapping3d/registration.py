"""Point-to-point ICP of a frame against the voxel hash map, with a Geman-McClure kernel.

Each iteration transforms the source points by the current estimate, pairs each with its
nearest map point within ``max_correspondence_distance``, and solves one Gauss-Newton step of
the robust least squares ``sum rho(|T p - q|)`` for a left increment ``T <- exp(dx) T``. The
Geman-McClure weight ``c^2 / (c + r^2)^2`` (c the kernel scale, in m^2 like r^2) fades out
pairs much farther than ``sqrt(c)`` instead of cutting them at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from surveyor.mapping3d.se3_kernels import se3_exp
from surveyor.mapping3d.voxel_hash_map import VoxelHashMap, nearest_in_map


@dataclass(frozen=True)
class RegistrationResult:
    """An ICP run: the pose found, the iterations it took, and the pairs of the last one."""

    pose: np.ndarray  # (4, 4) map <- source
    iterations: int
    correspondences: int
    converged: bool


@njit(cache=True)
def _normal_equations(
    src: np.ndarray,
    pose: np.ndarray,
    max_dist: float,
    kernel: float,
    inv_size: float,
    keys: np.ndarray,
    values: np.ndarray,
    slots: np.ndarray,
    counts: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """JᵀWJ (6x6), JᵀWr (6) and the pair count of ``src`` posed by ``pose`` against the map."""
    h = np.zeros((6, 6))
    g = np.zeros(6)
    pairs = 0
    jac = np.zeros((3, 6))
    jac[0, 0] = jac[1, 1] = jac[2, 2] = 1.0
    p = np.empty(3)
    for n in range(src.shape[0]):
        x, y, z = src[n, 0], src[n, 1], src[n, 2]
        p[0] = pose[0, 0] * x + pose[0, 1] * y + pose[0, 2] * z + pose[0, 3]
        p[1] = pose[1, 0] * x + pose[1, 1] * y + pose[1, 2] * z + pose[1, 3]
        p[2] = pose[2, 0] * x + pose[2, 1] * y + pose[2, 2] * z + pose[2, 3]
        s, m, d2 = nearest_in_map(p, max_dist, inv_size, keys, values, slots, counts)
        if s < 0:
            continue
        res = p - slots[s, m]
        w = kernel * kernel / ((kernel + d2) * (kernel + d2))
        # d(exp(dx) p)/d(dx) at 0 = [I | -[p]x]
        jac[0, 4], jac[0, 5] = p[2], -p[1]
        jac[1, 3], jac[1, 5] = -p[2], p[0]
        jac[2, 3], jac[2, 4] = p[1], -p[0]
        for a in range(6):
            ga = jac[0, a] * res[0] + jac[1, a] * res[1] + jac[2, a] * res[2]
            g[a] += w * ga
            for b in range(a, 6):
                h[a, b] += w * (
                    jac[0, a] * jac[0, b] + jac[1, a] * jac[1, b] + jac[2, a] * jac[2, b]
                )
        pairs += 1
    for a in range(6):
        for b in range(a):
            h[a, b] = h[b, a]
    return h, g, pairs


@njit(cache=True)
def _icp(
    src: np.ndarray,
    init: np.ndarray,
    max_dist: float,
    kernel: float,
    max_iter: int,
    eps: float,
    inv_size: float,
    keys: np.ndarray,
    values: np.ndarray,
    slots: np.ndarray,
    counts: np.ndarray,
) -> tuple[np.ndarray, int, int, bool]:
    pose = init.copy()
    pairs = 0
    for it in range(max_iter):
        h, g, pairs = _normal_equations(
            src, pose, max_dist, kernel, inv_size, keys, values, slots, counts
        )
        if pairs < 6:
            return pose, it + 1, pairs, False
        dx = -np.linalg.solve(h + 1e-9 * np.eye(6), g)
        pose = se3_exp(dx) @ pose
        if np.sqrt(np.sum(dx * dx)) < eps:
            return pose, it + 1, pairs, True
    return pose, max_iter, pairs, False


def align_points_to_map(
    source: np.ndarray,
    voxel_map: VoxelHashMap,
    initial_guess: np.ndarray,
    max_correspondence_distance: float,
    kernel_scale: float,
    max_iterations: int = 500,
    convergence: float = 1e-4,
) -> RegistrationResult:
    """ICP of ``source`` (N, 3, sensor frame) to ``voxel_map`` from ``initial_guess`` (4x4).

    ``kernel_scale`` is c of the Geman-McClure weight (m², compared with squared residuals);
    iteration stops when the increment's norm falls under ``convergence``.
    """
    if voxel_map.empty or len(source) == 0:
        return RegistrationResult(np.array(initial_guess, dtype=np.float64), 0, 0, False)
    pose, iters, pairs, ok = _icp(
        np.ascontiguousarray(source, dtype=np.float64),
        np.ascontiguousarray(initial_guess, dtype=np.float64),
        float(max_correspondence_distance), float(kernel_scale), int(max_iterations),
        float(convergence), voxel_map.inv_size, voxel_map.keys, voxel_map.values,
        voxel_map.slots, voxel_map.counts,
    )  # fmt: skip
    return RegistrationResult(pose, int(iters), int(pairs), bool(ok))
