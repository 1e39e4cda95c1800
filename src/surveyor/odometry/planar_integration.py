"""Planar dead reckoning: chain body increments ``(ds, dth)`` into poses (seed 002 Eq. 3.1-3.3).

Each increment is the distance driven ``ds`` and the heading change ``dth`` over one sampling
interval (``ds = v·Ts``, ``dth = ω·Ts``). The three integrators differ only in the direction
they move along:

- ``euler`` (Eq. 3.1): the heading at the start of the interval, ``θ_k``;
- ``rk2`` (Eq. 3.2, Runge-Kutta 2 / midpoint): the mid-interval heading ``θ_k + dth/2``;
- ``exact`` (Eq. 3.3): the arc about the instantaneous centre of curvature. Eq. 3.3 writes it
  as ``(v/ω)(sin θ_{k+1} − sin θ_k)``, which divides by ω; the identical chord form
  ``ds · sinc(dth/2) · cos(θ_k + dth/2)`` has no division and its straight-line limit is the
  plain ``ds · cos θ_k`` (``np.sinc`` is exact at 0).

Because the heading is the cumulative sum of ``dth``, every step's direction is known up front
and the positions are cumulative sums too: no per-sample Python loop.
"""

from __future__ import annotations

import math
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError

Integrator = Literal["euler", "rk2", "exact"]
INTEGRATORS: tuple[str, ...] = get_args(Integrator)


def _check(method: str) -> None:
    if method not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {method!r}; known: {', '.join(INTEGRATORS)}")


def step_factors(dth: F64, method: Integrator) -> tuple[F64, F64]:
    """``(length factor, heading offset)``: a step moves ``ds·factor`` along ``θ_k + offset``."""
    _check(method)
    dth = np.asarray(dth, dtype=np.float64)
    if method == "euler":
        return np.ones_like(dth), np.zeros_like(dth)
    if method == "rk2":
        return np.ones_like(dth), dth / 2.0
    # sinc(x) = sin(pi x) / (pi x): the chord of the arc over its length, 1 when straight
    return np.sinc(dth / (2.0 * np.pi)), dth / 2.0


def integrate(pose0: ArrayLike, ds: ArrayLike, dth: ArrayLike, method: Integrator = "exact") -> F64:
    """Poses ``(N + 1, 3)``: ``pose0`` then the pose after each of the ``N`` increments.

    Headings are wrapped to [-pi, pi); the unwrapped heading is accumulated internally.
    """
    p0 = np.asarray(pose0, dtype=np.float64).reshape(3)
    ds = np.asarray(ds, dtype=np.float64).reshape(-1)
    dth = np.asarray(dth, dtype=np.float64).reshape(-1)
    if len(ds) != len(dth):
        raise ValueError(f"ds ({len(ds)}) and dth ({len(dth)}) differ in length")
    heading = p0[2] + np.concatenate([[0.0], np.cumsum(dth)])
    factor, offset = step_factors(dth, method)
    direction = heading[:-1] + offset
    out = np.empty((len(ds) + 1, 3))
    out[0] = p0
    out[1:, 0] = p0[0] + np.cumsum(ds * factor * np.cos(direction))
    out[1:, 1] = p0[1] + np.cumsum(ds * factor * np.sin(direction))
    out[:, 2] = se2.wrap_angle(heading)
    out[0, 2] = p0[2]
    return out


def integrate_step(pose: ArrayLike, ds: float, dth: float, method: Integrator = "exact") -> F64:
    """One increment from ``pose`` (streaming use); same arithmetic as :func:`integrate`."""
    _check(method)
    x, y, th = (float(v) for v in np.asarray(pose, dtype=np.float64).reshape(3))
    if method == "euler":
        factor, offset = 1.0, 0.0
    elif method == "rk2":
        factor, offset = 1.0, dth / 2.0
    else:
        half = dth / 2.0
        factor, offset = (math.sin(half) / half if half != 0.0 else 1.0), half
    d = th + offset
    return np.array(
        [x + ds * factor * math.cos(d), y + ds * factor * math.sin(d), se2.wrap_angle(th + dth)]
    )
