"""The odometry-led trial: a sparse log mapped a second time with local SLAM led by odometry,
and the map kept that agrees with itself at more of its revisits.

On a log with about one scan per metre, perfect odometry is better than any scan match over
the step: the correlative search turns each scan by a fraction of a degree at random, and the
map bends with it. Corrupted odometry needs that search to hold the map at all. Step by step the
two cases look alike (a deviation from odometry is local SLAM's drift as much as odometry's;
only their sum is measured). The finished maps tell them apart: where local SLAM erred, a revisit
finds its place in the older submaps less often. So the job maps both ways and keeps the map
with more loop closures per search (every search is a scan near a place mapped before); a tie
keeps scan-matched local SLAM. The choice is the profile ``odometry_led`` layered over the
chosen one, with both figures in the report.

A trial that has lost its way costs most (searches that find nothing, in windows grown with the
uncertainty), so it is abandoned as soon as its rate falls under half the first map's at the
same scan, once it has searched enough for the rate to mean something. benchmarks/RESULTS.md
has the rates of both maps on perfect and corrupted odometry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from pydantic import BaseModel

from surveyor.pipelines.profiles import LAYER, ODOMETRY_LED, ProfileChoice, with_layer, with_profile

R = TypeVar("R")
M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class ClosureRate:
    """How often a finished map's loop-closure searches found their place."""

    closures: int
    searches: int

    @classmethod
    def of(cls, stats: Mapping[str, object]) -> ClosureRate:
        return cls(
            int(stats["loop_closure_constraints"]),  # type: ignore[call-overload]
            int(stats["loop_closure_searches"]),  # type: ignore[call-overload]
        )

    @property
    def rate(self) -> float:
        return self.closures / self.searches if self.searches else 0.0

    def describe(self) -> str:
        return f"{self.closures} loop closures in {self.searches} searches ({self.rate:.1%})"


@dataclass(frozen=True)
class TrialVerdict:
    led: bool  # the odometry-led map is kept
    scan_matched: ClosureRate
    odometry_led: ClosureRate
    abandoned_at: tuple[int, ClosureRate] | None = None  # scans read, the first map's by then

    @property
    def reason(self) -> str:
        if self.abandoned_at is not None:
            scans, ref = self.abandoned_at
            return (
                f"input.odometry_led_trial: abandoned after {scans} scans, the odometry-led map "
                f"having {self.odometry_led.describe()}, the scan-matched map {ref.describe()} "
                "by then: scan-matched local SLAM kept"
            )
        kept, other = (
            ("odometry-led", "scan-matched") if self.led else ("scan-matched", "odometry-led")
        )
        a, b = (
            (self.odometry_led, self.scan_matched)
            if self.led
            else (self.scan_matched, self.odometry_led)
        )
        return (
            f"input.odometry_led_trial: the {kept} map has {a.describe()}, the {other} map "
            f"{b.describe()}: {kept} local SLAM kept"
        )

    def to_report(self) -> dict[str, Any]:
        return {
            "kept": ODOMETRY_LED if self.led else "scan_matched",
            "abandoned_after_scans": None if self.abandoned_at is None else self.abandoned_at[0],
            "scan_matched_by_then": None
            if self.abandoned_at is None
            else _rate(self.abandoned_at[1]),
            "scan_matched": _rate(self.scan_matched),
            "odometry_led": _rate(self.odometry_led),
        }


TRIAL_PHASE = "odometry-led trial"  # the phase the job names while it maps the log again
Watch = Callable[[int, "ClosureRate"], bool]  # scans read, closures so far -> abandon the run


@dataclass
class ClosureHistory:
    """A run's closures and searches every ``every`` scans read, for the trial to compare with."""

    every: int = 25
    at: dict[int, ClosureRate] = field(default_factory=dict)

    def record(self, scans: int, now: ClosureRate) -> bool:
        """Sample the run (never stops it)."""
        if scans % self.every == 0:
            self.at.setdefault(scans, now)
        return False


@dataclass
class TrialWatch:
    """Stops the trial when, at a scan the first run was sampled at, the trial has made at
    least ``min_searches`` searches and found its place under ``ratio`` times as often."""

    first: ClosureHistory
    min_searches: int = 300  # a few hundred searches: a rate of 10 % then has a 2 % error
    ratio: float = 0.5
    stopped: tuple[int, ClosureRate, ClosureRate] | None = None  # scan, trial's, first run's

    def hopeless(self, scans: int, now: ClosureRate) -> bool:
        if self.stopped is not None:
            return True
        ref = self.first.at.get(scans)
        if ref is None or now.searches < self.min_searches or now.rate >= self.ratio * ref.rate:
            return False
        self.stopped = (scans, now, ref)
        return True


def _rate(c: ClosureRate) -> dict[str, Any]:
    return {"closures": c.closures, "searches": c.searches, "rate": c.rate}


def judge_trial(scan_matched: ClosureRate, odometry_led: ClosureRate) -> TrialVerdict:
    """Keep the odometry-led map only when its searches found their place more often."""
    return TrialVerdict(odometry_led.rate > scan_matched.rate, scan_matched, odometry_led)


def abandoned_trial(watch: TrialWatch, scan_matched: ClosureRate) -> TrialVerdict:
    """The verdict on a trial the watch stopped: the figures at the scan it stopped at."""
    assert watch.stopped is not None
    scans, led, ref = watch.stopped
    return TrialVerdict(False, scan_matched, led, abandoned_at=(scans, ref))


def wants_trial(trial: bool, choice: ProfileChoice, has_odometry: bool, added_to: bool) -> bool:
    """Whether the job maps the log a second time: asked for (``input.odometry_led_trial``,
    set by the profile), with odometry to lead, not already odometry-led, and not joining a
    saved map (whose trajectories were made one way already)."""
    layers = [] if choice.name is None else choice.name.split(LAYER)
    return trial and has_odometry and not added_to and ODOMETRY_LED not in layers


@dataclass
class TrialOutcome(Generic[R]):
    verdict: TrialVerdict | None  # None: the trial was cut short before it could be judged
    choice: ProfileChoice  # the profile choice to report: the kept map's, the verdict added
    run: R | None  # the odometry-led run, when it is kept


def run_trial(
    choice: ProfileChoice,
    user_cfg: M,
    build: Callable[[M, Watch], R | None],
    stats: Callable[[R], Mapping[str, object]],
    first_run: R,
    history: ClosureHistory,
) -> TrialOutcome[R]:
    """Map again (``build``: the configuration, a watch that may abandon the run; None when
    abandoned, by the watch or from outside) with the
    odometry_led profile over ``choice`` (``user_cfg``: the configuration as the user gave
    it), and judge against ``first_run``, whose closures ``history`` sampled as it went."""
    led_choice = with_layer(choice, ODOMETRY_LED, "")
    watch = TrialWatch(history)
    led = build(with_profile(user_cfg, led_choice), watch.hopeless)
    if led is None and watch.stopped is None:  # cut short from outside: nothing to judge
        return TrialOutcome(None, choice, None)
    first = ClosureRate.of(stats(first_run))
    if led is None:
        verdict = abandoned_trial(watch, first)
    else:
        verdict = judge_trial(first, ClosureRate.of(stats(led)))
    if verdict.led:
        led_choice.reasons[-1] = verdict.reason
        return TrialOutcome(verdict, led_choice, led)
    kept = ProfileChoice(choice.name, [*choice.reasons, verdict.reason], choice.changed)
    return TrialOutcome(verdict, kept, None)
