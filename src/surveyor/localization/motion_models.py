"""Sampling motion models: every particle moved by one odometry delta at once (numpy).

``delta`` is the odometry's motion since the last filter update expressed in the old odometry
pose's frame (``se2.between(old, new)``); nav2 takes the same motion as odom-frame differences
and rotates it into the old pose's frame itself. Noise figures follow nav2_amcl's ``alpha1..5``.
"""

from __future__ import annotations

import math

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.se2 import wrap_angle
from surveyor.localization.amcl_options import AmclOptions

# Below this translation (m) the bearing of the motion is meaningless (an in-place rotation):
# nav2 then takes rot1 = 0.
_SMALL_TRANSLATION = 0.01


def sample_motion(
    particles: F64, delta: F64, options: AmclOptions, rng: np.random.Generator
) -> F64:
    """The particles ``(N, 3)`` after the delta, with the options' motion model and noise."""
    kind = options.robot_model_type
    if kind == "differential":
        return sample_differential(particles, delta, options, rng)
    if kind == "omnidirectional":
        return sample_omnidirectional(particles, delta, options, rng)
    return sample_ackermann(particles, delta, options, rng)


def _angle_noise_base(a: float) -> float:
    """nav2 treats forward and backward motion alike: a bearing near π is a small rotation."""
    a = math.remainder(a, 2 * math.pi)
    return min(abs(a), abs(math.remainder(a - math.pi, 2 * math.pi)))


def sample_differential(
    particles: F64, delta: F64, o: AmclOptions, rng: np.random.Generator
) -> F64:
    """Thrun's ``sample_motion_model_odometry`` (Table 5.6) with nav2's details: rot1 = 0 for
    in-place rotations, and the rotation noise of a backward motion measured from π."""
    dx, dy, dth = (float(v) for v in delta)
    trans = math.hypot(dx, dy)
    rot1 = 0.0 if trans < _SMALL_TRANSLATION else math.atan2(dy, dx)
    rot2 = math.remainder(dth - rot1, 2 * math.pi)
    r1n, r2n = _angle_noise_base(rot1), _angle_noise_base(rot2)
    n = len(particles)
    g = rng.standard_normal((3, n))
    s_rot1 = math.sqrt(o.alpha1 * r1n * r1n + o.alpha2 * trans * trans)
    s_trans = math.sqrt(o.alpha3 * trans * trans + o.alpha4 * (r1n * r1n + r2n * r2n))
    s_rot2 = math.sqrt(o.alpha1 * r2n * r2n + o.alpha2 * trans * trans)
    rot1_hat = rot1 - s_rot1 * g[0]
    trans_hat = trans - s_trans * g[1]
    rot2_hat = rot2 - s_rot2 * g[2]
    out = np.empty_like(particles)
    heading = particles[:, 2] + rot1_hat
    out[:, 0] = particles[:, 0] + trans_hat * np.cos(heading)
    out[:, 1] = particles[:, 1] + trans_hat * np.sin(heading)
    out[:, 2] = wrap_angle(heading + rot2_hat)
    return out


def sample_omnidirectional(
    particles: F64, delta: F64, o: AmclOptions, rng: np.random.Generator
) -> F64:
    """nav2's ``OmniMotionModel``: translation along the measured bearing, a strafe across it
    (noise from ``alpha5``) and a rotation, each with its own Gaussian."""
    dx, dy, dth = (float(v) for v in delta)
    trans = math.hypot(dx, dy)
    rot = math.remainder(dth, 2 * math.pi)
    s_trans = math.sqrt(o.alpha3 * trans * trans + o.alpha1 * rot * rot)
    s_rot = math.sqrt(o.alpha4 * rot * rot + o.alpha2 * trans * trans)
    s_strafe = math.sqrt(o.alpha1 * rot * rot + o.alpha5 * trans * trans)
    n = len(particles)
    g = rng.standard_normal((3, n))
    bearing = math.atan2(dy, dx) + particles[:, 2]
    cb, sb = np.cos(bearing), np.sin(bearing)
    trans_hat = trans + s_trans * g[0]
    rot_hat = rot + s_rot * g[1]
    strafe_hat = s_strafe * g[2]
    out = np.empty_like(particles)
    out[:, 0] = particles[:, 0] + trans_hat * cb + strafe_hat * sb
    out[:, 1] = particles[:, 1] + trans_hat * sb - strafe_hat * cb
    out[:, 2] = wrap_angle(particles[:, 2] + rot_hat)
    return out


def arc_from_delta(delta: F64) -> tuple[float, float]:
    """The bicycle arc through a delta: signed travelled distance ``s`` (m, negative when
    reversing) and curvature ``κ`` (1/m), from the chord and the heading change.

    An arc of length s and curvature κ turns the heading by κs and ends at the chord
    2 sin(κs/2)/κ along the direction κs/2; the chord's direction decides forward or back.
    A delta with no translation has s = 0, κ = 0: an Ackermann vehicle cannot turn in place.
    """
    dx, dy, dth = (float(v) for v in delta)
    chord = math.hypot(dx, dy)
    if chord < 1e-12:
        return 0.0, 0.0
    half = math.remainder(dth, 2 * math.pi) / 2.0
    forward = math.cos(math.atan2(dy, dx) - half) >= 0.0
    s = chord / np.sinc(half / math.pi) * (1.0 if forward else -1.0)
    return float(s), float(2.0 * half / s)


def apply_arcs(particles: F64, s: F64, kappa: F64) -> F64:
    """Move each particle along its arc (``s`` m, ``kappa`` 1/m), exactly (no small-angle
    approximation): the chord s·sinc(κs/2) along the heading plus κs/2."""
    half = 0.5 * kappa * s
    chord = s * np.sinc(half / np.pi)
    direction = particles[:, 2] + half
    out = np.empty_like(particles)
    out[:, 0] = particles[:, 0] + chord * np.cos(direction)
    out[:, 1] = particles[:, 1] + chord * np.sin(direction)
    out[:, 2] = wrap_angle(particles[:, 2] + 2.0 * half)
    return out


def sample_ackermann(particles: F64, delta: F64, o: AmclOptions, rng: np.random.Generator) -> F64:
    """Bicycle arcs: the delta becomes a travelled distance s and a curvature κ, noise is drawn
    on both, and each particle follows its own sampled arc.

    Scaled like the differential model: the heading noise of an arc, s·σ_κ, is
    √(α1 (κs)² + α2 s²), so σ_κ = √(α1 κ² + α2); the distance noise is
    √(α3 s² + α4 (κs)²/2) (rot1 = rot2 = κs/2 on an arc). Sampled curvatures are clamped to
    the vehicle's tightest turn, tan(max_steering_angle) / wheelbase (or the odometry's own
    curvature if larger), so every particle stays on a curvature-bounded arc.
    """
    s, kappa = arc_from_delta(delta)
    turn = kappa * s
    n = len(particles)
    g = rng.standard_normal((2, n))
    s_s = math.sqrt(o.alpha3 * s * s + o.alpha4 * turn * turn / 2.0)
    s_k = math.sqrt(o.alpha1 * kappa * kappa + o.alpha2)
    k_max = max(math.tan(o.max_steering_angle) / o.wheelbase, abs(kappa))
    s_hat = s + s_s * g[0]
    k_hat = np.clip(kappa + s_k * g[1], -k_max, k_max)
    return apply_arcs(particles, s_hat, k_hat)
