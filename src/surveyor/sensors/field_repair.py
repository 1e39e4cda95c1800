"""Repair the fields of sensor messages that make SLAM front-ends reject or misuse them.

Per message, in this order (each repair counted by kind in :attr:`FieldRepair.repaired`,
every message it removes in :attr:`FieldRepair.removed` by topic):

* ``zero_stamp``: a header stamp of 0 (unset) becomes the log receive time when there is one;
  otherwise the message is removed (nothing can place it in time);
* ``frame_id``: ``frame_ids`` maps topics to the frame their messages should carry (seed 000
  Table 3: an IMU with an empty frame gets ``imu_link``); an empty frame id on any other topic
  gets the default for its message kind (``default_frame_ids``);
* ``orientation``: an IMU quaternion that is all zeros or not finite means "no orientation"
  (REP 145) and becomes ``None``; one that is merely not unit length is normalized
  (``orientation_normalized``). An odometry pose or transform whose quaternion is unusable
  cannot be repaired: removed (``invalid``);
* ``invalid``: IMU rates/accelerations, odometry positions or fix coordinates that are not
  finite, or a scan without a usable angle increment: removed;
* ``ranges`` / ``range_beams``: NaN, -inf and negative ranges are "no return"; they become
  ``bad_ranges`` (NaN by default: neither a hit nor free space, what Cartographer does with
  them; ``inf`` makes them REP 117 "nothing within range", i.e. free space up to the maximum
  range, which wrongly clears space behind a dropout). ``+inf`` already is the standard "no
  return" and is kept. Scan limits that are not usable (``range_min`` NaN/negative,
  ``range_max`` NaN or not above ``range_min``) are reset (``scan_limits``);
* ``covariance``: a GPS fix without a covariance (or with a non-finite one) gets
  ``navsat_covariance`` (diagonal, m²). Core IMU and odometry messages carry no covariances,
  so there is nothing to repair for them here;
* ``duplicate_stamp``: a message with the same stamp as a recent one of its stream is dropped
  (``duplicates="drop"``, a duplicated delivery) or moved 1 µs later (``"nudge"``).

Messages are repaired in place (the caller owns them) and returned, or ``None`` when removed.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.messages import (
    Imu,
    LaserScan,
    Message,
    NavSatFix,
    Odometry,
    PointCloud,
    PoseStamped,
    TransformStamped,
    Twist,
)

_DUPLICATE_MEMORY = 16  # recent stamps remembered per stream
_NUDGE_S = 1e-6


def _default_frames() -> dict[str, str]:
    return {
        "Imu": "imu_link",
        "LaserScan": "laser",
        "PointCloud": "lidar",
        "Odometry": "odom",
        "NavSatFix": "gps",
        "Twist": "base_link",
        "WheelState": "base_link",
        "PoseStamped": "map",
    }


class RepairOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    frame_ids: dict[str, str] = Field(
        default_factory=dict, description="topic -> frame id its messages get (always)"
    )
    default_frame_ids: dict[str, str] = Field(
        default_factory=_default_frames, description="message kind -> frame for empty ids"
    )
    zero_stamps: Literal["receive", "drop", "keep"] = "receive"
    bad_ranges: Literal["nan", "inf", "keep"] = "nan"
    navsat_covariance: tuple[float, float, float] | None = Field(
        (4.0, 4.0, 16.0), description="east, north, up variances (m^2) for fixes without one"
    )
    duplicates: Literal["drop", "nudge", "keep"] = "drop"


def _finite(a: np.ndarray) -> bool:
    # messages carry 3- and 4-vectors: at that size plain floats are cheaper than a numpy
    # reduction
    return all(map(math.isfinite, a.ravel().tolist()))


def _norm(q: np.ndarray) -> float:
    return math.sqrt(sum(v * v for v in q.tolist()))


class FieldRepair:
    """Stateful (duplicate detection) repair of one message stream; see the module doc."""

    def __init__(self, options: RepairOptions | None = None) -> None:
        self.options = options or RepairOptions()
        self.repaired: Counter[str] = Counter()
        self.removed: Counter[str] = Counter()
        self._recent: dict[str, deque[float]] = {}
        self._bad_value = {"nan": np.float32(np.nan), "inf": np.float32(np.inf)}.get(
            self.options.bad_ranges
        )
        cov = self.options.navsat_covariance
        self._navsat_cov = None if cov is None else np.diag(np.asarray(cov, dtype=np.float64))

    def repair(self, topic: str, msg: Message, receive_time: float | None = None) -> Message | None:
        """The repaired message, or ``None`` when it cannot be used (counted)."""
        if not self._stamp(msg, receive_time):
            return self._remove(topic, "zero_stamp")
        if isinstance(msg, TransformStamped):
            ok = self._transform(msg)
        else:
            self._frame(topic, msg)
            if isinstance(msg, LaserScan):
                ok = self._scan(msg)
            elif isinstance(msg, Imu):
                ok = self._imu(msg)
            elif isinstance(msg, Odometry):
                ok = self._odometry(msg)
            elif isinstance(msg, NavSatFix):
                ok = self._navsat(msg)
            elif isinstance(msg, Twist):
                ok = _finite(msg.linear) and _finite(msg.angular)
            elif isinstance(msg, PoseStamped):
                ok = _finite(msg.position) and _quat_ok(msg.orientation)
            elif isinstance(msg, PointCloud):
                ok = True  # the reader already drops non-finite points
            else:
                ok = True
        if not ok:
            return self._remove(topic, "invalid")
        if not self._unique_stamp(topic, msg):
            return self._remove(topic, "duplicate_stamp")
        return msg

    def counts(self) -> dict[str, int]:
        return dict(sorted(self.repaired.items()))

    # -- pieces ------------------------------------------------------------------------------

    def _remove(self, topic: str, kind: str) -> None:
        self.repaired[kind] += 1
        self.removed[topic] += 1
        return None

    def _stamp(self, msg: Message, receive_time: float | None) -> bool:
        if msg.stamp != 0.0 or (isinstance(msg, TransformStamped) and msg.static):
            return True
        mode = self.options.zero_stamps
        if mode == "keep":
            return True
        if mode == "receive" and receive_time:
            msg.stamp = float(receive_time)
            self.repaired["zero_stamp"] += 1
            return True
        return False

    def _frame(self, topic: str, msg: Message) -> None:
        want = self.options.frame_ids.get(topic)
        cur = msg.frame_id  # type: ignore[union-attr]
        if want is None and not cur:
            want = self.options.default_frame_ids.get(type(msg).__name__)
        if want is not None and want != cur:
            msg.frame_id = want  # type: ignore[union-attr]
            self.repaired["frame_id"] += 1

    def _scan(self, msg: LaserScan) -> bool:
        if not (math.isfinite(msg.angle_increment) and math.isfinite(msg.angle_min)):
            return False
        if msg.angle_increment == 0.0 and len(msg.ranges) > 1:
            return False
        lo, hi = msg.range_min, msg.range_max
        if not (lo >= 0.0):  # also catches NaN
            msg.range_min = lo = 0.0
            self.repaired["scan_limits"] += 1
        if not (hi > lo):  # NaN or not above the minimum: no usable maximum
            msg.range_max = float("inf")
            self.repaired["scan_limits"] += 1
        if self._bad_value is None:
            return True
        r = msg.ranges
        # NaN and -inf fail ">= 0"; +inf passes and is kept (REP 117 "no return").
        bad = ~(r >= 0.0)
        if self._bad_value != self._bad_value:  # NaN: beams already NaN need no change
            bad &= ~np.isnan(r)
        n = int(np.count_nonzero(bad))
        if n:
            if not r.flags.writeable:
                r = msg.ranges = r.copy()
            r[bad] = self._bad_value
            self.repaired["ranges"] += 1
            self.repaired["range_beams"] += n
        return True

    def _imu(self, msg: Imu) -> bool:
        if not (_finite(msg.angular_velocity) and _finite(msg.linear_acceleration)):
            return False
        q = msg.orientation
        if q is not None:
            n = _norm(q) if _finite(q) else 0.0
            if n == 0.0:
                msg.orientation = None
                self.repaired["orientation"] += 1
            else:
                msg.orientation = self._unit(q, n)
        return True

    def _unit(self, q: np.ndarray, n: float) -> np.ndarray:
        """``q`` (of norm ``n`` > 0) as a unit quaternion, counted when it was not one."""
        if abs(n - 1.0) <= 1e-3:
            return q
        self.repaired["orientation_normalized"] += 1
        return np.asarray(q, dtype=np.float64) / n

    def _odometry(self, msg: Odometry) -> bool:
        if not (_finite(msg.position) and _quat_ok(msg.orientation)):
            return False
        if not (_finite(msg.linear_velocity) and _finite(msg.angular_velocity)):
            return False
        msg.orientation = self._unit(msg.orientation, _norm(msg.orientation))
        return True

    def _transform(self, msg: TransformStamped) -> bool:
        if not msg.parent or not msg.child:
            return False
        if not (_finite(msg.translation) and _quat_ok(msg.rotation)):
            return False
        msg.rotation = self._unit(msg.rotation, _norm(msg.rotation))
        return True

    def _navsat(self, msg: NavSatFix) -> bool:
        if not all(math.isfinite(v) for v in (msg.latitude, msg.longitude, msg.altitude)):
            return False
        c = msg.covariance
        if (c is None or not _finite(c)) and self._navsat_cov is not None:
            msg.covariance = self._navsat_cov.copy()
            self.repaired["covariance"] += 1
        return True

    def _unique_stamp(self, topic: str, msg: Message) -> bool:
        mode = self.options.duplicates
        if mode == "keep" or (isinstance(msg, TransformStamped) and msg.static):
            return True
        key = f"{topic}\0{msg.child}" if isinstance(msg, TransformStamped) else topic
        recent = self._recent.get(key)
        if recent is None:
            recent = self._recent[key] = deque(maxlen=_DUPLICATE_MEMORY)
        stamp = msg.stamp
        if stamp in recent:
            if mode == "drop":
                return False
            while stamp in recent:
                stamp += _NUDGE_S
            msg.stamp = stamp
            self.repaired["duplicate_stamp"] += 1
        recent.append(stamp)
        return True


def _quat_ok(q: np.ndarray) -> bool:
    return _finite(q) and _norm(q) > 1e-6


def repair(topic: str, msg: Message, options: RepairOptions | None = None) -> Message | None:
    """One-off repair without duplicate memory across calls (use :class:`FieldRepair` to
    stream)."""
    return FieldRepair(options).repair(topic, msg)
