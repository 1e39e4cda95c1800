"""Chi-squared innovation gating (seed 002 §3.3.1): reject a measurement whose innovation is
too unlikely under the filter's own prediction, and count what was rejected, per type.

A measurement ``z`` with prediction ``h(x̄)`` and innovation covariance ``S = H Σ̄ Hᵀ + Q`` has
squared Mahalanobis distance ``d² = νᵀ S⁻¹ ν``, ``ν = z − h(x̄)``. If the filter is consistent,
``d²`` follows a chi-squared distribution with ``dim(z)`` degrees of freedom, so ``d²`` above
the ``probability`` quantile happens by chance only ``1 − probability`` of the time: a jump
(AMCL relocalising in the wrong place, a GPS multipath fix) is far beyond it.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.stats import chi2

from surveyor.core.arrays import F64


@lru_cache(maxsize=64)
def chi2_threshold(probability: float, dof: int) -> float:
    """The ``probability`` quantile of chi-squared with ``dof`` degrees of freedom."""
    if not 0.0 < probability < 1.0:
        raise ValueError(f"gate probability must be in (0, 1), got {probability}")
    if dof < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {dof}")
    return float(chi2.ppf(probability, dof))


def mahalanobis2(innovation: F64, s: F64) -> float:
    """``νᵀ S⁻¹ ν`` via a Cholesky solve (S is symmetric positive definite); inf if it is not."""
    nu = np.asarray(innovation, dtype=np.float64).reshape(-1)
    try:
        ell = np.linalg.cholesky(s)
    except np.linalg.LinAlgError:
        return float("inf")
    w = np.linalg.solve(ell, nu)
    return float(w @ w)


@dataclass
class GateStats:
    """Per measurement type: how many were tested, accepted, rejected, forced through."""

    accepted: Counter[str] = field(default_factory=Counter)
    rejected: Counter[str] = field(default_factory=Counter)
    forced: Counter[str] = field(default_factory=Counter)  # accepted after too many rejections

    def as_dict(self) -> dict[str, dict[str, int]]:
        kinds = sorted(set(self.accepted) | set(self.rejected) | set(self.forced))
        return {
            k: {
                "accepted": self.accepted[k],
                "rejected": self.rejected[k],
                "forced": self.forced[k],
            }
            for k in kinds
        }


class ChiSquaredGate:
    """Accept/reject innovations; ``probability=None`` or ``enabled=False`` accepts everything.

    ``max_consecutive_rejections`` (0 = never) lets the next measurement of a type through
    after that many rejections in a row: without it a filter that has drifted far (a long GPS
    outage, a wrong initial pose) would reject every later absolute fix and never recover.
    """

    def __init__(
        self,
        probability: float | None = 0.999,
        enabled: bool = True,
        max_consecutive_rejections: int = 0,
        kinds: frozenset[str] | None = None,
    ) -> None:
        self.probability = probability
        self.enabled = enabled and probability is not None
        self.max_consecutive = max_consecutive_rejections
        self.kinds = kinds  # None: gate every type; else only these
        self.stats = GateStats()
        self._streak: Counter[str] = Counter()
        if self.enabled:
            chi2_threshold(float(probability), 1)  # validates the probability up front

    def threshold(self, dof: int) -> float:
        if not self.enabled:
            return float("inf")
        return chi2_threshold(float(self.probability), dof)  # type: ignore[arg-type]

    def test(self, kind: str, d2: float, dof: int) -> bool:
        """True if the measurement of ``kind`` with squared distance ``d2`` is to be fused."""
        gated = self.enabled and (self.kinds is None or kind in self.kinds)
        if not gated or d2 <= self.threshold(dof):
            self.stats.accepted[kind] += 1
            self._streak[kind] = 0
            return True
        if self.max_consecutive and self._streak[kind] >= self.max_consecutive:
            self.stats.forced[kind] += 1
            self.stats.accepted[kind] += 1
            self._streak[kind] = 0
            return True
        self.stats.rejected[kind] += 1
        self._streak[kind] += 1
        return False
