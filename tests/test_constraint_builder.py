"""``ConstraintBuilder``: loop-closure matches of a scan against a finished submap (branch and
bound, then least squares), accepted above ``min_score``; and the per-submap sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.pose_graph.constraint_builder import (
    ConstraintBuilder,
    ConstraintBuilderOptions,
    FixedRatioSampler,
)
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter
from surveyor.mapping.scan_matching import BranchAndBoundOptions
from surveyor.mapping.submaps import Submap
from tests.room_scans import build_grid, room_segments, scan_points, survey_poses

RES = 0.05
SEGMENTS = room_segments(0.025)
# Poses inside the surveyed area, not among the survey poses.
TRUTHS = [np.array([3.7, 2.6, 0.3]), np.array([3.1, 3.3, -2.0]), np.array([4.2, 3.1, 1.4])]
# A different place: a 12 x 2.5 m corridor with a door frame and a stub, nothing like the room.
CORRIDOR = np.array(
    [(0, 0, 12, 0), (12, 0, 12, 2.5), (12, 2.5, 0, 2.5), (0, 2.5, 0, 0), (4, 0, 4, 1)]
    + [(8, 2.5, 8, 1.5)],
    dtype=np.float64,
)


def _room_submap(origin: tuple[float, float] = (4.0, 3.0)) -> Submap:
    """The room as seen from 20 survey poses, finished; its grid is in the local frame."""
    g = ProbabilityGrid.centered(RES, np.array([4.0, 3.0]), 40)
    build_grid(g, RangeDataInserter(), SEGMENTS, survey_poses(20))
    s = Submap(np.array(origin), g)
    s.finish()
    return s


@pytest.fixture(scope="module")
def submap() -> Submap:
    return _room_submap()


@pytest.fixture(scope="module")
def builder() -> ConstraintBuilder:
    return ConstraintBuilder(ConstraintBuilderOptions())


def _errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    e = se2.between(a, b)
    return math.hypot(e[0], e[1]), abs(math.degrees(e[2]))


# --- matching ----------------------------------------------------------------------------------


@pytest.mark.parametrize("truth", TRUTHS)
def test_scan_of_the_submaps_place_finds_the_true_relative_pose(
    submap: Submap, builder: ConstraintBuilder, truth: np.ndarray
) -> None:
    pts = scan_points(truth, SEGMENTS)
    true_rel = se2.between(submap.local_pose, truth)
    guess = se2.compose(true_rel, [0.6, -0.4, math.radians(12.0)])  # drifted estimate
    m = builder.match(0, submap, pts, guess)
    assert m is not None and m.score > 0.7
    dt, dth = _errors(true_rel, m.relative)
    assert dt < 0.01 and dth < 0.2  # refined well below a cell


def test_relative_pose_is_in_the_submaps_own_frame() -> None:
    """The same grid behind two submap origins: the relative poses differ by the origins, the
    poses they give in the local frame agree with the truth."""
    truth = TRUTHS[0]
    pts = scan_points(truth, SEGMENTS)
    b = ConstraintBuilder(ConstraintBuilderOptions())
    for sid, origin in enumerate([(4.0, 3.0), (1.0, -2.0)]):
        s = _room_submap(origin)
        m = b.match(sid, s, pts, se2.between(s.local_pose, se2.compose(truth, [0.3, 0.2, 0.1])))
        assert m is not None
        np.testing.assert_allclose(m.relative[:2] + origin, truth[:2], atol=0.01)
        dt, dth = _errors(truth, se2.compose(s.local_pose, m.relative))
        assert dt < 0.01 and dth < 0.2


def test_scan_of_a_different_place_is_rejected_below_min_score(submap: Submap) -> None:
    pts = scan_points(np.array([6.0, 1.2, 0.4]), CORRIDOR)
    guess = se2.between(submap.local_pose, np.array([3.5, 3.0, 0.0]))
    b = ConstraintBuilder(ConstraintBuilderOptions())  # min_score 0.55
    assert b.match(0, submap, pts, guess) is None
    assert (b.searched, b.found) == (1, 0)
    # Its best placement scores 0.46 (measured): the threshold, not the search, rejected it.
    low = ConstraintBuilder(ConstraintBuilderOptions(min_score=0.35))
    m = low.match(0, submap, pts, guess)
    assert m is not None and 0.35 <= m.score < 0.55
    assert (low.searched, low.found) == (1, 1)


def test_min_score_above_the_best_match_rejects_the_right_place(submap: Submap) -> None:
    truth = TRUTHS[1]
    pts = scan_points(truth, SEGMENTS)
    guess = se2.between(submap.local_pose, truth)
    assert (
        ConstraintBuilder(ConstraintBuilderOptions(min_score=0.99)).match(0, submap, pts, guess)
        is None
    )


def test_window_limits_the_search(submap: Submap) -> None:
    truth = TRUTHS[0]
    pts = scan_points(truth, SEGMENTS)
    true_rel = se2.between(submap.local_pose, truth)
    guess = se2.compose(true_rel, [0.6, 0.0, 0.0])
    b = ConstraintBuilder(ConstraintBuilderOptions())
    wide = b.match(0, submap, pts, guess, window=(1.0, math.radians(10.0)))
    assert wide is not None and _errors(true_rel, wide.relative)[0] < 0.01
    narrow = b.match(0, submap, pts, guess, window=(0.2, math.radians(10.0)))
    # 0.6 m off with a 0.2 m window: the truth is out of reach
    assert narrow is None or _errors(true_rel, narrow.relative)[0] > 0.3
    assert b.window_sum == pytest.approx(1.2)  # the report's mean window: (1.0 + 0.2) / 2
    assert b.searched == 2


def test_whole_submap_search_needs_no_guess(submap: Submap) -> None:
    # the lattice offset costs the global search some score on one-cell walls (as
    # test_scan_matching's global search): 0.5 instead of the default 0.6
    fc = BranchAndBoundOptions(global_min_score=0.5)
    b = ConstraintBuilder(ConstraintBuilderOptions(fast_correlative=fc))
    for truth in TRUTHS:
        true_rel = se2.between(submap.local_pose, truth)
        far_guess = se2.compose(true_rel, [3.0, -2.0, 2.5])
        m = b.match(0, submap, scan_points(truth, SEGMENTS), far_guess, full=True)
        assert m is not None
        dt, dth = _errors(true_rel, m.relative)
        assert dt < 0.01 and dth < 0.2
    assert b.window_sum == 0.0  # a full search has no window


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(2.6, 4.4),
    y=st.floats(2.6, 3.4),
    yaw=st.floats(-math.pi, math.pi),
    dx=st.floats(-0.8, 0.8),
    dy=st.floats(-0.8, 0.8),
    dyaw=st.floats(-0.35, 0.35),  # inside the default 30° window
)
def test_any_pose_in_the_room_from_a_drifted_guess(
    submap: Submap,
    builder: ConstraintBuilder,
    x: float,
    y: float,
    yaw: float,
    dx: float,
    dy: float,
    dyaw: float,
) -> None:
    truth = np.array([x, y, yaw])
    true_rel = se2.between(submap.local_pose, truth)
    guess = se2.compose(true_rel, [dx, dy, dyaw])
    with np.errstate(over="ignore"):  # the ray caster, on beams parallel to a wall
        pts = scan_points(truth, SEGMENTS)
    m = builder.match(0, submap, pts, guess)
    assert m is not None and m.score >= builder.options.min_score
    dt, dth = _errors(true_rel, m.relative)
    assert dt < 0.02 and dth < 0.5, (dt, dth, m.score)


# --- sampling ----------------------------------------------------------------------------------


def test_default_ratio_samples_three_in_ten_evenly() -> None:
    b = ConstraintBuilder(ConstraintBuilderOptions())  # sampling_ratio 0.3
    got = [b.sample(0) for _ in range(20)]
    assert sum(got) == 6
    assert [k for k, g in enumerate(got) if g] == [0, 3, 6, 10, 13, 16]


def test_each_submap_has_its_own_sampler() -> None:
    b = ConstraintBuilder(ConstraintBuilderOptions(sampling_ratio=0.5))
    assert b.sample(0) and not b.sample(0)
    assert b.sample(1)  # a new submap starts afresh, whatever submap 0 did
    assert b.sample(0) and not b.sample(1)


@pytest.mark.parametrize(("ratio", "expected"), [(0.0, 0), (1.0, 50)])
def test_ratio_zero_never_samples_and_one_always(ratio: float, expected: int) -> None:
    b = ConstraintBuilder(ConstraintBuilderOptions(sampling_ratio=ratio))
    assert sum(b.sample(3) for _ in range(50)) == expected


@given(ratio=st.floats(0.0, 1.0), n=st.integers(1, 400))
def test_sampler_keeps_the_ratio_at_every_pulse(ratio: float, n: int) -> None:
    s = FixedRatioSampler(ratio)
    taken = 0
    for k in range(1, n + 1):
        taken += s.pulse()
        # never behind the ratio, never a whole sample ahead of it
        assert ratio * k - 1e-9 <= taken <= ratio * k + 1.0, (k, taken)
        assert (s.pulses, s.samples) == (k, taken)
    if ratio > 0.0:
        assert taken >= 1  # the first pulse is always sampled
