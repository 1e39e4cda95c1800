"""Shortest paths of a car with a minimum turning radius: Reeds-Shepp (forward and reverse) and
Dubins (forward only).

A path is up to five segments, each a steering sign (``+1`` left arc, ``0`` straight, ``-1``
right arc at the minimum radius) and a signed length (negative: driven in reverse). Reeds-Shepp
follows the formulas of Reeds & Shepp (1990, §8) for the families CSC, CCC, CCCC, CCSC and
CCSCC, each tried under time-flip (drive the mirrored path backwards) and reflection (swap left
and right), and for CCC/CCSC also backwards (goal to start): the 48 words. Dubins checks its six
words (LSL, RSR, LSR, RSL, RLR, LRL).

In normalised coordinates (the goal in the start's frame divided by the radius) lengths are
radians for arcs and radii for straights; :class:`Curve` holds them in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from surveyor.core.arrays import F64, I64

PI = math.pi
TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
ZERO = 1e-10  # how far below zero a segment length may come out of the formulas and count as 0


@dataclass(slots=True)
class Curve:
    steer: I64  # (K,) +1 left arc, 0 straight, -1 right arc
    lengths: F64  # (K,) signed metres, negative in reverse
    radius: float  # m, of every arc

    @property
    def length(self) -> float:
        return float(np.abs(self.lengths).sum())


@njit(cache=True)
def _mod2pi(x):  # type: ignore[no-untyped-def]
    """``x`` wrapped into [-π, π)."""
    v = x - TWO_PI * math.floor((x + PI) / TWO_PI)
    return v if v < PI else v - TWO_PI


@njit(cache=True)
def _keep(best, bs, bl, s0, s1, s2, s3, s4, l0, l1, l2, l3, l4):  # type: ignore[no-untyped-def]
    """Store the word in ``bs``/``bl`` if shorter than ``best``; returns the best length."""
    total = abs(l0) + abs(l1) + abs(l2) + abs(l3) + abs(l4)
    if total >= best:
        return best
    bs[0], bs[1], bs[2], bs[3], bs[4] = s0, s1, s2, s3, s4
    bl[0], bl[1], bl[2], bl[3], bl[4] = l0, l1, l2, l3, l4
    return total


# ---- Reeds-Shepp: the base formulas (each for one word, start at the origin) ----------------


@njit(cache=True)
def _lsl(x, y, phi):  # type: ignore[no-untyped-def]
    u = math.hypot(x - math.sin(phi), y - 1.0 + math.cos(phi))
    t = math.atan2(y - 1.0 + math.cos(phi), x - math.sin(phi))
    v = _mod2pi(phi - t)
    return t >= -ZERO and v >= -ZERO, t, u, v


@njit(cache=True)
def _lsr(x, y, phi):  # type: ignore[no-untyped-def]
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    u1 = xi * xi + eta * eta
    if u1 < 4.0:
        return False, 0.0, 0.0, 0.0
    u = math.sqrt(u1 - 4.0)
    t = _mod2pi(math.atan2(eta, xi) + math.atan2(2.0, u))
    v = _mod2pi(t - phi)
    return t >= -ZERO and v >= -ZERO, t, u, v


@njit(cache=True)
def _lrl(x, y, phi):  # type: ignore[no-untyped-def]
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    u1 = math.hypot(xi, eta)
    if u1 > 4.0:
        return False, 0.0, 0.0, 0.0
    u = -2.0 * math.asin(0.25 * u1)
    t = _mod2pi(math.atan2(eta, xi) + 0.5 * u + PI)
    v = _mod2pi(phi - t + u)
    return t >= -ZERO and u <= ZERO, t, u, v


@njit(cache=True)
def _tau_omega(u, v, xi, eta, phi):  # type: ignore[no-untyped-def]
    delta = _mod2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod2pi(t1 + PI) if t2 < 0 else _mod2pi(t1)
    return tau, _mod2pi(tau - u + v - phi)


@njit(cache=True)
def _lrlr_a(x, y, phi):  # type: ignore[no-untyped-def]
    """L+ R+ L- R- (formula 8.7)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.hypot(xi, eta))
    if rho > 1.0:
        return False, 0.0, 0.0, 0.0
    u = math.acos(rho)
    t, v = _tau_omega(u, -u, xi, eta, phi)
    return t >= -ZERO and v <= ZERO, t, u, v


@njit(cache=True)
def _lrlr_b(x, y, phi):  # type: ignore[no-untyped-def]
    """L+ R- L- R+ (formula 8.8)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if rho < 0.0 or rho > 1.0:
        return False, 0.0, 0.0, 0.0
    u = -math.acos(rho)
    if u < -HALF_PI:
        return False, 0.0, 0.0, 0.0
    t, v = _tau_omega(u, u, xi, eta, phi)
    return t >= -ZERO and v >= -ZERO, t, u, v


@njit(cache=True)
def _lrsl(x, y, phi):  # type: ignore[no-untyped-def]
    """L+ R-(π/2) S- L- (formula 8.9)."""
    xi, eta = x - math.sin(phi), y - 1.0 + math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    r = math.sqrt(rho * rho - 4.0)
    u = 2.0 - r
    t = _mod2pi(math.atan2(eta, xi) + math.atan2(r, -2.0))
    v = _mod2pi(phi - HALF_PI - t)
    return t >= -ZERO and u <= ZERO and v <= ZERO, t, u, v


@njit(cache=True)
def _lrsr(x, y, phi):  # type: ignore[no-untyped-def]
    """L+ R-(π/2) S- R- (formula 8.10)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(-eta, xi)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    t = math.atan2(xi, -eta)
    u = 2.0 - rho
    v = _mod2pi(t + HALF_PI - phi)
    return t >= -ZERO and u <= ZERO and v <= ZERO, t, u, v


@njit(cache=True)
def _lrslr(x, y, phi):  # type: ignore[no-untyped-def]
    """L+ R-(π/2) S- L-(π/2) R+ (formula 8.11)."""
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(xi, eta)
    if rho < 2.0:
        return False, 0.0, 0.0, 0.0
    u = 4.0 - math.sqrt(rho * rho - 4.0)
    if u > ZERO:
        return False, 0.0, 0.0, 0.0
    t = _mod2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = _mod2pi(t - phi)
    return t >= -ZERO and v >= -ZERO, t, u, v


# ---- Reeds-Shepp: the families under time-flip and reflection -------------------------------


@njit(cache=True)
def _csc(x, y, phi, best, bs, bl):  # type: ignore[no-untyped-def]
    ok, t, u, v = _lsl(x, y, phi)
    if ok:
        best = _keep(best, bs, bl, 1, 0, 1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsl(-x, y, -phi)  # time-flip
    if ok:
        best = _keep(best, bs, bl, 1, 0, 1, 0, 0, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsl(x, -y, -phi)  # reflect
    if ok:
        best = _keep(best, bs, bl, -1, 0, -1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsl(-x, -y, phi)  # time-flip and reflect
    if ok:
        best = _keep(best, bs, bl, -1, 0, -1, 0, 0, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsr(x, y, phi)
    if ok:
        best = _keep(best, bs, bl, 1, 0, -1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsr(-x, y, -phi)
    if ok:
        best = _keep(best, bs, bl, 1, 0, -1, 0, 0, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsr(x, -y, -phi)
    if ok:
        best = _keep(best, bs, bl, -1, 0, 1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsr(-x, -y, phi)
    if ok:
        best = _keep(best, bs, bl, -1, 0, 1, 0, 0, -t, -u, -v, 0.0, 0.0)
    return best


@njit(cache=True)
def _ccc(x, y, phi, best, bs, bl):  # type: ignore[no-untyped-def]
    ok, t, u, v = _lrl(x, y, phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lrl(-x, y, -phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, 0, 0, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lrl(x, -y, -phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 0, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lrl(-x, -y, phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 0, 0, -t, -u, -v, 0.0, 0.0)
    # backwards: the path from the goal to the start, segments in reverse order
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    ok, t, u, v = _lrl(xb, yb, phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, 0, 0, v, u, t, 0.0, 0.0)
    ok, t, u, v = _lrl(-xb, yb, -phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, 0, 0, -v, -u, -t, 0.0, 0.0)
    ok, t, u, v = _lrl(xb, -yb, -phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 0, 0, v, u, t, 0.0, 0.0)
    ok, t, u, v = _lrl(-xb, -yb, phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 0, 0, -v, -u, -t, 0.0, 0.0)
    return best


@njit(cache=True)
def _cccc(x, y, phi, best, bs, bl):  # type: ignore[no-untyped-def]
    ok, t, u, v = _lrlr_a(x, y, phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, -1, 0, t, u, -u, v, 0.0)
    ok, t, u, v = _lrlr_a(-x, y, -phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, -1, 0, -t, -u, u, -v, 0.0)
    ok, t, u, v = _lrlr_a(x, -y, -phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 1, 0, t, u, -u, v, 0.0)
    ok, t, u, v = _lrlr_a(-x, -y, phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 1, 0, -t, -u, u, -v, 0.0)
    ok, t, u, v = _lrlr_b(x, y, phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, -1, 0, t, u, u, v, 0.0)
    ok, t, u, v = _lrlr_b(-x, y, -phi)
    if ok:
        best = _keep(best, bs, bl, 1, -1, 1, -1, 0, -t, -u, -u, -v, 0.0)
    ok, t, u, v = _lrlr_b(x, -y, -phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 1, 0, t, u, u, v, 0.0)
    ok, t, u, v = _lrlr_b(-x, -y, phi)
    if ok:
        best = _keep(best, bs, bl, -1, 1, -1, 1, 0, -t, -u, -u, -v, 0.0)
    return best


@njit(cache=True)
def _ccsc(x, y, phi, best, bs, bl):  # type: ignore[no-untyped-def]
    h = HALF_PI
    for flip in (1.0, -1.0):  # time-flip: x and phi change sign, so do all lengths
        for refl in (1, -1):  # reflection: y and phi change sign, left and right swap
            xs, ys, ps = flip * x, refl * y, flip * refl * phi
            ok, t, u, v = _lrsl(xs, ys, ps)
            if ok:
                a, b = flip, refl
                best = _keep(best, bs, bl, b, -b, 0, b, 0, a * t, -a * h, a * u, a * v, 0.0)
            ok, t, u, v = _lrsr(xs, ys, ps)
            if ok:
                a, b = flip, refl
                best = _keep(best, bs, bl, b, -b, 0, -b, 0, a * t, -a * h, a * u, a * v, 0.0)
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for flip in (1.0, -1.0):  # backwards: the same words driven from the goal
        for refl in (1, -1):
            xs, ys, ps = flip * xb, refl * yb, flip * refl * phi
            ok, t, u, v = _lrsl(xs, ys, ps)
            if ok:
                a, b = flip, refl
                best = _keep(best, bs, bl, b, 0, -b, b, 0, a * v, a * u, -a * h, a * t, 0.0)
            ok, t, u, v = _lrsr(xs, ys, ps)
            if ok:
                a, b = flip, refl
                best = _keep(best, bs, bl, -b, 0, -b, b, 0, a * v, a * u, -a * h, a * t, 0.0)
    return best


@njit(cache=True)
def _ccscc(x, y, phi, best, bs, bl):  # type: ignore[no-untyped-def]
    h = HALF_PI
    for flip in (1.0, -1.0):
        for refl in (1, -1):
            ok, t, u, v = _lrslr(flip * x, refl * y, flip * refl * phi)
            if ok:
                a, b = flip, refl
                best = _keep(best, bs, bl, b, -b, 0, b, -b, a * t, -a * h, a * u, -a * h, a * v)
    return best


@njit(cache=True)
def rs_shortest(x, y, phi, bs, bl):  # type: ignore[no-untyped-def]
    """Shortest Reeds-Shepp word to the normalised goal (x, y, phi) from the origin: fills
    ``bs`` (5 steering signs) and ``bl`` (5 signed lengths); returns its length."""
    for i in range(5):
        bs[i] = 0
        bl[i] = 0.0
    best = np.inf
    best = _csc(x, y, phi, best, bs, bl)
    best = _ccc(x, y, phi, best, bs, bl)
    best = _cccc(x, y, phi, best, bs, bl)
    best = _ccsc(x, y, phi, best, bs, bl)
    best = _ccscc(x, y, phi, best, bs, bl)
    return best


# ---- Dubins --------------------------------------------------------------------------------


@njit(cache=True)
def _mod0(x):  # type: ignore[no-untyped-def]
    """``x`` wrapped into [0, 2π)."""
    v = x - TWO_PI * math.floor(x / TWO_PI)
    return v if v < TWO_PI else 0.0


@njit(cache=True)
def dubins_shortest(x, y, phi, bs, bl):  # type: ignore[no-untyped-def]
    """Shortest forward-only word (LSL, RSR, LSR, RSL, RLR, LRL) to the normalised goal; fills
    ``bs``/``bl`` as :func:`rs_shortest` and returns its length."""
    for i in range(5):
        bs[i] = 0
        bl[i] = 0.0
    d = math.hypot(x, y)
    th = math.atan2(y, x) if d > 0 else 0.0
    a, b = _mod0(-th), _mod0(phi - th)
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    best = np.inf
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)  # LSL
    if p2 >= -1e-12:  # rounding may take a tangent (zero) straight below 0
        # coincident circles (one arc): the straight's direction is noise, take t = 0
        tmp = math.atan2(cb - ca, d + sa - sb) if p2 > 1e-14 else a
        best = _keep(
            best,
            bs,
            bl,
            1,
            0,
            1,
            0,
            0,
            _mod0(tmp - a),
            math.sqrt(max(p2, 0.0)),
            _mod0(b - tmp),
            0,
            0,
        )
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)  # RSR
    if p2 >= -1e-12:  # rounding may take a tangent (zero) straight below 0
        tmp = math.atan2(ca - cb, d - sa + sb) if p2 > 1e-14 else a
        best = _keep(
            best,
            bs,
            bl,
            -1,
            0,
            -1,
            0,
            0,
            _mod0(a - tmp),
            math.sqrt(max(p2, 0.0)),
            _mod0(tmp - b),
            0,
            0,
        )
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)  # LSR
    if p2 >= -1e-12:  # rounding may take a tangent (zero) straight below 0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        best = _keep(best, bs, bl, 1, 0, -1, 0, 0, _mod0(tmp - a), p, _mod0(tmp - b), 0, 0)
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)  # RSL
    if p2 >= -1e-12:  # rounding may take a tangent (zero) straight below 0
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        best = _keep(best, bs, bl, -1, 0, 1, 0, 0, _mod0(a - tmp), p, _mod0(b - tmp), 0, 0)
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0  # RLR
    if abs(c) <= 1.0:
        p = _mod0(TWO_PI - math.acos(c))
        t = _mod0(a - math.atan2(ca - cb, d - sa + sb) + 0.5 * p)
        best = _keep(best, bs, bl, -1, 1, -1, 0, 0, t, p, _mod0(a - b - t + p), 0, 0)
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0  # LRL
    if abs(c) <= 1.0:
        p = _mod0(TWO_PI - math.acos(c))
        t = _mod0(-a - math.atan2(ca - cb, d + sa - sb) + 0.5 * p)
        best = _keep(best, bs, bl, 1, -1, 1, 0, 0, t, p, _mod0(b - a - t + p), 0, 0)
    return best


# ---- both: from poses, and sampling ---------------------------------------------------------


@njit(cache=True)
def shortest(x0, y0, yaw0, x1, y1, yaw1, radius, reverse, bs, bl):  # type: ignore[no-untyped-def]
    """Reeds-Shepp (``reverse``) or Dubins word between two poses; ``bl`` in metres; returns
    the length (m)."""
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = (x1 - x0) / radius, (y1 - y0) / radius
    x, y, phi = c * dx + s * dy, -s * dx + c * dy, _mod2pi(yaw1 - yaw0)
    n = rs_shortest(x, y, phi, bs, bl) if reverse else dubins_shortest(x, y, phi, bs, bl)
    for i in range(5):
        bl[i] *= radius
    return n * radius


@njit(cache=True)
def advance(x, y, yaw, steer, s, radius):  # type: ignore[no-untyped-def]
    """The pose after driving signed length ``s`` with ``steer`` (+1, 0, -1) at ``radius``."""
    if steer == 0:
        return x + s * math.cos(yaw), y + s * math.sin(yaw), yaw
    k = steer / radius
    yaw1 = yaw + k * s
    return (
        x + (math.sin(yaw1) - math.sin(yaw)) / k,
        y - (math.cos(yaw1) - math.cos(yaw)) / k,
        yaw1,
    )


@njit(cache=True)
def sample_word(x, y, yaw, bs, bl, radius, step):  # type: ignore[no-untyped-def]
    """Poses ``(M, 3)`` along the word from (x, y, yaw), ≤ ``step`` apart along the path, the
    start first and the word's end last, and the direction (+1/-1) from each pose to the next
    (the last repeats its predecessor's)."""
    m = 1
    for i in range(bs.shape[0]):
        if abs(bl[i]) > 0:
            m += max(1, int(math.ceil(abs(bl[i]) / step - 1e-9)))
    out = np.empty((m, 3))
    dirs = np.ones(m, np.int8)
    out[0, 0], out[0, 1], out[0, 2] = x, y, yaw
    j = 1
    for i in range(bs.shape[0]):
        if abs(bl[i]) == 0:
            continue
        k = max(1, int(math.ceil(abs(bl[i]) / step - 1e-9)))
        d = 1 if bl[i] > 0 else -1
        for q in range(1, k + 1):
            px, py, pw = advance(x, y, yaw, bs[i], bl[i] * q / k, radius)
            out[j, 0], out[j, 1], out[j, 2] = px, py, pw
            dirs[j - 1] = d
            j += 1
        x, y, yaw = out[j - 1, 0], out[j - 1, 1], out[j - 1, 2]
    dirs[m - 1] = dirs[m - 2] if m > 1 else 1
    return out, dirs


def curve(start: F64, goal: F64, radius: float, reverse: bool = True) -> Curve:
    """The shortest Reeds-Shepp (``reverse``) or Dubins path between poses (x, y, yaw)."""
    bs = np.zeros(5, np.int64)
    bl = np.zeros(5)
    s, g = np.asarray(start, np.float64), np.asarray(goal, np.float64)
    shortest(s[0], s[1], s[2], g[0], g[1], g[2], float(radius), reverse, bs, bl)
    used = np.abs(bl) > 1e-12  # drop the zero-length segments of degenerate words
    return Curve(bs[used], bl[used], float(radius))


def sample_curve(start: F64, path: Curve, step: float) -> tuple[F64, np.ndarray]:
    """Poses ``(M, 3)`` along ``path`` from ``start``, ≤ ``step`` apart, and their directions."""
    s = np.asarray(start, np.float64)
    return sample_word(  # type: ignore[no-any-return]
        s[0], s[1], s[2], path.steer, path.lengths, path.radius, float(step)
    )
