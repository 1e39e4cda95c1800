"""Profiles: named configuration layers chosen from a log's measured properties.

A profile is a shipped YAML file (``surveyor/configs/profiles/NAME.yaml``) whose keys replace
the defaults the user did not set. The runner measures the log, chooses a profile with the
reasons that led to it, prints both and writes them to the report; ``--profile NAME`` forces a
profile and ``--profile none`` maps without one. Nothing else changes options behind the user's
back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pydantic import BaseModel

from surveyor.core.config import apply_profile
from surveyor.core.config_docs import profile_data, profile_names
from surveyor.sensors.scan_spacing import ScanSpacing

M = TypeVar("M", bound=BaseModel)

AUTO = "auto"
NONE = "none"
DELIVERY_TIME_STAMPS = "delivery_time_stamps"
SPARSE_SCANS = "sparse_scans"
FEW_RETURNS = "few_returns"
ODOMETRY_LED = "odometry_led"
LAYER = "+"  # joins profile names applied one over the other: sparse_scans+odometry_led


@dataclass
class ScanStampProperties:
    """What the profile choice of a mapping run looks at."""

    topic: str
    burst_fraction: float  # share of consecutive scan-stamp gaps under 0.2 × the median gap
    spacing: ScanSpacing | None = None  # motion between scans by odometry; None: no odometry
    return_share: float | None = None  # median share of a scan's beams with a return


@dataclass(frozen=True)
class SparseThresholds:
    """Median motion between moving scans above which the log counts as sparse; median share
    of returning beams under which its scans have few returns."""

    step_m: float = 0.2
    turn_rad: float = 0.08726646259971647
    return_share: float = 0.5


@dataclass
class ProfileChoice:
    name: str | None  # None: no profile
    reasons: list[str] = field(default_factory=list)
    changed: list[str] = field(default_factory=list)  # the keys the profile set

    def summary(self) -> str:
        """One line for the console: the profile and why."""
        return f"profile {self.name or NONE}: {'; '.join(self.reasons)}"


def choose_map_profile(
    requested: str,
    stamps: ScanStampProperties,
    burst_threshold: float,
    sparse: SparseThresholds | None = None,
) -> ProfileChoice:
    """The profile a mapping run uses: ``requested`` unless it is ``auto``. Bursty stamps
    choose delivery_time_stamps; else scans far apart (``sparse``) choose sparse_scans; else
    scans with few returning beams choose few_returns."""
    if requested == NONE:
        return ProfileChoice(None, ["asked for with --profile none"])
    if requested != AUTO:
        layered_profile_data(requested)  # an unknown name is a ConfigError naming the known ones
        return ProfileChoice(requested, [f"asked for with --profile {requested}"])
    if stamps.burst_fraction > burst_threshold:
        return ProfileChoice(
            DELIVERY_TIME_STAMPS,
            [
                f"{stamps.burst_fraction:.0%} of the scan stamps on {stamps.topic} come in "
                f"bursts, over input.burst_threshold {burst_threshold:.0%}: they are delivery "
                "times, not capture times"
            ],
        )
    reasons = [
        f"{stamps.burst_fraction:.0%} of the scan stamps on {stamps.topic} come in bursts, "
        f"within input.burst_threshold {burst_threshold:.0%}"
    ]
    sp, limits = stamps.spacing, sparse or SparseThresholds()
    if sp is not None:
        far = sp.step_m > limits.step_m or sp.turn_rad > limits.turn_rad
        verdict = "over" if far else "within"
        reasons.append(
            f"{sp.describe()}, {verdict} input.sparse_step_threshold {limits.step_m:g} m / "
            f"input.sparse_turn_threshold {math.degrees(limits.turn_rad):g}°"
        )
        if far:
            return ProfileChoice(SPARSE_SCANS, reasons[::-1])
    share = stamps.return_share
    if share is not None:
        few = share < limits.return_share
        reasons.append(
            f"{share:.0%} of a scan's beams return (median), "
            f"{'under' if few else 'over'} input.few_returns_threshold {limits.return_share:.0%}"
        )
        if few:
            return ProfileChoice(FEW_RETURNS, reasons[::-1])
    return ProfileChoice(None, reasons)


def layered_profile_data(name: str) -> dict[str, Any]:
    """The keys of ``a+b+...``: each profile's over the ones before it."""
    out: dict[str, Any] = {}
    for part in name.split(LAYER):
        _merge(out, profile_data(part))
    return out


def _merge(into: dict[str, Any], data: dict[str, Any]) -> None:
    for k, v in data.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


def with_profile(cfg: M, choice: ProfileChoice) -> M:
    """``cfg`` (as the user gave it) with the chosen profile's keys, where the user left them
    at their defaults."""
    if choice.name is None:
        return cfg
    out, choice.changed = apply_profile(cfg, layered_profile_data(choice.name))
    return out


def with_layer(choice: ProfileChoice, name: str, reason: str) -> ProfileChoice:
    """``choice`` with profile ``name`` applied over it, for ``reason``."""
    base = [] if choice.name is None else [choice.name]
    return ProfileChoice(LAYER.join([*base, name]), [*choice.reasons, reason])


def available_profiles() -> list[str]:
    return profile_names()
