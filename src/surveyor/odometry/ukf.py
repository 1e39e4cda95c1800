"""Planar unscented Kalman filter: the EKF's state, models and API, with sigma points instead of
Jacobians (Julier & Uhlmann; Van der Merwe's scaled sigma points).

``2n + 1`` sigma points ``x ± columns of √((n + λ) Σ)``, ``λ = α²(n + κ) − n``, are pushed
through the motion model (prediction) or the measurement model (update); means and
covariances are the weighted sums. The heading is an angle: its mean is the weighted circular
mean and its residuals are wrapped, for the state and for angle measurements alike. The
measurement update and the chi-squared gate use the same ``ν`` and ``S`` as the EKF, so the
gate counts are comparable between the two.
"""

from __future__ import annotations

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.ekf import Measurement, PlanarFilter, propagate, residual
from surveyor.odometry.fusion_config import FilterOptions, InitialStd, ProcessNoise
from surveyor.odometry.gating import ChiSquaredGate, mahalanobis2


def _sqrt_psd(a: F64) -> F64:
    """A lower-triangular square root; falls back to the symmetric eigen-root if ``a`` has
    lost definiteness to round-off."""
    try:
        return np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(0.5 * (a + a.T))
        return v * np.sqrt(np.clip(w, 0.0, None))


def _weighted_mean(points: F64, wm: F64, angles: tuple[int, ...]) -> F64:
    mean = wm @ points
    for i in angles:
        mean[i] = np.arctan2(wm @ np.sin(points[:, i]), wm @ np.cos(points[:, i]))
    return mean


class PlanarUKF(PlanarFilter):
    def __init__(
        self,
        options: FilterOptions | None = None,
        process: ProcessNoise | None = None,
        initial: InitialStd | None = None,
        gate: ChiSquaredGate | None = None,
    ) -> None:
        super().__init__(options, process, initial, gate)
        n = self.layout.n
        a, b, k = self.options.ukf_alpha, self.options.ukf_beta, self.options.ukf_kappa
        lam = a * a * (n + k) - n
        self._scale = n + lam
        if self._scale <= 0:
            raise ValueError(f"UKF: n + lambda = {self._scale} must be positive (raise kappa)")
        self.wm = np.full(2 * n + 1, 0.5 / self._scale)
        self.wc = self.wm.copy()
        self.wm[0] = lam / self._scale
        self.wc[0] = lam / self._scale + (1.0 - a * a + b)

    def sigma_points(self) -> F64:
        """``(2n + 1, n)`` sigma points of the current estimate."""
        root = _sqrt_psd(self._scale * self.p).T
        n = len(self.x)
        pts = np.empty((2 * n + 1, n))
        pts[0] = self.x
        pts[1 : n + 1] = self.x + root
        pts[n + 1 :] = self.x - root
        pts[:, 2] = (pts[:, 2] + np.pi) % (2.0 * np.pi) - np.pi  # se2.wrap_angle, inlined
        return pts

    def _predict_step(self, dt: float) -> None:
        pts = propagate(self.sigma_points(), dt, self.layout)
        x = _weighted_mean(pts, self.wm, (2,))
        d = residual(pts, x, (2,))
        self.x = x
        p = (d * self.wc[:, None]).T @ d + self._process_noise(dt)
        self.p = 0.5 * (p + p.T)

    def _correct(self, m: Measurement) -> bool:
        pts = self.sigma_points()
        zs = m.h(pts)
        zhat = _weighted_mean(zs, self.wm, m.angles)
        dz = residual(zs, zhat, m.angles)
        dx = residual(pts, self.x, (2,))
        s = (dz * self.wc[:, None]).T @ dz + m.r
        nu = residual(m.z, zhat, m.angles)
        pxz = (dx * self.wc[:, None]).T @ dz
        if len(nu) == 1:  # gyro, zero velocity: scalar arithmetic, as in the EKF
            s00 = float(s[0, 0])
            d2 = float(nu[0] * nu[0] / s00) if s00 > 0 else float("inf")
            if not self.gate.test(m.kind, d2, 1):
                return False
            k = pxz / s00
        else:
            if not self.gate.test(m.kind, mahalanobis2(nu, s), len(nu)):
                return False
            k = np.linalg.solve(s, pxz.T).T
        self.x = self.x + k @ nu
        self.x[2] = float(se2.wrap_angle(self.x[2]))
        p = self.p - k @ s @ k.T
        self.p = 0.5 * (p + p.T)
        return True
