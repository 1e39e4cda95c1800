"""GPS fixes → local east/north/up metres about an origin (seed 002 §3.3, the gps_to_enu node).

Fixes are filtered first: a status below ``min_status`` (``-1`` = no fix) or a horizontal
standard deviation above ``max_horizontal_std`` drops the fix, counted per reason. The origin is
given, or the first fix that passes (the seed's "fixed location we chose as a zero"). A fix
whose covariance is missing or all zero keeps ``horizontal_std = NaN``: its noise is unknown,
and a consumer uses its configured noise instead.

This lives in ``odometry`` (not ``eval``) because the global fusion filter needs it too;
``eval.gps_comparison`` builds the comparison on top of it.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import pymap3d

from surveyor.core.arrays import F64
from surveyor.core.messages import NavSatFix

DROP_STATUS = "fix status below min_status"
DROP_COVARIANCE = "horizontal std above max_horizontal_std"
DROP_NONFINITE = "non-finite latitude/longitude/altitude"


@dataclass(frozen=True, slots=True)
class EnuFix:
    stamp: float
    enu: F64  # (3,) m
    cov: F64 | None  # (2, 2) east/north covariance, None when the fix has none


def horizontal_std(fix: NavSatFix) -> float:
    """√ of the larger east/north variance; NaN when the fix carries no (or a zero) covariance."""
    c = fix.covariance
    if c is None:
        return float("nan")
    c = np.asarray(c, dtype=np.float64).reshape(3, 3)
    var = max(float(c[0, 0]), float(c[1, 1]))
    if not math.isfinite(var) or var <= 0.0:
        return float("nan")
    return math.sqrt(var)


class GpsToEnu:
    """Streaming converter: :meth:`convert` gives the ENU fix or ``None`` (dropped, counted)."""

    def __init__(
        self,
        origin: tuple[float, float, float] | None = None,
        min_status: int = 0,
        max_horizontal_std: float = 10.0,
    ) -> None:
        self.origin = origin
        self.min_status = min_status
        self.max_horizontal_std = max_horizontal_std
        self.used = 0
        self.dropped: Counter[str] = Counter()

    def convert(self, fix: NavSatFix) -> EnuFix | None:
        lla = (fix.latitude, fix.longitude, fix.altitude)
        if not all(math.isfinite(v) for v in lla):
            self.dropped[DROP_NONFINITE] += 1
            return None
        if fix.status < self.min_status:
            self.dropped[DROP_STATUS] += 1
            return None
        std = horizontal_std(fix)
        if std > self.max_horizontal_std:  # NaN (unknown) compares False: kept
            self.dropped[DROP_COVARIANCE] += 1
            return None
        if self.origin is None:
            self.origin = (float(lla[0]), float(lla[1]), float(lla[2]))
        e, n, u = pymap3d.geodetic2enu(*lla, *self.origin)
        cov = None
        if math.isfinite(std):
            assert fix.covariance is not None
            cov = np.asarray(fix.covariance, dtype=np.float64).reshape(3, 3)[:2, :2].copy()
        self.used += 1
        return EnuFix(float(fix.stamp), np.array([float(e), float(n), float(u)]), cov)


@dataclass
class GpsTrack:
    """The usable fixes of a log in ENU about ``origin``, and what was dropped."""

    stamps: F64  # (N,)
    enu: F64  # (N, 3)
    horizontal_std: F64  # (N,), NaN where unknown
    origin: tuple[float, float, float] | None
    dropped: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def used(self) -> int:
        return len(self.stamps)


class GpsTrackBuilder:
    """Collects the converter's output into a :class:`GpsTrack` (one row per usable fix)."""

    def __init__(self, converter: GpsToEnu) -> None:
        self.converter = converter
        self._t: list[float] = []
        self._enu: list[F64] = []
        self._std: list[float] = []

    def add(self, fix: NavSatFix) -> EnuFix | None:
        out = self.converter.convert(fix)
        if out is not None:
            self._t.append(out.stamp)
            self._enu.append(out.enu)
            self._std.append(
                math.sqrt(max(out.cov[0, 0], out.cov[1, 1])) if out.cov is not None else math.nan
            )
        return out

    def track(self) -> GpsTrack:
        order = np.argsort(np.asarray(self._t, dtype=np.float64), kind="stable")
        return GpsTrack(
            stamps=np.asarray(self._t, dtype=np.float64)[order],
            enu=np.asarray(self._enu, dtype=np.float64).reshape(-1, 3)[order],
            horizontal_std=np.asarray(self._std, dtype=np.float64)[order],
            origin=self.converter.origin,
            dropped=dict(self.converter.dropped),
        )


def fixes_to_enu(
    fixes: Iterable[NavSatFix],
    origin: tuple[float, float, float] | None = None,
    min_status: int = 0,
    max_horizontal_std: float = 10.0,
) -> GpsTrack:
    """All usable ``fixes`` in ENU (origin: given, else the first usable fix)."""
    builder = GpsTrackBuilder(GpsToEnu(origin, min_status, max_horizontal_std))
    for f in fixes:
        builder.add(f)
    return builder.track()
