"""A Kalman filter on the map ← local correction of frozen-map localization, with a gate.

Frozen-map localization runs local SLAM in its own frame; the correction ``C`` puts a local
pose ``L`` into the map: ``P = C ∘ L``. Two things move ``C``:

- **Local SLAM drift** (prediction). Between nodes the robot's local pose picks up error in
  the robot's own frame, a random walk whose variance grows with the distance travelled and the
  angle turned. That error is mapped onto ``C`` through the Jacobian of ``C ∘ L`` at the
  robot, so heading drift turns the robot where it stands instead of swinging it about the local
  frame's origin.
- **Matches against frozen submaps** (update). Each is a measured map pose of a node. Its
  innovation passes a chi-squared gate on ``S = H Σ Hᵀ + R`` before it moves ``C``. In a
  corridor, or in front of repeated doors, the matcher finds the same walls half a metre or a
  metre further along at nearly the same score. Such a match is far outside what local SLAM's
  drift allows since the last accepted match, and the gate rejects it.

A filter that has really gone wrong would reject every later match. When enough consecutive
rejected matches, spread over some travel, agree with one another, they re-initialise the
filter (a reset, counted).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.gating import chi2_threshold, mahalanobis2


class CorrectionFilterOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    # Standard deviation of a given initial pose (m, rad): how far off a user's pose may be.
    initial_sigma_translation: float = Field(0.3, gt=0.0)
    initial_sigma_rotation: float = Field(math.radians(10.0), gt=0.0)
    # Local SLAM drift as a random walk: standard deviation after one metre of travel (m, rad),
    # and after one radian of turning (rad). Variances add up with the distance and the angle.
    drift_translation: float = Field(0.05, gt=0.0)
    drift_rotation: float = Field(math.radians(1.0), gt=0.0)
    drift_rotation_per_radian: float = Field(math.radians(1.0), ge=0.0)
    # Standard deviation of one frozen-submap match's pose (m, rad) in its best-fixed
    # direction; along a corridor it is larger, in proportion to the match's curvature
    # (:mod:`surveyor.localization.match_information`), but at most the maximum.
    match_sigma_translation: float = Field(0.05, gt=0.0)
    match_max_sigma_translation: float = Field(2.0, gt=0.0)
    match_sigma_rotation: float = Field(math.radians(1.0), gt=0.0)
    # A match whose innovation is beyond this chi-squared quantile (3 dof) is rejected.
    gate_probability: float = Field(0.99, gt=0.0, lt=1.0)
    # Re-initialise after this many consecutive rejected matches that agree with one another
    # (each within the gate of their common fit) over at least reset_min_travel metres.
    reset_after_rejections: int = Field(10, ge=2)
    reset_min_travel: float = Field(5.0, ge=0.0)


def pose_jacobian(correction: F64, local: F64) -> F64:
    """∂(C ∘ L)/∂C for the additive parameters (x, y, θ) of ``C``."""
    c, s = math.cos(correction[2]), math.sin(correction[2])
    rx = c * local[0] - s * local[1]
    ry = s * local[0] + c * local[1]
    return np.array([[1.0, 0.0, -ry], [0.0, 1.0, rx], [0.0, 0.0, 1.0]])


def _wrapped(d: F64) -> F64:
    out = np.array(d, dtype=float)
    out[2] = math.remainder(float(out[2]), 2 * math.pi)
    return out


class CorrectionFilter:
    def __init__(
        self,
        options: CorrectionFilterOptions,
        correction: F64,
        local: F64,
        sigma_translation: float,
        sigma_rotation: float,
    ) -> None:
        self.options = options
        self.x = np.asarray(correction, float).copy()
        self._last_local = np.asarray(local, float).copy()
        self.P = self._at_robot(np.diag([sigma_translation**2] * 2 + [sigma_rotation**2]), local)
        self.R = np.diag(
            [options.match_sigma_translation**2] * 2 + [options.match_sigma_rotation**2]
        )
        self.threshold = chi2_threshold(options.gate_probability, 3)
        self.accepted = 0
        self.rejected = 0
        self.resets = 0
        self._rejections: deque[tuple[F64, F64, F64, float]] = deque(
            maxlen=options.reset_after_rejections
        )
        self._travel = 0.0  # metres of local SLAM travel, for the reset's spread

    def _at_robot(self, robot_cov: F64, local: F64) -> F64:
        """A covariance of the robot's map pose, as a covariance of ``C`` (through H⁻¹)."""
        h_inv = np.linalg.inv(pose_jacobian(self.x, local))
        return h_inv @ robot_cov @ h_inv.T

    def predict(self, local: F64) -> None:
        """Local SLAM moved to ``local``: its drift since the last node widens ``P``."""
        delta = se2.between(self._last_local, local)
        dist = float(np.hypot(delta[0], delta[1]))
        turn = abs(float(delta[2]))
        self._last_local = np.asarray(local, float).copy()
        self._travel += dist
        o = self.options
        q_t = o.drift_translation**2 * dist
        q_r = o.drift_rotation**2 * dist + o.drift_rotation_per_radian**2 * turn
        # Isotropic in the plane, so the robot's heading does not matter for the position part.
        self.P = self.P + self._at_robot(np.diag([q_t, q_t, q_r]), local)

    def update(self, local: F64, measured: F64, covariance: F64 | None = None) -> bool:
        """Fuse a match's measured map pose of the node at ``local`` (its covariance: the
        nominal one if None); False: rejected."""
        r = self.R if covariance is None else covariance
        h = pose_jacobian(self.x, local)
        nu = _wrapped(np.asarray(measured, float) - se2.compose(self.x, local))
        s = h @ self.P @ h.T + r
        if mahalanobis2(nu, s) > self.threshold:
            self.rejected += 1
            self._rejections.append((np.asarray(local, float).copy(), measured, r, self._travel))
            self._maybe_reset(local)
            return False
        gain = self.P @ h.T @ np.linalg.inv(s)
        self.x = _wrapped(self.x + gain @ nu)
        self.P = (np.eye(3) - gain @ h) @ self.P
        self.P = 0.5 * (self.P + self.P.T)
        self.accepted += 1
        self._rejections.clear()
        return True

    def _maybe_reset(self, local: F64) -> None:
        o = self.options
        if len(self._rejections) < o.reset_after_rejections:
            return
        if self._rejections[-1][3] - self._rejections[0][3] < o.reset_min_travel:
            return
        fit = fit_correction([(r[0], r[1]) for r in self._rejections])
        for lp, mp, r, _ in self._rejections:
            nu = _wrapped(mp - se2.compose(fit, lp))
            if mahalanobis2(nu, 2.0 * r) > self.threshold:
                return
        self.x = fit
        self.P = self._at_robot(2.0 * self.R, local)
        self.resets += 1
        self._rejections.clear()

    def robot_covariance(self, local: F64) -> F64:
        """Covariance (3, 3) of the robot's map pose ``C ∘ local``."""
        h = pose_jacobian(self.x, local)
        return h @ self.P @ h.T

    def published_covariance(self, local: F64) -> F64:
        """The covariance a localization pose is published with: the filter's, plus one
        match's. Consecutive matches against the same frozen map share its errors, so the pose
        cannot be surer than one match is, however many the filter has fused as if they were
        independent."""
        return self.robot_covariance(local) + self.R


def fit_correction(pairs: list[tuple[F64, F64]]) -> F64:
    """The map ← local transform C that best maps each local pose onto its measured map pose:
    its rotation the circular mean of the measured minus local headings, its translation the
    least-squares one for that rotation."""
    local = np.array([p[0] for p in pairs])
    mapped = np.array([p[1] for p in pairs])
    dth = np.arctan2(np.sin(mapped[:, 2] - local[:, 2]), np.cos(mapped[:, 2] - local[:, 2]))
    th = math.atan2(float(np.mean(np.sin(dth))), float(np.mean(np.cos(dth))))
    c, s = math.cos(th), math.sin(th)
    rotated = np.column_stack(
        [c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]]
    )
    t = np.mean(mapped[:, :2] - rotated, axis=0)
    return np.array([t[0], t[1], th])
