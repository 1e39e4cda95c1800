"""Resampling: low-variance (systematic) draws, the effective sample size, the KLD-adaptive
particle count (Fox 2003) and augmented MCL's random particles (Thrun et al. Table 8.3).

nav2 draws the new set one multinomial sample at a time and stops when the count exceeds the
KLD bound of the histogram filled so far. Here the count is found the same way on a shuffled
systematic draw of ``max_particles`` (with the random particles in it), and the new set is
then a systematic draw of exactly that many: low variance and KLD-sized.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from surveyor.core.arrays import F64, I64
from surveyor.localization.clusters import bin_codes


def effective_sample_size(weights: F64) -> float:
    """1 / Σ w² of normalised weights: N for uniform weights, 1 when one particle has all."""
    w = np.asarray(weights, dtype=np.float64)
    return float(1.0 / np.dot(w, w))


def systematic_indices(weights: F64, n: int, rng: np.random.Generator) -> I64:
    """``n`` indices drawn by low-variance resampling (Thrun et al. Table 4.4): one random
    offset, then a comb of spacing 1/n over the cumulative weights. Particle i is drawn
    ⌊n wᵢ⌋ or ⌈n wᵢ⌉ times."""
    w = np.asarray(weights, dtype=np.float64)
    cum = np.cumsum(w)
    cum /= cum[-1]
    comb = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(cum, comb, side="right"), len(w) - 1)


def kld_limit(k: np.ndarray | int, pf_err: float, pf_z: float, lo: int, hi: int) -> np.ndarray:
    """Particles needed for ``k`` occupied histogram bins (Fox 2003, Wilson-Hilferty):
    n = (k-1)/(2ε) · (1 - 2/(9(k-1)) + √(2/(9(k-1))) z)³, clamped to [lo, hi].

    One bin (all particles together) needs ``lo`` particles; nav2 returns ``hi`` there,
    which would make a converged filter keep the maximum count."""
    k = np.asarray(k, dtype=np.float64)
    km1 = np.maximum(k - 1.0, 1e-12)
    b = 2.0 / (9.0 * km1)
    n = np.ceil(km1 / (2.0 * pf_err) * (1.0 - b + np.sqrt(b) * pf_z) ** 3)
    n = np.where(k <= 1.0, lo, n)
    return np.clip(n, lo, hi).astype(np.int64)


def adaptive_count(codes: I64, limits: I64) -> int:
    """How many of a sequence of samples (their histogram ``codes``) nav2's loop keeps: the
    first count c with c ≥ limit(bins occupied by the first c samples); all if never.

    ``limits[k]`` is the bound for k occupied bins (``kld_limit`` tabulated from k = 0)."""
    first = np.zeros(len(codes), dtype=bool)
    first[np.unique(codes, return_index=True)[1]] = True
    k = np.cumsum(first)
    count = np.arange(1, len(codes) + 1)
    enough = count >= limits[k]
    return int(np.argmax(enough)) + 1 if enough.any() else len(codes)


@dataclass(frozen=True, slots=True)
class Resampled:
    particles: F64  # (n, 3)
    injected: int  # how many of them are random particles


def resample(
    particles: F64,
    weights: F64,
    p_random: float,
    random_poses: Callable[[int], F64],
    limits: I64,
    rng: np.random.Generator,
) -> Resampled:
    """A new, equally weighted set of a KLD-adaptive size (``limits`` tabulates the bound;
    its last entry is max_particles) in which each particle is random with probability
    ``p_random`` (augmented MCL), the rest a systematic draw from the weights."""
    n_max = len(limits) - 1
    slots = rng.random(n_max) < p_random
    n_rand = int(slots.sum())
    rand = random_poses(n_rand) if n_rand else np.empty((0, 3))
    trial = particles[rng.permutation(systematic_indices(weights, n_max, rng))]
    trial[slots] = rand
    n = adaptive_count(bin_codes(trial), limits)
    injected = int(slots[:n].sum())
    kept = particles[systematic_indices(weights, n - injected, rng)]
    new = np.concatenate([kept, trial[:n][slots[:n]]]) if injected else kept
    return Resampled(np.ascontiguousarray(new), injected)


def random_particle_probability(w_slow: float, w_fast: float) -> float:
    """max(0, 1 - w_fast / w_slow) (Thrun et al. Table 8.3); 0 before the averages start."""
    if w_slow <= 0.0:
        return 0.0
    return max(0.0, 1.0 - w_fast / w_slow)


@dataclass(slots=True)
class RunningAverage:
    """Exponential average with gain α, bias-corrected: ``value`` is the plain mean of the
    samples while fewer than ~1/α have come, then the usual EMA (the gain is α / c with
    c = 1 - (1 - α)^t). nav2 starts its average at the first sample and then uses gain α,
    so w_slow (α = 0.001) stays near the first update's likelihood for ~1000 updates."""

    alpha: float
    value: float = 0.0
    warmth: float = 0.0  # c: 0 before the first sample, → 1

    def add(self, x: float) -> float:
        self.warmth = (1.0 - self.alpha) * self.warmth + self.alpha
        gain = self.alpha / self.warmth if self.warmth > 0.0 else 1.0
        self.value += gain * (x - self.value)
        return self.value

    def reset(self) -> None:
        self.value = 0.0
        self.warmth = 0.0


__all__ = [
    "Resampled",
    "adaptive_count",
    "effective_sample_size",
    "kld_limit",
    "random_particle_probability",
    "resample",
    "RunningAverage",
    "systematic_indices",
]
