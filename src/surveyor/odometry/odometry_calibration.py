"""Online calibration of wheel odometry's systematic errors against scan-matched motion.

Wheel odometry is wrong in repeatable ways: a wheel-radius error scales every distance, unequal
wheels or a wrong wheel base turn the robot a little per metre and scale every turn. Scan
matching sees the true motion wherever the walls constrain it. Comparing the two over the
recent past gives three numbers — distance scale, turn scale, heading drift per metre — and
odometry corrected by them predicts the next scan better, so the matcher starts closer to the
truth and its window and prior can stay tight.

The estimate is a least-squares fit over the recent motion (older pairs fade out over
``memory_m`` metres of travel), pulled toward "no error" by a prior worth ``prior_m`` metres
of travel; increments on which odometry and matching disagree grossly (a slip, a failed match)
are left out. It applies once ``min_distance_m`` metres have been compared.

What is left after the correction is noise, and its size is measured too (``heading_noise``):
how far a prior-free search turns each scan away from the corrected odometry's heading, modelled
as a variance growing with the step's turn and distance (a constant for the matching's own
noise). Not from the matched poses: a heading prior built on the noise pulls them toward the
prediction, and the noise would then seem to shrink with every scan.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import scipy.optimize
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64

# rad²/m: the turn-scale prior per metre of prior_m (a robot turns about 0.2 rad per metre).
TURN_PRIOR = 0.05
MIN_LENGTH = 0.05  # m: shorter increments (turns on the spot) weigh as much as this one
MIN_TURN_VARIANCE = 1e-10  # rad², numerical floor of the fitted heading noise
# Prior-free deviations the heading-noise model needs: three variances are fitted, and a
# handful of quiet steps would make noisy odometry look good.
MIN_NOISE_SAMPLES = 50


class OdometryCalibrationOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # Correct the odometry prediction by the scale and drift estimated from matched motion.
    enabled: bool = False
    # Metres of travel over which older motion pairs fade out of the estimate (1/e).
    memory_m: float = Field(50.0, gt=0.0)
    # Metres of comparison before the estimate is applied.
    min_distance_m: float = Field(10.0, ge=0.0)
    # Strength of the pull toward no error, as metres of travel that showed none.
    prior_m: float = Field(5.0, gt=0.0)
    # Largest |scale − 1| (distance and turn) and |drift| (rad/m) the estimate may reach.
    max_scale_error: float = Field(0.1, gt=0.0)
    max_drift_per_m: float = Field(math.radians(3.0), gt=0.0)
    # An increment is left out when matching and odometry differ by more than this fraction
    # of its length plus 0.05 m, or by more than this fraction of its turn plus 2°.
    outlier_fraction: float = Field(0.3, gt=0.0)


class OdometryCalibration:
    """Distance scale, turn scale and heading drift per metre of a robot's odometry."""

    def __init__(self, options: OdometryCalibrationOptions | None = None) -> None:
        self.options = options or OdometryCalibrationOptions()
        o = self.options
        # Normal equations of the two fits, each increment weighted by 1/length (odometry
        # noise grows like a random walk with distance), with the prior folded in: distance
        # scale (one unknown) and turn (turn scale, drift per metre; features [dθ, d]).
        self._prior_tt = np.diag([TURN_PRIOR * o.prior_m, o.prior_m])
        self._prior_tm = np.array([TURN_PRIOR * o.prior_m, 0.0])
        self._dd = o.prior_m
        self._dm = o.prior_m
        self._tt = self._prior_tt.copy()
        self._tm = self._prior_tm.copy()
        # Recent steps (odometry distance, odometry turn, heading deviation of a prior-free
        # match, odometry travelled when added) for the heading-noise model.
        self._rows: deque[tuple[float, float, float, float]] = deque()
        self._turn_noise: F64 | None = None
        self.distance = 0.0  # m of odometry compared so far
        self.used = 0
        self.rejected = 0

    @property
    def active(self) -> bool:
        return self.options.enabled and self.distance >= self.options.min_distance_m

    def add(self, odom: F64, matched: F64) -> None:
        """One increment (dx, dy, dθ, in the start pose's frame) by odometry and by matching."""
        o = self.options
        d = math.hypot(odom[0], odom[1])
        if d < 1e-3 and abs(odom[2]) < 1e-3:
            return  # standing: nothing to compare
        gap = math.hypot(matched[0] - odom[0], matched[1] - odom[1])
        turn_gap = abs(math.remainder(matched[2] - odom[2], 2 * math.pi))
        if gap > o.outlier_fraction * d + 0.05 or turn_gap > (
            o.outlier_fraction * abs(odom[2]) + math.radians(2.0)
        ):
            self.rejected += 1
            return
        fade = math.exp(-d / o.memory_m)
        w = 1.0 / max(d, MIN_LENGTH)
        along = (matched[0] * odom[0] + matched[1] * odom[1]) / d if d > 0 else 0.0
        # Faded toward the prior, not toward zero, so the prior keeps its weight.
        self._dd = fade * (self._dd - o.prior_m) + o.prior_m + w * d * d
        self._dm = fade * (self._dm - o.prior_m) + o.prior_m + w * d * along
        f = np.array([odom[2], d])
        self._tt = fade * (self._tt - self._prior_tt) + self._prior_tt + w * np.outer(f, f)
        self._tm = fade * (self._tm - self._prior_tm) + self._prior_tm + w * f * matched[2]
        self.distance += d
        self.used += 1

    def parameters(self) -> tuple[float, float, float]:
        """(distance scale, turn scale, drift rad/m): matched ≈ (s·dx, s·dy, r·dθ + b·d)."""
        o = self.options
        s = self._dm / self._dd
        r, b = np.linalg.solve(self._tt, self._tm)
        lim = o.max_scale_error
        return (
            float(np.clip(s, 1 - lim, 1 + lim)),
            float(np.clip(r, 1 - lim, 1 + lim)),
            float(np.clip(b, -o.max_drift_per_m, o.max_drift_per_m)),
        )

    def add_heading_deviation(self, odom: F64, deviation: float) -> None:
        """How far (rad) a prior-free scan match turned away from the heading the corrected
        odometry predicted over the step ``odom`` (dx, dy, dθ): the heading-noise data. Kept
        apart from the matched poses, which a prior on the heading pulls toward the
        prediction and would make the noise look smaller than it is."""
        if not math.isfinite(deviation):
            return
        d = math.hypot(odom[0], odom[1])
        self._rows.append((d, float(odom[2]), deviation, self.distance))
        while self.distance - self._rows[0][3] > 7.0 * self.options.memory_m:
            self._rows.popleft()  # faded below e^-7
        self._turn_noise = None

    def heading_noise(self, distance: float, turn: float) -> float | None:
        """1σ (rad) of the corrected odometry's heading change against a prior-free match over
        a step of ``distance`` m and ``turn`` rad, as measured on the recent steps (None until
        the calibration is active and has MIN_NOISE_SAMPLES of them)."""
        if not self.active or len(self._rows) < MIN_NOISE_SAMPLES:
            return None
        c = self.turn_noise_model()
        return math.sqrt(c[0] + c[1] * turn * turn + c[2] * distance * distance)

    def turn_noise_model(self) -> F64:
        """The heading disagreement's variance model: rad², rad² per rad² turned, rad² per m²
        driven, fitted (non-negative, faded as the estimate) to the squared deviations."""
        if self._turn_noise is None:
            d, turn, deviation, at = np.array(self._rows).reshape(-1, 4).T
            fade = np.exp(-0.5 * (self.distance - at) / self.options.memory_m)  # √ of the weight
            model = np.column_stack([np.ones(len(d)), turn**2, d**2])
            r2 = deviation**2
            c = np.zeros(3)
            if len(d):
                c = scipy.optimize.nnls(model * fade[:, None], r2 * fade)[0]
            c[0] = max(c[0], MIN_TURN_VARIANCE)
            self._turn_noise = c
        return self._turn_noise

    def correct(self, odom: F64) -> F64:
        """The odometry increment with its estimated errors taken out (as is until active)."""
        if not self.active:
            return odom
        s, r, b = self.parameters()
        d = math.hypot(odom[0], odom[1])
        return np.array([s * odom[0], s * odom[1], r * odom[2] + b * d])

    def summary(self) -> dict[str, float | int | bool | list[float]]:
        s, r, b = self.parameters()
        return {
            "applied": self.active,
            "distance_scale": s,
            "turn_scale": r,
            "drift_deg_per_m": math.degrees(b),
            # 1σ of the heading disagreement left: deg, deg per rad turned, deg per m driven
            # (the three add in quadrature).
            "heading_noise_deg": [math.degrees(math.sqrt(c)) for c in self.turn_noise_model()],
            "compared_m": self.distance,
            "increments_used": self.used,
            "increments_rejected": self.rejected,
        }
