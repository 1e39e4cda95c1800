"""Timestamped trajectories (SE(3), with 2D conveniences) shared by io, eval and mapping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from surveyor.core import se3


@dataclass(slots=True)
class Trajectory:
    stamps: NDArray[np.float64]  # (N,)
    positions: NDArray[np.float64]  # (N, 3)
    quats: NDArray[np.float64]  # (N, 4) x y z w

    def __post_init__(self) -> None:
        self.stamps = np.asarray(self.stamps, dtype=np.float64).reshape(-1)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        self.quats = se3.quat_normalize(np.asarray(self.quats, dtype=np.float64).reshape(-1, 4))
        n = len(self.stamps)
        if len(self.positions) != n or len(self.quats) != n:
            raise ValueError("stamps, positions and quats must have the same length")

    def __len__(self) -> int:
        return len(self.stamps)

    @classmethod
    def from_se2(cls, stamps: ArrayLike, poses: ArrayLike) -> Trajectory:
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        pos = np.column_stack([p[:, :2], np.zeros(len(p))])
        return cls(np.asarray(stamps, dtype=np.float64), pos, se3.yaw_to_quat(p[:, 2]))

    @classmethod
    def from_matrices(cls, stamps: ArrayLike, mats: ArrayLike) -> Trajectory:
        t, q = se3.to_translation_quat(np.asarray(mats, dtype=np.float64))
        return cls(np.asarray(stamps, dtype=np.float64), t, q)

    def matrices(self) -> NDArray[np.float64]:
        return se3.from_translation_quat(self.positions, self.quats)

    def se2(self) -> NDArray[np.float64]:
        return np.column_stack([self.positions[:, :2], se3.quat_to_yaw(self.quats)])

    def sorted(self) -> Trajectory:
        order = np.argsort(self.stamps, kind="stable")
        return Trajectory(self.stamps[order], self.positions[order], self.quats[order])

    def subset(self, idx: ArrayLike) -> Trajectory:
        idx = np.asarray(idx)
        return Trajectory(self.stamps[idx], self.positions[idx], self.quats[idx])

    def path_length(self) -> float:
        if len(self) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())

    def at(
        self, t: ArrayLike, max_gap: float = 0.5
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Poses (N, 4, 4) at times ``t`` and a mask of those that could be answered.

        A time exactly on a row takes that row; a time between two rows less than ``max_gap``
        apart is interpolated (linear/slerp); otherwise the nearest row within 1 ms is used,
        else the time is reported missing.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        s = self.stamps
        n = len(s)
        out = np.tile(np.eye(4), (len(t), 1, 1))
        ok = np.zeros(len(t), dtype=bool)
        if n == 0:
            return out, ok
        i = np.clip(np.searchsorted(s, t, side="right") - 1, 0, n - 1)
        j = np.clip(i + 1, 0, n - 1)
        d_i = np.abs(t - s[i])
        d_j = np.abs(s[j] - t)
        near = np.where(d_j < d_i, j, i)
        exact = np.minimum(d_i, d_j) <= 1e-3
        between = (s[i] <= t) & (t <= s[j]) & (j > i) & ((s[j] - s[i]) < max_gap)
        span = np.where(j > i, s[j] - s[i], 1.0)
        alpha = np.clip((t - s[i]) / span, 0.0, 1.0)
        pi = self.positions[i] + alpha[:, None] * (self.positions[j] - self.positions[i])
        qi = se3.quat_slerp(self.quats[i], self.quats[j], alpha)
        interp = se3.from_translation_quat(pi, qi)
        nearest = se3.from_translation_quat(self.positions[near], self.quats[near])
        use_interp = between & ~exact
        out[use_interp] = interp[use_interp]
        out[exact] = nearest[exact]
        ok = exact | between
        return out, ok
