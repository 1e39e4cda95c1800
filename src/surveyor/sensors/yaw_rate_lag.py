"""Time lag between two headings' yaw rates, by normalized cross-correlation.

Both headings are resampled on one uniform grid and differentiated over the same span, so the
processing delays neither relative to the other; the lag of the correlation peak (refined to
sub-sample by a parabola) is where the target's yaw rate best fits the partner's. The lag is
trusted only when the robot turned enough, the peak is strong, inside the search, and the two
halves of the overlap agree on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.signal import correlate

from surveyor.core.arrays import F64

_MAX_GRID = 1 << 22  # motion grid points (FFT size stays well under a second)
_MAX_GAP_S = 0.5  # grid points inside a longer sampling gap carry no yaw rate


class LagSearchOptions(Protocol):
    """The settings :func:`estimate_lag` reads (``ClockSyncOptions`` has them, documented)."""

    max_lag_s: float
    motion_grid_s: float
    motion_smoothing_s: float
    min_correlation: float
    min_yaw_rate_std: float
    min_overlap_s: float
    max_halves_disagreement_s: float


@dataclass(slots=True)
class YawSignal:
    """Heading of one topic over time, sorted, on some clock."""

    t: F64
    heading: F64  # unwrapped (rad)

    def shifted(self, offset: float) -> YawSignal:
        return YawSignal(self.t + offset, self.heading)


@dataclass(slots=True)
class ClockLagEstimate:
    """Result of aligning a target's yaw rate with a partner's on the partner's (shifted) clock."""

    lag: float  # s to add to the target's (already shifted) stamps
    correlation: float  # normalized, at the peak (negative: target axis reversed)
    excitation: float  # rad/s, yaw-rate spread of the partner over the overlap
    overlap_s: float
    ok: bool
    why: str = ""
    halves: tuple[float, float] | None = None  # lags found on each half of the overlap

    @property
    def spread(self) -> float | None:
        """Disagreement of the two halves (s): a rough, honest uncertainty."""
        return None if self.halves is None else abs(self.halves[0] - self.halves[1])


def _valid_on_grid(t: F64, grid: F64, h: float) -> NDArray[np.bool_]:
    valid = (grid - h >= t[0]) & (grid + h <= t[-1])
    i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
    return valid & ((t[i] - t[i - 1]) <= _MAX_GAP_S)


def _diff_on_grid(t: F64, a: F64, grid: F64, h: float) -> F64:
    """Central difference of ``a(t)`` over ``±h`` at the grid points."""
    return (np.interp(grid + h, t, a) - np.interp(grid - h, t, a)) / (2.0 * h)


def _spacing(t: F64) -> float:
    """Typical longest sample interval (90th percentile), gaps where nothing is used aside."""
    d = np.diff(t)
    d = d[d <= _MAX_GAP_S]
    return float(np.percentile(d, 90)) if len(d) else 0.0


def _xcorr(a: F64, b: F64) -> F64:
    """``c[m] = sum_l a[l] b[l - m]`` for lags ``m = -(n-1) .. n-1`` (index ``n - 1`` is 0)."""
    return correlate(a, b, mode="full", method="fft")


def estimate_lag(
    partner: YawSignal, target: YawSignal, opt: LagSearchOptions, check_halves: bool = True
) -> ClockLagEstimate:
    """Lag ``L`` maximizing the fit of partner rate(t) by target rate(t - L), ``|L| <= max_lag``.

    Both signals must already be on (about) the same clock. The normalized cross-correlation
    of the mean-free yaw rates over their overlap is computed for all lags at once (FFT); the
    peak is refined by a parabola through its neighbours. A broad peak (yaw rates that do not
    match well, e.g. skid-steer odometry overstating turns) has a high but meaningless maximum;
    so the lag is also estimated on each half of the partner's span, and the halves must agree
    within ``max_halves_disagreement_s`` (skipped when a half is shorter than
    ``min_overlap_s`` or the robot did not turn in it). The odometry's speed (which
    wheel-radius errors follow) is not regressed out: where speed and turning go together
    (slowing down in turns) that removes most of the signal and biases the peak.
    """
    # The difference span must cover the sampling: over gaps between samples the heading is a
    # straight line, and a rate box narrower than the gap would weigh the signals unequally
    # (bursty delivery-time stamps leave gaps of several periods between the bursts).
    h = max(0.5 * opt.motion_smoothing_s, _spacing(partner.t), _spacing(target.t))
    start = min(partner.t[0], target.t[0]) - h
    end = max(partner.t[-1], target.t[-1]) + h
    span = end - start
    if not math.isfinite(span) or span <= 0:
        return ClockLagEstimate(0.0, 0.0, 0.0, 0.0, False, "no common time span")
    dt = max(opt.motion_grid_s, span / _MAX_GRID)
    grid = start + dt * np.arange(int(span / dt) + 1)
    mp = _valid_on_grid(partner.t, grid, h)
    mq = _valid_on_grid(target.t, grid, h)
    if mp.sum() < 3 or mq.sum() < 3:
        return ClockLagEstimate(0.0, 0.0, 0.0, 0.0, False, "too few samples")
    p = _diff_on_grid(partner.t, partner.heading, grid, h)
    p = np.where(mp, p - p[mp].mean(), 0.0)
    q = _diff_on_grid(target.t, target.heading, grid, h)
    q = np.where(mq, q - q[mq].mean(), 0.0)
    fp, fq = mp.astype(np.float64), mq.astype(np.float64)
    n = len(grid)
    max_m = min(int(opt.max_lag_s / dt), n - 2)
    sl = slice(n - 1 - max_m, n + max_m)  # lags -max_m .. +max_m
    num = _xcorr(p, q)[sl]
    e_p = _xcorr(p * p, fq)[sl]  # partner energy where the shifted target exists
    e_q = _xcorr(fp, q * q)[sl]  # shifted target energy where the partner exists
    both = _xcorr(fp, fq)[sl]
    usable = (both >= opt.min_overlap_s / dt) & (e_p > 0) & (e_q > 0)
    if not usable.any():
        overlap = float(both.max()) * dt if len(both) else 0.0
        if overlap >= opt.min_overlap_s:
            why = "too little turning (no yaw-rate variation)"
        else:
            why = f"overlap {overlap:.1f} s too short"
        return ClockLagEstimate(0.0, 0.0, 0.0, overlap, False, why)
    r = np.zeros_like(num)
    r[usable] = num[usable] / np.sqrt(e_p[usable] * e_q[usable])
    k = int(np.argmax(np.abs(r)))
    peak = float(r[k])
    frac = 0.0
    if 0 < k < len(r) - 1 and usable[k - 1] and usable[k + 1]:
        y0, y1, y2 = abs(r[k - 1]), abs(r[k]), abs(r[k + 1])
        den = y0 - 2.0 * y1 + y2
        if den < 0:
            frac = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
    lag = (k - max_m + frac) * dt
    m = k - max_m
    common = mp & (np.roll(mq, m) if abs(m) < n else np.zeros_like(mq))
    excitation = float(np.std(p[common])) if common.any() else 0.0
    est = ClockLagEstimate(lag, peak, excitation, float(both[k]) * dt, True)
    if excitation < opt.min_yaw_rate_std:
        est.ok, est.why = False, f"too little turning (yaw-rate spread {excitation:.3f} rad/s)"
    elif abs(peak) < opt.min_correlation:
        est.ok, est.why = False, f"weak correlation {abs(peak):.2f}"
    elif max_m > 0 and abs(m) >= max_m:
        est.ok, est.why = False, f"peak at the edge of the +-{opt.max_lag_s:g} s search"
    if est.ok and check_halves:
        _check_halves(partner, target, opt, est)
    return est


def _check_halves(
    partner: YawSignal, target: YawSignal, opt: LagSearchOptions, est: ClockLagEstimate
) -> None:
    lo, hi = max(partner.t[0], target.t[0]), min(partner.t[-1], target.t[-1])
    if hi - lo < 2.0 * opt.min_overlap_s:
        return
    mid = 0.5 * (lo + hi)
    lags = []
    for keep in (partner.t <= mid, partner.t > mid):
        if keep.sum() < 10:
            return
        half = estimate_lag(YawSignal(partner.t[keep], partner.heading[keep]), target, opt, False)
        if not half.ok and half.why.startswith("too little turning"):
            return  # the robot turned in one half only: that half can neither confirm nor deny
        if not half.ok:
            est.ok, est.why = False, f"one half of the log does not confirm it ({half.why})"
            return
        lags.append(half.lag)
    est.halves = (lags[0], lags[1])
    spread = abs(lags[0] - lags[1])
    if spread > opt.max_halves_disagreement_s:
        est.ok = False
        est.why = f"the two halves of the log disagree by {spread * 1e3:.0f} ms"
