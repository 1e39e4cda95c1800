"""Choosing the correlative match of a scan among a few pose hypotheses, by one rule.

Local SLAM searches around the predicted pose. Some predictions deserve doubt: odometry can be
wrong outright (reporting forward motion while the robot backs up), a weak correlative match can
turn a scan by degrees that the wheels did not see, and a blind scan (no odometry) can follow a
scan delivered late. Each doubt adds one rival hypothesis — a pose the scan is searched around —
and every rival faces the same test: it replaces the incumbent only when its correlative score
(the mean probability of the scan's points in the submap) is higher by the doubt's margin.

The hypotheses, in order:

- ``prediction``: the search around the predicted pose (odometry, or past motion when blind).
- ``pose_only``: with odometry, the prediction from past matched poses alone, when it is more
  than ``odometry_doubt_distance`` from the odometry one.
- ``odometry_heading``: when the incumbent turns the scan more than ``rotation_doubt_angle``
  away from its prediction, the search within that angle of the prediction becomes the
  incumbent and the wide turn must beat it.
- ``skip_last``: blind scans only, when the incumbent scored below ``skip_last_below_score``:
  the prediction from the pose before the last, as if the last scan had not come.
- ``wide``: when the incumbent scored below ``wide_search_below_score``, a search around the
  prediction whose window grows with the motion predicted since the last scan
  (``wide_search_per_meter``): odometry that reported a reversal as forward motion is wrong by
  twice the step, far outside the usual window. Its winner is taken as the prediction too.
"""

from __future__ import annotations

from dataclasses import dataclass

from surveyor.core.arrays import F64
from surveyor.mapping.scan_matching.real_time_correlative import CorrelativeResult

PREDICTION = "prediction"
POSE_ONLY = "pose_only"
ODOMETRY_HEADING = "odometry_heading"
SKIP_LAST = "skip_last"
WIDE = "wide"
RIVALS = (POSE_ONLY, ODOMETRY_HEADING, SKIP_LAST, WIDE)


@dataclass(frozen=True, slots=True)
class Hypothesis:
    name: str  # which prediction it came from (one of the names above)
    prediction: F64  # the pose searched around; least squares pulls translation toward it
    match: CorrelativeResult  # the correlative search's best pose and score there

    @property
    def score(self) -> float:
        return self.match.score


def prefer(incumbent: Hypothesis, rival: Hypothesis, margin: float) -> Hypothesis:
    """The rival when its score is higher than the incumbent's by more than ``margin``."""
    return rival if rival.score > incumbent.score + margin else incumbent
