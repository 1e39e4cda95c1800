"""Planar extended Kalman filter for wheel odometry + IMU (+ GPS / absolute poses).

Seed 002 §3.1.1, Eq. 3.4-3.5: predict ``μ̄ = g(μ, Δt)``, ``Σ̄ = G Σ Gᵀ + R``; correct with
``K = Σ̄ Hᵀ (H Σ̄ Hᵀ + Q)⁻¹``, ``μ = μ̄ + K (z − h(μ̄))``, ``Σ = (I − K H) Σ̄``. The seed writes the
linear form ``A μ + B u`` / ``C μ``; the motion here is nonlinear, so ``A`` and ``C`` are the
Jacobians ``G`` and ``H`` at the estimate (the standard EKF), and the covariance update is the
Joseph form ``(I − K H) Σ̄ (I − K H)ᵀ + K Q Kᵀ``, which stays symmetric positive definite.
(The seed names process noise ``R`` and measurement noise ``Q``; the code uses ``Q`` and ``R``
the other, more common way round.)

State ``(x, y, θ, v, ω)`` with optional longitudinal acceleration ``a`` and gyro bias ``b``.
Motion: constant velocity and turn rate (constant acceleration when ``a`` is estimated),
integrated by the midpoint rule of seed 002 Eq. 3.2. Measurements (each passes the chi-squared
gate of :mod:`surveyor.odometry.gating` first, rejections counted per type):

============== ============================ =====================================
kind           z                            h(x)
============== ============================ =====================================
wheel          (v, ω) or (v,)               (v, ω)
wheel_delta    pose delta over Δt           → (v, ω) as ``wheel``
imu_yaw_rate   gyro about the up axis       ω + b
zero_velocity  0 (a stationary robot)       ω
imu_yaw        orientation yaw              θ (+ offset fixed at the first one)
gps            antenna east/north           (x, y) + R(θ)·lever arm
pose           (x, y, θ) from SLAM / AMCL   (x, y, θ)
============== ============================ =====================================

:class:`PlanarFilter` holds what the EKF and the UKF (:mod:`surveyor.odometry.ukf`) share: the
state layout, the models (vectorised over rows so the UKF can push sigma points through them)
and the measurement API; the subclasses implement one prediction step and one update.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.fusion_config import FilterOptions, InitialStd, ProcessNoise
from surveyor.odometry.gating import ChiSquaredGate, mahalanobis2

MeasurementFn = Callable[[F64], F64]  # (m, n) states -> (m, k) predicted measurements


@dataclass(frozen=True, slots=True)
class StateLayout:
    """Indices of the state vector; ``a`` and ``b`` are ``None`` when not estimated."""

    accel: bool = False
    gyro_bias: bool = False

    X = 0
    Y = 1
    TH = 2
    V = 3
    W = 4

    @property
    def a(self) -> int | None:
        return 5 if self.accel else None

    @property
    def b(self) -> int | None:
        return 5 + int(self.accel) if self.gyro_bias else None

    @property
    def n(self) -> int:
        return 5 + int(self.accel) + int(self.gyro_bias)


def propagate(states: F64, dt: float, layout: StateLayout) -> F64:
    """The motion model on rows of states ``(m, n)``: midpoint rule (seed 002 Eq. 3.2)."""
    x = states
    out = x.copy()
    th, v, w = x[:, 2], x[:, 3], x[:, 4]
    d = v * dt
    ia = layout.a
    if ia is not None:
        d = d + 0.5 * x[:, ia] * dt * dt
        out[:, 3] = v + x[:, ia] * dt
    mid = th + 0.5 * w * dt
    out[:, 0] = x[:, 0] + d * np.cos(mid)
    out[:, 1] = x[:, 1] + d * np.sin(mid)
    out[:, 2] = se2.wrap_angle(th + w * dt)
    return out


def propagate_jacobian(state: F64, dt: float, layout: StateLayout) -> F64:
    """∂propagate/∂x at one state ``(n,)``."""
    n = layout.n
    g = np.eye(n)
    th, v, w = state[2], state[3], state[4]
    ia = layout.a
    d = v * dt + (0.5 * state[ia] * dt * dt if ia is not None else 0.0)
    mid = th + 0.5 * w * dt
    c, s = math.cos(mid), math.sin(mid)
    g[0, 2] = -d * s
    g[1, 2] = d * c
    g[0, 3] = dt * c
    g[1, 3] = dt * s
    g[0, 4] = -0.5 * dt * d * s
    g[1, 4] = 0.5 * dt * d * c
    g[2, 4] = dt
    if ia is not None:
        g[0, ia] = 0.5 * dt * dt * c
        g[1, ia] = 0.5 * dt * dt * s
        g[3, ia] = dt
    return g


def process_noise_diag(noise: ProcessNoise, layout: StateLayout) -> F64:
    """Variances per second of each state (white-noise densities squared)."""
    q = [noise.position, noise.position, noise.heading, noise.velocity, noise.yaw_rate]
    if layout.accel:
        q.append(noise.accel)
    if layout.gyro_bias:
        q.append(noise.gyro_bias)
    return np.asarray(q, dtype=np.float64) ** 2


def initial_covariance(std: InitialStd, layout: StateLayout) -> F64:
    s = [std.position, std.position, std.heading, std.velocity, std.yaw_rate]
    if layout.accel:
        s.append(std.accel)
    if layout.gyro_bias:
        s.append(std.gyro_bias)
    return np.diag(np.asarray(s, dtype=np.float64) ** 2)


@dataclass(frozen=True, slots=True)
class Measurement:
    """One measurement model: ``z``, noise ``R``, ``h`` on state rows, its Jacobian at a state,
    and which components of ``z`` are angles (their residuals are wrapped)."""

    kind: str
    z: F64
    r: F64
    h: MeasurementFn
    jacobian: Callable[[F64], F64]
    angles: tuple[int, ...] = ()


def _select(idx: list[int], n: int) -> tuple[MeasurementFn, Callable[[F64], F64]]:
    jac = np.zeros((len(idx), n))
    jac[np.arange(len(idx)), idx] = 1.0
    return (lambda xs: xs[:, idx]), (lambda _x: jac)


def residual(z: F64, zhat: F64, angles: tuple[int, ...]) -> F64:
    """``z − ẑ`` with angle components wrapped to [-π, π). Broadcasts over rows of ``ẑ``."""
    d = z - zhat
    if angles:
        d[..., list(angles)] = se2.wrap_angle(d[..., list(angles)])
    return d


def _as_cov(r: ArrayLike | float, k: int) -> F64:
    a = np.asarray(r, dtype=np.float64)
    if a.ndim == 0:
        return np.eye(k) * float(a) ** 2  # a scalar is a standard deviation
    if a.ndim == 1:
        return np.diag(a**2)  # per-component standard deviations
    return a.reshape(k, k)  # a covariance matrix


class PlanarFilter(ABC):
    """The shared state and measurement API of the planar EKF and UKF."""

    def __init__(
        self,
        options: FilterOptions | None = None,
        process: ProcessNoise | None = None,
        initial: InitialStd | None = None,
        gate: ChiSquaredGate | None = None,
    ) -> None:
        self.options = options or FilterOptions()
        self.layout = StateLayout(self.options.estimate_accel, self.options.estimate_gyro_bias)
        self.q_diag = process_noise_diag(process or ProcessNoise(), self.layout)
        self._initial = initial or InitialStd()
        self.gate = gate or ChiSquaredGate()
        n = self.layout.n
        self.x = np.zeros(n)
        self.p = initial_covariance(self._initial, self.layout)
        self._eye = np.eye(n)
        self.time: float | None = None
        self.late = 0  # measurements older than the filter time (fused at the filter time)
        self.yaw_offset: float | None = None  # orientation-yaw reference, set by the first

    # --- state ---------------------------------------------------------------------------------

    @property
    def initialized(self) -> bool:
        return self.time is not None

    @property
    def pose(self) -> F64:
        return self.x[:3].copy()

    @property
    def pose_covariance(self) -> F64:
        return self.p[:3, :3].copy()

    @property
    def gyro_bias(self) -> float:
        b = self.layout.b
        return float(self.x[b]) if b is not None else 0.0

    def initialize(
        self,
        t: float,
        pose: ArrayLike,
        pose_cov: ArrayLike | None = None,
        velocity: tuple[float, float] | None = None,
    ) -> None:
        """Start (or restart) at ``pose`` at time ``t``; the other states keep their values."""
        self.x[:3] = np.asarray(pose, dtype=np.float64).reshape(3)
        self.x[2] = float(se2.wrap_angle(self.x[2]))
        if velocity is not None:
            self.x[3], self.x[4] = velocity
        if pose_cov is not None:
            c = np.asarray(pose_cov, dtype=np.float64).reshape(3, 3)
            self.p[:3, :] = 0.0
            self.p[:, :3] = 0.0
            self.p[:3, :3] = c
        self.time = float(t)

    def forget_velocity(self, std_v: float, std_w: float) -> None:
        """Make ``v`` and ``ω`` unknown (variances ``std²``, uncorrelated with the rest).

        For readings that are the mean velocity over the coming interval: the random-walk
        velocity model ties the velocity to the pose it has been integrated into, so fusing a
        new interval's velocity would also shift the pose reached at the interval's start.
        """
        for i, std in ((3, std_v), (4, std_w)):
            self.p[i, :] = 0.0
            self.p[:, i] = 0.0
            self.p[i, i] = std * std

    # --- prediction ----------------------------------------------------------------------------

    def predict(self, t: float) -> None:
        """Move the state to time ``t`` in steps of at most ``options.max_step``."""
        if self.time is None:
            self.time = float(t)
            return
        dt = t - self.time
        if dt <= 0.0:
            if dt < 0.0:
                self.late += 1
            return
        steps = max(1, math.ceil(dt / self.options.max_step - 1e-9))
        h = dt / steps
        for _ in range(steps):
            self._predict_step(h)
        self.time = float(t)

    @abstractmethod
    def _predict_step(self, dt: float) -> None: ...

    @abstractmethod
    def _correct(self, m: Measurement) -> bool: ...

    def _process_noise(self, dt: float) -> F64:
        return np.diag(self.q_diag * dt)

    # --- measurements --------------------------------------------------------------------------

    def _apply(self, t: float, m: Measurement) -> bool:
        # ndarray.all(): np.all's dispatch wrapper costs as much as the test, per measurement
        if not (np.isfinite(m.z).all() and np.isfinite(m.r).all()):
            return False
        self.predict(t)
        return self._correct(m)

    def update_twist(
        self,
        t: float,
        v: float,
        w: float | None,
        r: ArrayLike | float,
        kind: str = "wheel",
    ) -> bool:
        """Wheel speed ``v`` (m/s) and, unless ``None``, yaw rate ``w`` (rad/s)."""
        n = self.layout.n
        if w is None:
            h, jac = _select([3], n)
            return self._apply(t, Measurement(kind, np.array([v]), _as_cov(r, 1), h, jac))
        h, jac = _select([3, 4], n)
        z = np.array([v, w], dtype=np.float64)
        return self._apply(t, Measurement(kind, z, _as_cov(r, 2), h, jac))

    def update_pose_delta(
        self,
        t: float,
        delta: ArrayLike,
        dt: float,
        r: ArrayLike | float,
        use_yaw_rate: bool = True,
    ) -> bool:
        """Relative motion ``(dx, dy, dθ)`` over the last ``dt`` s (wheel odometry poses),
        expressed in the earlier pose's frame, fused as the mean twist over the interval."""
        if dt <= 0.0:
            return False
        dx, dy, dth = (float(c) for c in np.asarray(delta, dtype=np.float64).reshape(3))
        chord = math.hypot(dx, dy)
        # an arc of length s turning dθ has chord s·sinc(dθ/2): undo it to get the distance
        s = chord / float(np.sinc(dth / (2.0 * np.pi)))
        v = math.copysign(s, dx) / dt if chord > 0 else 0.0
        w = dth / dt if use_yaw_rate else None
        return self.update_twist(t, v, w, r, kind="wheel_delta")

    def update_yaw_rate(self, t: float, w: float, std: float, kind: str = "imu_yaw_rate") -> bool:
        """Gyro yaw rate (rad/s, about the up axis): ``ω + b`` when the bias is estimated."""
        n = self.layout.n
        jac = np.zeros((1, n))
        jac[0, 4] = 1.0
        b = self.layout.b
        if b is not None:
            jac[0, b] = 1.0

        def h(xs: F64) -> F64:
            return xs[:, 4:5] + (xs[:, b : b + 1] if b is not None else 0.0)

        m = Measurement(kind, np.array([w]), _as_cov(std, 1), h, lambda _x: jac)
        return self._apply(t, m)

    def update_zero_velocity(self, t: float, std: float) -> bool:
        """A stationary robot does not turn: ``ω = 0`` (what makes the gyro bias observable)."""
        h, jac = _select([4], self.layout.n)
        m = Measurement("zero_velocity", np.zeros(1), _as_cov(std, 1), h, jac)
        return self._apply(t, m)

    def update_yaw(self, t: float, yaw: float, std: float) -> bool:
        """Orientation yaw; its reference (magnetic north, power-on) differs from the filter's
        frame, so the first one fixes a constant offset and later ones correct heading change."""
        if not math.isfinite(yaw):
            return False
        if self.yaw_offset is None:
            self.predict(t)
            self.yaw_offset = float(se2.wrap_angle(self.x[2] - yaw))
            return True
        h, jac = _select([2], self.layout.n)
        z = np.array([float(se2.wrap_angle(yaw + self.yaw_offset))])
        return self._apply(t, Measurement("imu_yaw", z, _as_cov(std, 1), h, jac, (0,)))

    def update_position(
        self,
        t: float,
        xy: ArrayLike,
        cov: ArrayLike | float,
        lever_arm: tuple[float, float] = (0.0, 0.0),
        kind: str = "gps",
    ) -> bool:
        """A position fix (m) of a point at ``lever_arm`` in base_link (the GPS antenna)."""
        n = self.layout.n
        lx, ly = lever_arm

        def h(xs: F64) -> F64:
            c, s = np.cos(xs[:, 2]), np.sin(xs[:, 2])
            return np.column_stack([xs[:, 0] + c * lx - s * ly, xs[:, 1] + s * lx + c * ly])

        def jac(x: F64) -> F64:
            c, s = math.cos(x[2]), math.sin(x[2])
            j = np.zeros((2, n))
            j[0, 0] = j[1, 1] = 1.0
            j[0, 2] = -s * lx - c * ly
            j[1, 2] = c * lx - s * ly
            return j

        z = np.asarray(xy, dtype=np.float64).reshape(2)
        return self._apply(t, Measurement(kind, z, _as_cov(cov, 2), h, jac))

    def update_pose(self, t: float, pose: ArrayLike, cov: ArrayLike, kind: str = "pose") -> bool:
        """An absolute pose ``(x, y, θ)`` (SLAM, AMCL) in the filter's frame."""
        h, jac = _select([0, 1, 2], self.layout.n)
        z = np.asarray(pose, dtype=np.float64).reshape(3).copy()
        return self._apply(t, Measurement(kind, z, _as_cov(cov, 3), h, jac, (2,)))


class PlanarEKF(PlanarFilter):
    """The extended Kalman filter (seed 002 Eq. 3.4-3.5, linearised at the estimate)."""

    def _predict_step(self, dt: float) -> None:
        g = propagate_jacobian(self.x, dt, self.layout)
        self.x = propagate(self.x[None, :], dt, self.layout)[0]
        self.p = g @ self.p @ g.T + self._process_noise(dt)

    def _correct(self, m: Measurement) -> bool:
        x = self.x
        hx = m.jacobian(x)
        nu = residual(m.z, m.h(x[None, :])[0], m.angles)
        ph = self.p @ hx.T
        s = hx @ ph + m.r
        if len(nu) == 1:  # the most frequent case (gyro, zero velocity): no factorisation
            s00 = float(s[0, 0])
            d2 = float(nu[0] * nu[0] / s00) if s00 > 0 else float("inf")
            if not self.gate.test(m.kind, d2, 1):
                return False
            k = ph / s00
        else:
            if not self.gate.test(m.kind, mahalanobis2(nu, s), len(nu)):
                return False
            k = np.linalg.solve(s, ph.T).T  # S is symmetric: K = P Hᵀ S⁻¹
        self.x = x + k @ nu
        self.x[2] = float(se2.wrap_angle(self.x[2]))
        ikh = self._eye - k @ hx
        p = ikh @ self.p @ ikh.T + k @ m.r @ k.T
        self.p = 0.5 * (p + p.T)
        return True


def make_filter(
    options: FilterOptions | None = None,
    process: ProcessNoise | None = None,
    initial: InitialStd | None = None,
    gate: ChiSquaredGate | None = None,
) -> PlanarFilter:
    """The filter ``options.kind`` names (``ekf`` or ``ukf``)."""
    opts = options or FilterOptions()
    if opts.kind == "ukf":
        from surveyor.odometry.ukf import PlanarUKF

        return PlanarUKF(opts, process, initial, gate)
    return PlanarEKF(opts, process, initial, gate)
