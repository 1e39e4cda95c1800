"""AMCL's sampling motion models: the sample mean follows the odometry delta, the spread grows
with the alphas, nav2's special cases, and Ackermann samples on curvature-bounded arcs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.localization import AmclOptions
from surveyor.localization.motion_models import (
    apply_arcs,
    arc_from_delta,
    sample_ackermann,
    sample_motion,
)

N = 20_000
MODELS = ["differential", "omnidirectional", "ackermann"]


def _options(model: str, alpha: float, **kw: float) -> AmclOptions:
    a: dict[str, float] = {f"alpha{i}": alpha for i in range(1, 6)}
    return AmclOptions(robot_model_type=model, **(a | kw))  # type: ignore[arg-type]


def _start(n: int = N) -> np.ndarray:
    """Every particle at one pose away from the origin, so frames matter."""
    return np.tile([1.0, -2.0, 0.7], (n, 1))


def _deltas(samples: np.ndarray, start: np.ndarray) -> np.ndarray:
    return se2.between(start, samples)


def _mean_delta(samples: np.ndarray, start: np.ndarray) -> np.ndarray:
    d = _deltas(samples, start)
    yaw = math.atan2(np.sin(d[:, 2]).mean(), np.cos(d[:, 2]).mean())
    return np.array([d[:, 0].mean(), d[:, 1].mean(), yaw])


def _arc_delta(s: float, kappa: float) -> np.ndarray:
    return apply_arcs(np.zeros((1, 3)), np.array([s]), np.array([kappa]))[0]


def _delta_for(model: str, trans: float, bearing: float, turn: float) -> np.ndarray:
    """A delta the model can drive: any for the differential and omnidirectional models
    (rot1 / trans / rot2 reach every pose), an arc of curvature ``turn`` (1/m, within the
    default steering limit) forwards or backwards for Ackermann."""
    if model == "ackermann":
        return _arc_delta(trans if abs(bearing) < math.pi / 2 else -trans, turn)
    return np.array([trans * math.cos(bearing), trans * math.sin(bearing), turn])


@pytest.mark.parametrize("model", MODELS)
@settings(max_examples=15, deadline=None)
@given(
    trans=st.floats(0.05, 0.6),
    bearing=st.floats(-math.pi, math.pi),
    turn=st.floats(-0.4, 0.4),
    seed=st.integers(0, 2**31),
)
def test_sample_mean_follows_the_delta(model, trans, bearing, turn, seed) -> None:
    delta = _delta_for(model, trans, bearing, turn)
    start = _start()
    samples = sample_motion(start, delta, _options(model, 0.01), np.random.default_rng(seed))
    mean = _mean_delta(samples, start)
    # The mean of the samples is off by up to a few standard errors of their spread: 0.02 m.
    assert np.allclose(mean[:2], delta[:2], atol=0.02)
    assert abs(math.remainder(mean[2] - delta[2], 2 * math.pi)) < 0.01


@pytest.mark.parametrize("model", MODELS)
def test_spread_grows_with_the_alphas(model) -> None:
    delta = _delta_for(model, 0.4, 0.3, 0.3)
    start = _start()
    spreads = []
    for alpha in (0.01, 0.05, 0.2):
        d = _deltas(
            sample_motion(start, delta, _options(model, alpha), np.random.default_rng(1)), start
        )
        spreads.append(d.std(axis=0))
    spreads = np.array(spreads)
    assert np.all(np.diff(spreads[:, 0]) > 0) and np.all(np.diff(spreads[:, 2]) > 0)
    # the spread scales with sqrt(alpha): 0.2 is 20 x 0.01, so about sqrt(20) = 4.5 x
    assert 3.0 < spreads[2, 2] / spreads[0, 2] < 6.0


def test_zero_alphas_reproduce_the_delta_exactly() -> None:
    start = _start(10)
    for model in MODELS:
        delta = _delta_for(model, 0.3, 0.2, 0.25)
        out = sample_motion(start, delta, _options(model, 0.0), np.random.default_rng(0))
        assert np.allclose(_deltas(out, start), delta, atol=1e-9)


def test_differential_backward_motion_is_not_a_half_turn() -> None:
    """nav2: a backward move has rot1 = π, but its rotation noise is measured from π, so
    driving backwards is as certain as driving forwards."""
    start = _start()
    o = _options("differential", 0.2)
    fwd = _deltas(sample_motion(start, np.array([0.3, 0, 0]), o, np.random.default_rng(2)), start)
    back = _deltas(sample_motion(start, np.array([-0.3, 0, 0]), o, np.random.default_rng(2)), start)
    assert back[:, 0].mean() == pytest.approx(-0.3, abs=0.01)
    assert back[:, 2].std() == pytest.approx(fwd[:, 2].std(), rel=0.05)
    assert back[:, 1].std() == pytest.approx(fwd[:, 1].std(), rel=0.05)


def test_differential_in_place_rotation_translates_along_the_heading() -> None:
    """Below 1 cm of translation nav2 takes rot1 = 0 rather than the bearing of the tiny move
    (here 63°): the translation noise (alpha4, from the rotation) then stays along the
    heading, and the turn is rot2."""
    start = _start()
    delta = np.array([0.002, 0.004, 0.5])
    out = sample_motion(start, delta, _options("differential", 0.2), np.random.default_rng(3))
    d = _deltas(out, start)
    assert d[:, 0].std() > 0.1  # alpha4: translation noise from rotation
    assert np.abs(d[:, 1]).max() < 0.01  # but none across the heading
    assert d[:, 0].mean() == pytest.approx(0.0, abs=0.01)
    assert d[:, 2].mean() == pytest.approx(0.5, abs=0.01)


def test_omnidirectional_strafe_noise_comes_from_alpha5() -> None:
    start = _start()
    delta = np.array([0.4, 0.0, 0.0])
    lateral = []
    for a5 in (0.01, 0.3):
        o = _options("omnidirectional", 0.01, alpha5=a5)
        lateral.append(
            _deltas(sample_motion(start, delta, o, np.random.default_rng(4)), start)[:, 1].std()
        )
    assert lateral[1] > 4 * lateral[0]
    assert lateral[1] == pytest.approx(0.4 * math.sqrt(0.3), rel=0.05)


@settings(max_examples=50, deadline=None)
@given(s=st.floats(-2.0, 2.0), kappa=st.floats(-1.5, 1.5))
def test_arc_from_delta_inverts_apply_arcs(s, kappa) -> None:
    if abs(s) < 1e-6 or abs(kappa * s) > 3.0:
        return
    s2, k2 = arc_from_delta(_arc_delta(s, kappa))
    assert s2 == pytest.approx(s, abs=1e-9)
    assert k2 == pytest.approx(kappa, abs=1e-6)


def _arc_curvature(d: np.ndarray) -> np.ndarray:
    """Curvature of the circular arc tangent to the start heading through each delta's end,
    with a check that the end heading is the arc's: on an arc the chord points at dθ/2."""
    chord = np.hypot(d[:, 0], d[:, 1])
    return 2.0 * np.sin(d[:, 2] / 2.0) / chord * np.sign(d[:, 0])


@settings(max_examples=15, deadline=None)
@given(
    s=st.floats(0.2, 0.6) | st.floats(-0.6, -0.2),
    fraction=st.floats(-0.7, 0.7),
    seed=st.integers(0, 2**31),
)
def test_ackermann_samples_stay_on_curvature_bounded_arcs(s, fraction, seed) -> None:
    o = _options("ackermann", 0.001, wheelbase=1.0, max_steering_angle=0.6)  # small noise
    k_max = math.tan(0.6) / 1.0  # 1 / minimum turning radius
    delta = _arc_delta(s, fraction * k_max)
    start = _start()
    d = _deltas(sample_ackermann(start, delta, o, np.random.default_rng(seed)), start)
    # on an arc tangent to the start heading: the chord's direction is half the heading change
    chord_dir = np.arctan2(d[:, 1], d[:, 0])
    half = d[:, 2] / 2 + np.where(d[:, 0] < 0, math.pi, 0.0)
    assert np.allclose(
        np.remainder(chord_dir - half + math.pi, 2 * math.pi) - math.pi, 0, atol=1e-6
    )
    kappa = _arc_curvature(d)
    assert np.all(np.abs(kappa) < k_max)  # without reaching the clamp
    assert np.mean(kappa) == pytest.approx(fraction * k_max, abs=0.01)


def test_ackermann_clamps_large_noise_to_the_tightest_turn() -> None:
    o = _options("ackermann", 1.0, wheelbase=2.0, max_steering_angle=0.5)
    k_max = math.tan(0.5) / 2.0
    start = _start()
    d = _deltas(sample_ackermann(start, _arc_delta(0.5, 0.1), o, np.random.default_rng(5)), start)
    assert np.all(np.abs(_arc_curvature(d)) <= k_max + 1e-9)


def test_ackermann_cannot_turn_in_place() -> None:
    start = _start(100)
    out = sample_ackermann(
        start, np.array([0.0, 0.0, 0.4]), _options("ackermann", 0.2), np.random.default_rng(6)
    )
    assert np.allclose(out, start)
