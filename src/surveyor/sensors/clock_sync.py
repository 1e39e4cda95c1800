"""Sensor clock offsets to a reference sensor, estimated from arrays collected in one log pass.

An offset is the number of seconds *added* to a topic's header stamps to put them on the
reference sensor's clock (by default the LaserScan's). Methods:

* ``first`` (seed 000, Alg. 2): the first message of every sensor was sensed at the same moment,
  so ``offset = first_stamp(reference) - first_stamp(topic)``. Exact only if the sensors started
  together; its error is their start-up difference.
* ``receive``: the recorder's clock is common to all topics, so the median of ``stamp - receive``
  per topic is that sensor's clock offset to the recorder (plus its median transport latency);
  ``offset = median(reference) - median(topic)``. A log whose receive times are copies of the
  stamps (``stamp - receive`` zero everywhere, e.g. bags converted from CARMEN) carries no
  receive information and is detected as such.
* ``motion``: the IMU's yaw rate and the yaw rate of an odometry topic (whose offset is known)
  are cross-correlated (when the reference itself has a yaw rate, e.g. an IMU, every topic
  with one is aligned with it instead). The lag of the correlation peak, refined to sub-sample
  by a parabola, corrects the coarse estimate (as in ``auto``) by up to ``max_lag_s``. Both
  signals go through the same processing (heading → uniform grid → central difference over
  ``motion_smoothing_s``, widened to the signals' sampling), so filtering adds no relative
  delay. The most accurate method when the robot turns; when it cannot be trusted (too little
  turning, weak correlation, the two halves of the log disagreeing) the detail says why and
  the coarse estimate stays.
* ``auto``: the coarse estimate as for ``motion`` (``receive`` if the log has receive
  information, else "same clock" for a topic whose first stamp is within
  ``same_clock_tolerance_s`` of the reference's or whose stamps cover at least half of the
  same time span, else ``first``), then ``motion`` wherever it passes its quality gates.
* ``none``: all offsets zero (unless given in ``offsets``).

Confidence is a number in [0, 1]: for ``motion`` the normalized correlation at the peak; for
``receive`` ``1 / (1 + spread / 10 ms)`` with ``spread`` the robust standard deviation of
``stamp - receive`` of the topic and the reference together (delivery jitter); fixed values
for the assumptions (``same_clock`` 0.5, ``first`` 0.3, ``none`` 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.core.messages import (
    Imu,
    LaserScan,
    Message,
    Odometry,
    PointCloud,
    TransformStamped,
)
from surveyor.sensors.yaw_rate_lag import YawSignal, estimate_lag

SyncMethod = Literal["auto", "first", "receive", "motion", "none"]

_RECEIVE_JITTER_SCALE_S = 0.01  # spread at which a receive estimate gets confidence 0.5


class ClockSyncOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    method: SyncMethod = "auto"
    reference_topic: str | None = Field(
        None, description="clock every topic is put on; default: the (first) LaserScan topic"
    )
    offsets: dict[str, float] = Field(
        default_factory=dict, description="known offsets (topic -> s), used as given"
    )
    max_lag_s: float = Field(2.0, gt=0, description="motion: search +- this around the coarse")
    same_clock_tolerance_s: float = Field(
        1.0, ge=0, description="auto: first stamps this close to the reference's = same clock"
    )
    motion_grid_s: float = Field(0.005, gt=0, description="motion: resampling period")
    motion_smoothing_s: float = Field(
        0.1, gt=0, description="motion: span of the central difference giving yaw rates"
    )
    min_correlation: float = Field(0.5, ge=0, le=1, description="motion: accept above this")
    min_yaw_rate_std: float = Field(
        0.05, ge=0, description="motion: rad/s of yaw-rate spread needed (the robot must turn)"
    )
    min_overlap_s: float = Field(10.0, gt=0, description="motion: common signal length needed")
    max_halves_disagreement_s: float = Field(
        0.02, gt=0, description="motion: the two halves of the log must agree this well"
    )
    receive_zero_s: float = Field(
        1e-6, gt=0, description="|stamp - receive| below this counts as 'receive = stamp'"
    )


@dataclass(slots=True)
class ClockOffset:
    seconds: float  # added to the topic's stamps
    method: str  # reference, fixed, none, first, same_clock, receive, motion
    confidence: float  # 0..1, see the module doc
    partner: str | None = None  # motion: the topic the yaw rate was aligned with
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "seconds": self.seconds,
            "method": self.method,
            "confidence": round(self.confidence, 4),
        }
        if self.partner:
            out["partner"] = self.partner
        if self.detail:
            out["detail"] = self.detail
        return out


@dataclass(slots=True)
class TopicSamples:
    """What the estimator needs of one topic, as arrays in log order."""

    topic: str
    kind: str  # core message class name
    stamps: F64
    receive: F64
    yaw: F64 | None = None  # (N,) heading (rad) at the stamps: odometry poses
    gyro: F64 | None = None  # (N, 3) angular velocity (rad/s) at the stamps: IMU
    order: NDArray[np.int64] | None = None  # position of each sample in the log pass


@dataclass
class _Acc:
    kind: str
    stamps: list[float] = field(default_factory=list)
    receive: list[float] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)
    gyro: list[float] = field(default_factory=list)
    order: list[int] = field(default_factory=list)


class SampleCollector:
    """Collects :class:`TopicSamples` while the caller streams a log once (``add`` per message).

    Static transforms and zero stamps (unset headers) carry no clock information and are left
    out. Each sample remembers its position among all messages added (``order``). Memory: a
    few numbers per message.
    """

    def __init__(self) -> None:
        self._accs: dict[str, _Acc] = {}
        self._n = 0

    def add(self, topic: str, msg: Message, receive: float) -> None:
        n = self._n
        self._n = n + 1
        if isinstance(msg, TransformStamped) and msg.static:
            return
        stamp = msg.stamp
        if stamp == 0.0 or not math.isfinite(stamp):
            return
        acc = self._accs.get(topic)
        if acc is None:
            acc = self._accs[topic] = _Acc(type(msg).__name__)
        acc.stamps.append(stamp)
        acc.receive.append(receive)
        acc.order.append(n)
        if isinstance(msg, Imu):
            acc.gyro.extend(msg.angular_velocity[:3].tolist())
        elif isinstance(msg, Odometry):
            x, y, z, w = msg.orientation
            acc.yaw.append(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))

    def samples(self) -> dict[str, TopicSamples]:
        out = {}
        for topic, a in self._accs.items():
            n = len(a.stamps)
            gyro = np.asarray(a.gyro, dtype=np.float64).reshape(-1, 3) if a.gyro else None
            yaw = np.asarray(a.yaw, dtype=np.float64) if a.yaw else None
            out[topic] = TopicSamples(
                topic=topic,
                kind=a.kind,
                stamps=np.asarray(a.stamps, dtype=np.float64),
                receive=np.asarray(a.receive, dtype=np.float64),
                yaw=yaw if yaw is not None and len(yaw) == n else None,
                gyro=gyro if gyro is not None and len(gyro) == n else None,
                order=np.asarray(a.order, dtype=np.int64),
            )
        return out


def default_reference(kinds: Mapping[str, str]) -> str | None:
    """The first LaserScan topic (by name), else the first PointCloud, else the first topic."""
    for wanted in (LaserScan.__name__, PointCloud.__name__):
        names = sorted(t for t, k in kinds.items() if k == wanted)
        if names:
            return names[0]
    names = sorted(t for t, k in kinds.items() if k != TransformStamped.__name__) or sorted(kinds)
    return names[0] if names else None


# --- coarse methods ----------------------------------------------------------------------------


@dataclass(slots=True)
class _Stats:
    first: float
    last: float
    d_median: float  # median(stamp - receive)
    d_spread: float  # robust std of stamp - receive
    receive_is_stamp: bool  # stamp - receive is ~0 for (nearly) every message


def _stats(s: TopicSamples, zero_s: float) -> _Stats:
    d = s.stamps - s.receive
    med = float(np.median(d))
    mad = float(np.median(np.abs(d - med)))
    return _Stats(
        first=float(s.stamps.min()),
        last=float(s.stamps.max()),
        d_median=med,
        d_spread=1.4826 * mad,
        receive_is_stamp=bool(np.mean(np.abs(d) <= zero_s) >= 0.99),
    )


def _receive_offset(st: _Stats, ref: _Stats, zero_s: float) -> ClockOffset:
    spread = math.hypot(st.d_spread, ref.d_spread)
    conf = 1.0 / (1.0 + spread / _RECEIVE_JITTER_SCALE_S)
    detail = f"median(stamp - receive) {st.d_median:+.6f} s, spread {spread * 1e3:.2f} ms"
    offset = ref.d_median - st.d_median
    # Below this the difference is the stamps' float rounding (0.24 us at 1e9 s), not a clock;
    # shifting by it would reorder stamps that were equal (a scan and the odometry stamped with
    # it), and SLAM follows that order.
    if abs(offset) <= zero_s:
        offset = 0.0
    return ClockOffset(offset, "receive", conf, detail=detail)


def _first_offset(st: _Stats, ref: _Stats) -> ClockOffset:
    return ClockOffset(ref.first - st.first, "first", 0.3, detail="first messages taken as same")


def _coarse(st: _Stats, ref: _Stats, informative: bool, opt: ClockSyncOptions) -> ClockOffset:
    if opt.method == "first":
        return _first_offset(st, ref)
    if opt.method == "receive":
        if informative:
            return _receive_offset(st, ref, opt.receive_zero_s)
        return ClockOffset(0.0, "receive", 0.0, detail="receive times are copies of the stamps")
    # auto / motion: the best estimate that needs no motion
    if informative:
        return _receive_offset(st, ref, opt.receive_zero_s)
    gap = ref.first - st.first
    if abs(gap) <= opt.same_clock_tolerance_s:
        return ClockOffset(0.0, "same_clock", 0.5, detail=f"first stamps {gap:+.3f} s apart")
    # Sensors that start at different moments on one clock still cover the same stretch of
    # time; another clock puts a sensor's stamps beside the reference's, not over them.
    overlap = min(st.last, ref.last) - max(st.first, ref.first)
    shorter = min(st.last - st.first, ref.last - ref.first)
    if shorter > 0 and overlap >= 0.5 * shorter:
        what = f"first stamps {gap:+.3f} s apart, spans overlap {overlap:.0f} s"
        return ClockOffset(0.0, "same_clock", 0.5, detail=what)
    return _first_offset(st, ref)


# --- motion ------------------------------------------------------------------------------------


def heading_signal(s: TopicSamples) -> YawSignal | None:
    """The heading of a topic with yaw (odometry) or gyro (IMU) samples, sorted by time."""
    order = np.argsort(s.stamps, kind="stable")
    t = s.stamps[order]
    if s.yaw is not None:
        a = np.unwrap(s.yaw[order])
    elif s.gyro is not None:
        g = s.gyro[order]
        # The axis that moves most is the yaw axis (an IMU mounted sideways still works);
        # a reversed axis shows up as a negative correlation.
        axis = int(np.argmax(np.mean(g * g, axis=0)))
        w = g[:, axis]
        a = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    else:
        return None
    keep = np.concatenate([[True], np.diff(t) > 0])  # duplicated stamps: keep the first
    t, a = t[keep], a[keep]
    if len(t) < 10:
        return None
    return YawSignal(t, a)


# --- the estimator -----------------------------------------------------------------------------


def estimate_clock_offsets(
    samples: Mapping[str, TopicSamples], options: ClockSyncOptions | None = None
) -> dict[str, ClockOffset]:
    """Offset of every topic in ``samples`` to the reference topic's clock (see module doc)."""
    opt = options or ClockSyncOptions()
    samples = {t: s for t, s in samples.items() if len(s.stamps)}
    if not samples:
        return {}
    ref = opt.reference_topic or default_reference({t: s.kind for t, s in samples.items()})
    if ref is None or ref not in samples:
        ref = default_reference({t: s.kind for t, s in samples.items()})
    assert ref is not None
    stats = {t: _stats(s, opt.receive_zero_s) for t, s in samples.items()}
    # Receive times mean something unless every topic's are copies of its stamps (a stamp
    # equal to its receive time is also what a sensor on the recorder's clock gives).
    informative = not all(st.receive_is_stamp for st in stats.values())
    out: dict[str, ClockOffset] = {ref: ClockOffset(0.0, "reference", 1.0)}
    for topic in sorted(samples):
        if topic == ref:
            continue
        if topic in opt.offsets:
            out[topic] = ClockOffset(float(opt.offsets[topic]), "fixed", 1.0, detail="given")
        elif opt.method == "none":
            out[topic] = ClockOffset(0.0, "none", 0.0)
        else:
            out[topic] = _coarse(stats[topic], stats[ref], informative, opt)
    if opt.method in ("auto", "motion"):
        _refine_by_motion(samples, ref, out, opt)
    return out


def _refine_by_motion(
    samples: Mapping[str, TopicSamples],
    ref: str,
    out: dict[str, ClockOffset],
    opt: ClockSyncOptions,
) -> None:
    """Correct offsets by aligning yaw rates: with the reference's own when it has one (an IMU
    as reference), else IMUs with the odometry topic that has the most samples."""
    signals = {t: sig for t, s in samples.items() if (sig := heading_signal(s)) is not None}
    if ref in signals:
        pairs = [(t, ref) for t in sorted(signals) if t != ref]
    else:
        odoms = sorted(
            (t for t in signals if samples[t].kind == Odometry.__name__),
            key=lambda t: (-len(samples[t].stamps), t),
        )
        imus = sorted(t for t in signals if samples[t].kind == Imu.__name__)
        pairs = [(t, odoms[0] if odoms else None) for t in imus]
    for topic, partner in pairs:
        coarse = out[topic]
        if coarse.method == "fixed":
            continue
        sep = "; " if coarse.detail else ""
        if partner is None:
            coarse.detail += f"{sep}motion: no odometry to align with"
            continue
        est = estimate_lag(
            signals[partner].shifted(out[partner].seconds),
            signals[topic].shifted(coarse.seconds),
            opt,
        )
        halves = "" if est.spread is None else f", halves differ {est.spread * 1e3:.1f} ms"
        what = (
            f"motion vs {partner}: lag {est.lag * 1e3:+.1f} ms, r {est.correlation:+.2f}, "
            f"yaw-rate spread {est.excitation:.2f} rad/s over {est.overlap_s:.0f} s{halves}"
        )
        if est.ok:
            prior = f"{coarse.method} {coarse.seconds:+.6f} s"
            out[topic] = ClockOffset(
                coarse.seconds + est.lag,
                "motion",
                min(1.0, abs(est.correlation)),
                partner=partner,
                detail=f"{what}; from {prior}",
            )
        else:
            coarse.detail += f"{sep}{what}: not used ({est.why})"


def apply(topic: str, msg: Message, offsets: Mapping[str, float]) -> Message:
    """Shift ``msg``'s stamp (in place) by its topic's offset; static transforms stay put."""
    off = offsets.get(topic, 0.0)
    if off and not (isinstance(msg, TransformStamped) and msg.static):
        msg.stamp += off
    return msg


def offsets_in_seconds(offsets: Mapping[str, ClockOffset]) -> dict[str, float]:
    return {t: o.seconds for t, o in offsets.items()}
