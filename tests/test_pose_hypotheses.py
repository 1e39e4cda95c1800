"""``pose_hypotheses.prefer``: a rival replaces the incumbent only when its correlative score is
higher by more than the doubt's margin; ties and near-ties keep the incumbent."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from surveyor.mapping.pose_hypotheses import (
    ODOMETRY_HEADING,
    POSE_ONLY,
    PREDICTION,
    RIVALS,
    SKIP_LAST,
    WIDE,
    Hypothesis,
    prefer,
)
from surveyor.mapping.scan_matching.real_time_correlative import CorrelativeResult


def _h(name: str, score: float, x: float = 0.0) -> Hypothesis:
    pose = np.array([x, 0.0, 0.0])
    return Hypothesis(name, pose, CorrelativeResult(pose + 0.01, score, 10))


def test_score_is_the_correlative_score() -> None:
    h = _h(POSE_ONLY, 0.62)
    assert h.score == 0.62 == h.match.score


def test_hypotheses_are_immutable() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        _h(PREDICTION, 0.5).name = SKIP_LAST  # type: ignore[misc]


def test_rival_names_are_the_doubts() -> None:
    assert set(RIVALS) == {POSE_ONLY, ODOMETRY_HEADING, SKIP_LAST, WIDE}
    assert PREDICTION not in RIVALS


def test_rival_wins_only_above_incumbent_plus_margin() -> None:
    inc = _h(PREDICTION, 0.50)
    assert prefer(inc, _h(POSE_ONLY, 0.56), 0.05) is not inc
    assert prefer(inc, _h(POSE_ONLY, 0.54), 0.05) is inc  # better, but not by the margin
    assert prefer(inc, _h(POSE_ONLY, 0.40), 0.05) is inc


def test_the_winner_is_returned_as_it_is() -> None:
    inc, rival = _h(PREDICTION, 0.5, x=1.0), _h(SKIP_LAST, 0.9, x=2.0)
    won = prefer(inc, rival, 0.1)
    assert won is rival and won.name == SKIP_LAST
    np.testing.assert_array_equal(won.prediction, [2.0, 0.0, 0.0])


def test_a_tie_keeps_the_incumbent() -> None:
    inc = _h(PREDICTION, 0.7)
    assert prefer(inc, _h(POSE_ONLY, 0.7), 0.0) is inc
    # better by exactly the margin (scores exact in binary): a tie too
    assert prefer(_h(PREDICTION, 0.5), _h(POSE_ONLY, 0.75), 0.25).name == PREDICTION


def test_zero_margin_takes_any_better_rival() -> None:
    inc = _h(PREDICTION, 0.7)
    assert prefer(inc, _h(POSE_ONLY, math.nextafter(0.7, 1.0)), 0.0).name == POSE_ONLY


def test_a_rival_without_a_score_never_wins() -> None:
    inc = _h(PREDICTION, 0.3)
    assert prefer(inc, _h(POSE_ONLY, math.nan), 0.0) is inc


def test_challenges_in_turn_need_the_margin_each_time() -> None:
    # As local SLAM chains the doubts: each rival must beat the current winner.
    best = _h(PREDICTION, 0.50)
    best = prefer(best, _h(POSE_ONLY, 0.60), 0.05)  # wins by 0.10
    best = prefer(best, _h(SKIP_LAST, 0.63), 0.05)  # only 0.03 above the new incumbent
    assert best.name == POSE_ONLY


scores = st.floats(0.0, 1.0)
margins = st.floats(0.0, 0.5)


@given(a=scores, b=scores, margin=margins)
def test_rule_against_the_scores(a: float, b: float, margin: float) -> None:
    inc, rival = _h(PREDICTION, a), _h(ODOMETRY_HEADING, b)
    won = prefer(inc, rival, margin)
    assert won is (rival if b > a + margin else inc)
    assert won.score >= inc.score  # a switch never lowers the score


@given(a=scores, b=scores, margin=margins)
def test_at_most_one_direction_switches(a: float, b: float, margin: float) -> None:
    """With a margin >= 0 the rule is not circular: two hypotheses never both replace each
    other, and when their scores are within the margin neither does."""
    x, y = _h(PREDICTION, a), _h(POSE_ONLY, b)
    switches = (prefer(x, y, margin) is y) + (prefer(y, x, margin) is x)
    assert switches <= 1
    if abs(a - b) <= margin:
        assert switches == 0
